"""Matplotlib figures (imported lazily; needs the ``plot`` extra)."""
