"""System specifications: AffineSystem, model files, example factories."""
