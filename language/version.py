"""The release of sdfc (its language, compiler and runtime): a leaf every layer may import.

``pyproject.toml`` reads it from here; the kernel cache keys on it.
"""
__version__ = "0.1.0"
