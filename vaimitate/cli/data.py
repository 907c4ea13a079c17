"""`vaimitate data info|validate|render`: inspect, check and draw an exploration dataset."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from vaimitate.cli.common import clean_errors

data_app = typer.Typer(
    help="Inspect, validate and draw an exploration dataset.", no_args_is_help=True
)


@data_app.command("info")
def data_info(
    folder: Annotated[Path, typer.Argument(help="Dataset folder.")] = Path("data/exploration"),
) -> None:
    """Summary tables of a dataset; names each missing, unreadable or modified shard, exit 2."""
    with clean_errors():
        from vaimitate.data.info import print_info

        problems = print_info(folder)
        for p in problems:
            typer.secho(p, err=True, fg="red")
        if problems:
            raise typer.Exit(2)


@data_app.command("validate")
def data_validate(
    folder: Annotated[Path, typer.Argument(help="Dataset folder.")] = Path("data/exploration"),
) -> None:
    """Check every shard (completeness, checksum, schema, shapes, values); exit 1 if any fails."""
    with clean_errors():
        from vaimitate.data.validate import validate

        problems, n = validate(folder)
        for p in problems:
            typer.secho(p, err=True, fg="red")
        if problems:
            raise typer.Exit(1)
        typer.echo(f"{folder}: {n} shards valid")


@data_app.command("render")
def data_render(
    folder: Annotated[Path, typer.Argument(help="Dataset folder.")] = Path("data/exploration"),
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default FOLDER/figures).")
    ] = None,
    shard: Annotated[int, typer.Option(help="Shard of the segment to show.")] = 0,
    segment: Annotated[int, typer.Option(help="Segment to show.")] = 0,
) -> None:
    """Draw the top-down map with trajectories, and a segment's contact sheet and video."""
    with clean_errors():
        from vaimitate.data import render

        out = out or folder / "figures"
        frames = render.segment_frames(folder, shard, segment)
        paths = [
            render.draw_map(folder, out / "map.png"),
            render.contact_sheet(frames, out / f"segment-{shard}-{segment}.png"),
            render.video(frames, out / f"segment-{shard}-{segment}.gif"),
        ]
        for p in paths:
            typer.echo(str(p))
