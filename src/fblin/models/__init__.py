"""Bundled example model files (TOML), one per source example."""
