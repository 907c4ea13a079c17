"""Run the vaimitate CLI from a checkout without installing: `python cli.py --help`."""

from vaimitate.cli import app

if __name__ == "__main__":
    app()
