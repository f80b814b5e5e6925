"""The version of sftc (one place; ``sftc.__version__`` re-exports it)."""

__version__ = "0.1.0"
