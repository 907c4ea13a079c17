"""What every command shares: configs by name, `--set`, one-line errors, a progress bar."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from vaimitate import config as C

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
# `--set`, with each command's own help: what its keys are
CollectOverrides = Annotated[
    list[str] | None,
    typer.Option(
        "--set", help="Override a collect key: key=value, an env key as env.KEY; repeatable."
    ),
]
FitOverrides = Annotated[
    list[str] | None,
    typer.Option(
        "--set", help="Override a fit key: key=value, a reach stage key as reach.KEY; repeatable."
    ),
]
EvalOverrides = Annotated[
    list[str] | None,
    typer.Option(
        "--set", help="Override an evaluate key: key=value, a nav agent key as nav.KEY; repeatable."
    ),
]


@contextmanager
def clean_errors(interrupted: str = "interrupted") -> Iterator[None]:
    """Turn the errors a user can cause into one line on stderr and exit code 2, and Ctrl-C
    (or SIGTERM where the command turns it into one) into ``interrupted`` and exit code 130."""
    from vaimitate.data.collect import CollectError
    from vaimitate.data.shards import ShardError
    from vaimitate.data.validate import DatasetError
    from vaimitate.sim.room import RoomError

    try:
        yield
    # FitError and the other domain errors are ValueErrors: caught without importing torch here
    except (
        C.ConfigError,
        CollectError,
        ShardError,
        DatasetError,
        RoomError,
        FileNotFoundError,
        ValueError,
    ) as e:
        typer.secho(f"error: {e}", err=True, fg="red")
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        typer.secho(interrupted, err=True, fg="yellow")
        raise typer.Exit(130) from None


def split_env(overrides: list[str]) -> tuple[list[str], list[str]]:
    """`--set` values split into the env's (``env.KEY=V``, prefix dropped) and the rest."""
    env = [o[len("env.") :] for o in overrides if o.startswith("env.")]
    return env, [o for o in overrides if not o.startswith("env.")]


def config_path(path: Path | None, kind: str) -> Path | None:
    """A config given by path, or by name under configs/<kind>/."""
    if path is None or path.exists():
        return path
    named = CONFIGS / kind / f"{path}.yaml"
    if named.exists():
        return named
    if path.suffix in (".yaml", ".yml") or len(path.parts) > 1:
        raise C.ConfigError(f"config file {path} not found")
    known = ", ".join(sorted(p.stem for p in (CONFIGS / kind).glob("*.yaml")))
    raise C.ConfigError(
        f"config '{path}' not found: no such file, nor a name in configs/{kind}/ ({known})"
    )


def progress_bar(description: str, unit: str = "steps") -> tuple[Any, Any]:
    """A rich progress bar and its ``update(total, advance)`` callback (rate in ``unit``/s)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn(description),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    task = bar.add_task(description, total=None, rate="")

    def update(total: int, advance: int) -> None:
        if total:
            bar.update(task, total=total)
        if advance:
            bar.update(task, advance=advance)
            speed = bar.tasks[0].speed
            bar.update(task, rate=f"{speed:,.1f} {unit}/s" if speed else "")

    return bar, update
