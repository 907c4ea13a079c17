"""`python -m vaimitate` runs the CLI."""

from vaimitate.cli import app

app()
