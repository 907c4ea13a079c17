"""`vaimitate collect|fit|evaluate|evaluate-merge` (evaluate: cli/evaluate.py; the `data`
group: cli/data.py): thin wrappers that parse, load a config and call one function."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from vaimitate import config as C
from vaimitate.cli.common import (
    CONFIGS,
    CollectOverrides,
    FitOverrides,
    clean_errors,
    config_path,
    progress_bar,
    split_env,
)
from vaimitate.cli.data import data_app
from vaimitate.cli.evaluate import evaluate, evaluate_merge
from vaimitate.cli.progress import CollectLines, on_terminal

app = typer.Typer(
    help="View-action representation learning for first-person visual navigation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(data_app, name="data")
__all__ = ["CONFIGS", "app"]


@app.command()
def collect(
    steps: Annotated[
        int | None, typer.Option(help="Target total of stored transitions (default: 70000).")
    ] = None,
    out: Annotated[Path, typer.Option(help="Dataset folder.")] = Path("data/exploration"),
    workers: Annotated[
        int | None, typer.Option(help="Worker processes (default: CPU cores).")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Base seed of the dataset (default: 0).")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML (or name in configs/collect/).")] = None,
    env_config: Annotated[
        Path | None, typer.Option("--env", help="Environment YAML (or name in configs/env/).")
    ] = None,
    overrides: CollectOverrides = None,
    shards: Annotated[
        str | None, typer.Option(help="Only shards START:END (split a dataset across machines).")
    ] = None,
    overwrite: Annotated[
        bool, typer.Option(help="Replace shards of a different dataset in --out.")
    ] = False,
) -> None:
    """Explore the room with random actions (ZSI protocol) and write HDF5 shards."""
    with clean_errors("interrupted: complete shards are kept; rerun the same command to resume"):
        from rich.console import Console

        from vaimitate.data.collect import prepare, run_job

        env_over, over = split_env(overrides or [])
        env = C.load(C.EnvConfig, config_path(env_config, "env"), env_over)
        base = C.read_yaml(config_path(config, "collect")) if config else {}
        given = {k: v for k, v in {"steps": steps, "seed": seed}.items() if v is not None}
        cfg = C.from_dict(C.CollectConfig, C.merge(C.merge(base, given), C.parse_overrides(over)))
        shard_range = _parse_range(shards) if shards else None
        console = Console(stderr=True)
        job = prepare(
            out,
            env,
            cfg,
            workers if workers is not None else os.cpu_count() or 1,
            shard_range,
            overwrite,
            warn=lambda m: console.print(f"[yellow]{m}"),
        )
        if on_terminal():
            bar, update = progress_bar("collect")
            with bar:
                manifest = run_job(job, progress=update)
        else:  # a log: a few complete lines
            manifest = run_job(job, on_shard=CollectLines(job.todo))
        missing = manifest["missing_shards"]
        typer.echo(
            f"{out}: {manifest['transitions']} transitions in {len(manifest['shards'])} "
            f"shards, {manifest['bytes'] / 1e6:.1f} MB, "
            f"{manifest['collect_seconds']:.1f} s this run"
            + (f"; {len(missing)} shards still missing" if missing else "")
        )


def _parse_range(text: str) -> tuple[int, int]:
    try:
        lo, hi = (int(v) for v in text.split(":"))
    except ValueError:
        raise C.ConfigError(f"--shards must be START:END, got '{text}'") from None
    if lo < 0 or hi <= lo:
        raise C.ConfigError(f"--shards {text}: need 0 <= START < END")
    return lo, hi


@app.command()
def fit(
    data: Annotated[Path, typer.Option(help="Dataset folder.")] = Path("data/exploration"),
    loss: Annotated[
        str | None, typer.Option(help="regression | triplet | ntuple (default: ntuple).")
    ] = None,
    fusion: Annotated[str | None, typer.Option(help="concat | gated (default: concat).")] = None,
    model: Annotated[str | None, typer.Option(help="ours | zsi | inverse (default: ours).")] = None,
    max_epochs: Annotated[int | None, typer.Option(help="Training epochs (default: 10).")] = None,
    seed: Annotated[
        int | None, typer.Option(help="Seed of split, windows and weights (default: 0).")
    ] = None,
    devices: Annotated[str, typer.Option(help="Devices (auto, or a count: 2 = DDP).")] = "auto",
    resume: Annotated[Path | None, typer.Option(help="Resume from this last.ckpt.")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML (or name in configs/fit/).")] = None,
    overrides: FitOverrides = None,
    runs: Annotated[Path, typer.Option(help="Folder of run folders.")] = Path("runs"),
    name: Annotated[
        str | None, typer.Option(help="Run folder name (default: time-variant).")
    ] = None,
    stage: Annotated[
        str,
        typer.Option(
            help="all | main | reach (reach: only the reach heads, into the --resume checkpoint)."
        ),
    ] = "all",
) -> None:
    """Train the forward, inverse and policy models, then the nav agent's reach stage.

    The main fit learns on goal-relabelled windows. The reach stage trains a pixel encoder
    (reach.encoder=pixels on the 42x42 grey frames, the default; reach.encoder=rgb on the
    recorded 84x84 RGB frames; or reach.encoder=features to read φ), a reachability head and
    a local controller on pairs labelled by their gap in actions (settings: --set
    reach.KEY=V). The policy's training choices are keys too: prev_action, goal_horizon,
    consistency_units, action_weight, policy_state=carry (the LSTM state carried across a
    segment's windows) and policy_target=odometry (the policy learns the move toward the goal
    by the window's integrated actions instead of the explorer's action: a positive
    control)."""
    with clean_errors("interrupted: rerun with --resume RUN/checkpoints/last.ckpt to go on"):
        from vaimitate.learn.fit import fit as run_fit

        base = C.read_yaml(config_path(config, "fit")) if config else {}
        given = {
            k: v
            for k, v in {
                "loss": loss,
                "fusion": fusion,
                "model": model,
                "max_epochs": max_epochs,
                "seed": seed,
            }.items()
            if v is not None
        }
        cfg = C.from_dict(
            C.FitConfig, C.merge(C.merge(base, given), C.parse_overrides(overrides or []))
        )
        if resume is not None and config is None and not given and not overrides:
            from vaimitate.learn.checkpoint import cfg_from_checkpoint

            cfg = cfg_from_checkpoint(resume)  # a bare --resume continues the run as it was
        dev: int | str = int(devices) if devices.isdigit() else devices
        run = run_fit(data, cfg, runs, dev, resume, name, stage=stage)
        typer.echo(f"run folder: {run}")


app.command()(evaluate)
app.command("evaluate-merge")(evaluate_merge)
