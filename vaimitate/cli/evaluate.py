"""`vaimitate evaluate` and `vaimitate evaluate-merge` (registered in cli/commands.py)."""

from __future__ import annotations

import os
from contextlib import nullcontext
from pathlib import Path
from typing import Annotated, Any

import typer

from vaimitate import config as C
from vaimitate.cli.common import EvalOverrides, clean_errors, config_path
from vaimitate.cli.progress import TrialBar, TrialLines, on_terminal

INTERRUPTED = "interrupted: nothing was written (a run's outputs are written whole)"


def evaluate(
    trials: Annotated[int | None, typer.Option(help="Trials per spawn point (default: 5).")] = None,
    checkpoint: Annotated[
        list[Path] | None,
        typer.Option(help="A fit checkpoint (repeatable; default: the latest run's last.ckpt)."),
    ] = None,
    agent: Annotated[
        list[str] | None,
        typer.Option(
            help="random | inverse | zsi | ours | nav (repeatable; default: the checkpoints' "
            "models; see above)."
        ),
    ] = None,
    episodes: Annotated[
        str | None, typer.Option(help="Episodes YAML (or name in configs/evaluate/episodes/).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: results/eval-TIME).")
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="YAML (or name in configs/evaluate/).")
    ] = None,
    overrides: EvalOverrides = None,
    videos: Annotated[int, typer.Option(help="Trials per method and episode to film.")] = 1,
    runs: Annotated[Path, typer.Option(help="Where to look for the latest run.")] = Path("runs"),
    workers: Annotated[
        int | None, typer.Option(help="Processes playing the trials (default: CPU cores).")
    ] = None,
    part: Annotated[
        str | None, typer.Option(help="Only slice K/N of the trials, for evaluate-merge.")
    ] = None,
) -> None:
    """Goal-finding trials from four spawn points: the paper's Table IV, JSON and pictures.

    Every agent plays the same trials. The random walker stops by the first checkpoint's stop
    rule (the latest run's if none is given: without a stop rule it could never succeed); the
    nav agent plans on each checkpoint's exploration data and needs its reach heads. The
    outputs are written whole at the end: an interrupted run leaves none."""
    with clean_errors(INTERRUPTED):
        from datetime import datetime

        from vaimitate.navigate import evaluate as G

        base = C.read_yaml(config_path(config, "evaluate")) if config else {}
        given = {k: v for k, v in {"trials": trials, "episodes": episodes}.items() if v is not None}
        cfg = C.from_dict(
            C.EvalConfig, C.merge(C.merge(base, given), C.parse_overrides(overrides or []))
        )
        if cfg.trials < 1:
            raise C.ConfigError(f"--trials must be at least 1, got {cfg.trials}")
        n = workers if workers is not None else os.cpu_count() or 1
        if n < 1:
            raise C.ConfigError(f"--workers must be at least 1, got {n}")
        from vaimitate.navigate.merge import PART, parse_part

        sliced = parse_part(part) if part else None
        names = agent or []
        ckpts = list(checkpoint or [])
        if not ckpts:
            ckpts = [_latest_checkpoint(G, runs, names)]
        lineup = G.Lineup(names, ckpts, cfg)
        agents, systems = lineup.build()  # here first: the nav agents' caches fill once
        out = out or Path("results") / f"eval-{datetime.now():%Y%m%d-%H%M%S}"
        progress = TrialBar() if on_terminal() else TrialLines()
        with progress.bar if isinstance(progress, TrialBar) else nullcontext():
            summary = G.evaluate(agents, systems, cfg, out, progress, videos, n, lineup, sliced)
        if summary is None:
            typer.echo(
                f"part {part} written to {out}/ ({PART}, videos): merge all the parts with "
                "`vaimitate evaluate-merge DIR...`"
            )
            return
        _report(out, summary)


def evaluate_merge(
    parts: Annotated[list[Path], typer.Argument(help="The parts' --out folders.")],
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: results/eval-TIME).")
    ] = None,
) -> None:
    """Merge the folders of `evaluate --part K/N` runs into the files one run writes."""
    with clean_errors(INTERRUPTED):
        from datetime import datetime

        from vaimitate.navigate.merge import merge

        out = out or Path("results") / f"eval-{datetime.now():%Y%m%d-%H%M%S}"
        _report(out, merge(parts, out))


def _report(out: Path, summary: dict[str, Any]) -> None:
    typer.echo((out / "table.md").read_text())
    typer.echo(
        f"written to {out}/ (table.md, trials.json, summary.json, "
        f"{len(summary['figures'])} figures, videos)"
    )


def _latest_checkpoint(G: Any, runs: Path, agents: list[str]) -> Path:
    """The newest run's checkpoint; the random walker needs one too, for its stop rule."""
    from vaimitate.learn.checkpoint import FitError

    try:
        return G.latest_checkpoint(runs)
    except FitError:
        if agents != ["random"]:
            raise
        raise FitError(
            f"agent 'random' stops by a checkpoint's stop rule (without one it never stops, so "
            f"never succeeds) and there is none under {runs}/: pass --checkpoint"
        ) from None
