"""singletrack: single-track vehicle models with distributed tire friction dynamics."""
__version__ = "0.1.0"
