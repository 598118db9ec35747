"""Blocks: the contract (base), the Python-block registry, and the built-in blocks."""
