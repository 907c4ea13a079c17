"""The `vaimitate` command line (console script `vaimitate`): cli/commands.py and cli/data.py."""

from vaimitate.cli.commands import CONFIGS, app

__all__ = ["CONFIGS", "app"]
