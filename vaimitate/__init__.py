"""vaimitate: view-action representation learning for first-person visual navigation."""

__version__ = "0.1.0"
