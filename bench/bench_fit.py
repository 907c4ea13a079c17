"""Training speed: `vaimitate fit` (Lightning + DataModule over real shards) against a bare
PyTorch loop over in-memory tensors, same model, same batch, same optimiser; and fit with
torch.compile, with bf16-mixed and with policy_state=carry against fit in fp32 eager.

    python bench/bench_fit.py --data data/exploration --batches 200

Each phase runs in its own subprocess so that its peak RSS is its own (`--in-process` runs them
all in this one: no start-up of ~8 s a phase, for the tests; peak RSS is then cumulative).
Speed is window-steps/s (B windows x T steps per batch) from batch `--warmup` to the last, so
start-up (loading frames, building the Trainer, compiling) is excluded and reported separately
(total_seconds). The fit phases train one epoch of at most `--batches` batches from the same
seed, then validate: their val/ metrics after the same steps show what compile and bf16 cost in
accuracy, if anything.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch

from vaimitate.config import FitConfig, load
from vaimitate.data.batch import Window
from vaimitate.data.datamodule import WindowDataModule, window_starts
from vaimitate.learn.system import VARSystem

FIT_PHASES: dict[str, dict[str, Any]] = {
    "ours": {},  # fp32 eager: the README's fit/bare ratio
    "ours_compile": {"compile": True},
    "ours_bf16": {"precision": "bf16-mixed"},
    "ours_carry": {"policy_state": "carry"},  # lanes (data/lanes.py) and the carried state
}
PHASES = ("bare", *FIT_PHASES)
VAL_METRICS = ("val/loss", "val/inverse_acc", "val/policy_acc")


class Clock(L.Callback):
    """Times training batches from `warmup` on (validation and start-up excluded)."""

    def __init__(self, warmup: int) -> None:
        self.warmup, self.t0, self.t1, self.n = warmup, 0.0, 0.0, 0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):  # noqa: ANN001
        if batch_idx == self.warmup:
            self.t0 = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):  # noqa: ANN001
        self.t1, self.n = time.perf_counter(), batch_idx + 1 - self.warmup


def run_ours(data: Path, cfg: FitConfig, batches: int, warmup: int) -> dict[str, Any]:
    """The real `vaimitate fit` path (train.fit), plus a timing callback."""
    from vaimitate.learn import fit as train

    clock = Clock(warmup)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as runs:
        run = train.fit(data, cfg, Path(runs), progress=True, callbacks=[clock])
        summary = json.loads((run / "summary.json").read_text())
    res = {"seconds": clock.t1 - clock.t0, "batches": clock.n}
    res["total_seconds"] = time.perf_counter() - start
    res["global_steps"] = summary["global_steps"]
    res.update({k: summary["metrics"][k] for k in VAL_METRICS if k in summary["metrics"]})
    return res


def run_bare(data: Path, cfg: FitConfig, batches: int, warmup: int) -> dict[str, Any]:
    """Random windows from frames in RAM, the system's loss, Adam: nothing else."""
    torch.manual_seed(cfg.seed)
    dm = WindowDataModule(data, cfg)
    dm.setup("fit")
    frames = torch.from_numpy(dm.frames.array)  # (F, 42, 42) uint8
    action = torch.from_numpy(dm.cat.action)
    starts = torch.from_numpy(window_starts(dm.train_spans, cfg.window, np.random.default_rng(0)))
    model = VARSystem(cfg)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    T, B = cfg.window, cfg.batch_size
    ar = torch.arange(T + 1)
    t0 = time.perf_counter()
    for i in range(batches):
        if i == warmup:
            t0 = time.perf_counter()
        idx = starts[torch.randint(len(starts), (B,))][:, None] + ar  # (B, T+1)
        obs = frames[idx][:, :, None]  # (B, T+1, 1, 42, 42)
        act = action[idx[:, :-1]]
        prev = torch.cat([torch.full((B, 1), -1), act[:, :-1]], 1)
        batch = Window(
            obs=obs, action=act, prev_action=prev, goal=obs[:, -1], pose=torch.zeros(B, T + 1, 3)
        )
        loss = model.compute_losses(batch).loss
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        opt.step()
    return {"seconds": time.perf_counter() - t0, "batches": batches - warmup}


def bench_config(path: Path | None, batches: int) -> FitConfig:
    """The fit config (defaults, or a YAML such as configs/fit/tiny.yaml) for one epoch."""
    cfg = load(FitConfig, path)
    log_every = min(cfg.log_every, 10)
    # no reach stage: it trains after the main fit (its pixel encoder ~20 min) and is not
    # what this times; with it, every fit phase ran for 20+ minutes
    return dataclasses.replace(
        cfg,
        max_epochs=1,
        limit_train_batches=float(batches),
        log_every=log_every,
        reach=dataclasses.replace(cfg.reach, enabled=False),
    )


