"""Matplotlib figures. Nothing in the numerical core imports this package."""
