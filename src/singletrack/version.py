"""The package version: one place (``pyproject.toml`` reads it, every result and file records it)."""

__version__ = "0.1.0"

__all__ = ["__version__"]