def measure(phase: str, args: argparse.Namespace) -> dict[str, Any]:
    """One phase in this process: its result, with the process's peak RSS so far."""
    extra = FIT_PHASES.get(phase)
    fn = run_bare if extra is None else run_ours
    cfg = dataclasses.replace(bench_config(args.config, args.batches), **(extra or {}))
    res = fn(args.data, cfg, args.batches, args.warmup)
    res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return res


def run_phase(phase: str, args: argparse.Namespace) -> dict[str, Any]:
    """One phase in a subprocess: its result, or {"error": ...} where it failed."""
    if args.in_process:
        try:
            return measure(phase, args)
        except Exception as exc:  # a phase's failure is its result, as from a subprocess
            return {"error": f"{type(exc).__name__}: {exc}", "stderr_tail": repr(exc)}
    cmd = [sys.executable, __file__, "--phase", phase, "--data", str(args.data)]
    cmd += ["--batches", str(args.batches), "--warmup", str(args.warmup)]
    cmd += ["--config", str(args.config)] if args.config else []
    proc = subprocess.run(cmd, capture_output=True, text=True)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode or not line:
        last = (proc.stderr.strip().splitlines() or [f"exit code {proc.returncode}"])[-1]
        return {"error": last, "stderr_tail": proc.stderr[-2000:]}
    return json.loads(line[0][len("RESULT ") :])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--batches", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--config", type=Path, default=None, help="fit YAML (default: FitConfig)")
    ap.add_argument("--phases", default=",".join(PHASES), help="comma-separated subset")
    ap.add_argument(
        "--in-process", action="store_true", help="every phase in this process (peak RSS shared)"
    )
    ap.add_argument("--phase", choices=PHASES, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    cfg = bench_config(args.config, args.batches)
    if args.phase:  # inside the subprocess
        print("RESULT " + json.dumps(measure(args.phase, args)))
        return
    asked = {p for p in args.phases.split(",") if p}
    if not {"bare", "ours"} <= asked <= set(PHASES):
        sys.exit(f"--phases: bare and ours, and any of {', '.join(PHASES[2:])}")
    phases = [p for p in PHASES if p in asked]  # bare, ours, then the variants
    variants = phases[2:]
    load_avg = os.getloadavg()[0]
    out: dict[str, Any] = {}
    for phase in phases:
        r = run_phase(phase, args)
        if "error" in r and phase in ("bare", "ours"):
            sys.exit(f"{phase} failed:\n{r['stderr_tail']}")
        r.pop("stderr_tail", None)
        if "error" not in r:
            r["window_steps_per_s"] = r["batches"] * cfg.batch_size * cfg.window / r["seconds"]
        out[phase] = r
    speed = {p: r.get("window_steps_per_s") for p, r in out.items()}
    ratios = {"ratio_fit_vs_bare": round(speed["ours"] / speed["bare"], 3)}
    for p in variants:
        if speed[p]:
            ratios[f"ratio_{p.removeprefix('ours_')}_vs_eager"] = round(speed[p] / speed["ours"], 3)
    meta = {"threads": torch.get_num_threads(), "load_avg_1min_at_start": load_avg}
    meta["in_process"] = args.in_process
    print(json.dumps({**out, **ratios, **meta}, indent=1))
    o, b = out["ours"], out["bare"]
    print(
        f"vaimitate fit {o['window_steps_per_s']:.0f} vs bare {b['window_steps_per_s']:.0f} "
        f"window-steps/s: ratio {ratios['ratio_fit_vs_bare']:.3f} (goal >= 0.9); "
        f"peak RSS {o['peak_rss_mb']:.0f} vs {b['peak_rss_mb']:.0f} MB"
    )
    for p in variants:
        r, name = out[p], p.removeprefix("ours_")
        if "error" in r:
            print(f"{name}: failed: {r['error']}")
            continue
        vals = ", ".join(
            f"{k} {r.get(k, float('nan')):.4f} vs {o.get(k, float('nan')):.4f}" for k in VAL_METRICS
        )
        print(
            f"{name} {r['window_steps_per_s']:.0f} vs fp32 eager {o['window_steps_per_s']:.0f} "
            f"window-steps/s: ratio {ratios[f'ratio_{name}_vs_eager']:.3f}; after "
            f"{r['global_steps']} steps {vals}"
        )


if __name__ == "__main__":
    main()
