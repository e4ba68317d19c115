"""Symbolic feedback-linearisation analysis (SymPy)."""
