"""`vaimitate collect`: exploration shards written by worker processes, resumable and seeded.

The dataset is a pure function of (environment, collect config, seed): shard i is explored with
an RNG seeded from (seed, i), so the number of workers, interruptions and machine splits never
change a single array.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vaimitate.config import CollectConfig, EnvConfig, to_dict
from vaimitate.data import schema
from vaimitate.data.manifest import write_manifest
from vaimitate.data.shards import ShardError, list_shards, read_info, sha256, write_shard
from vaimitate.sim.explore import explore
from vaimitate.sim.world import World, env_json


class CollectError(RuntimeError):
    """Collection cannot start or go on; the message says why and what to do."""


@dataclass(frozen=True)
class Task:
    index: int
    transitions: int


def plan(steps: int, shard_size: int) -> list[Task]:
    """All shards of a dataset of ``steps`` transitions; only the last may be smaller."""
    n = math.ceil(steps / shard_size)
    return [Task(i, min(shard_size, steps - i * shard_size)) for i in range(n)]


def collect_identity(env: EnvConfig, cfg: CollectConfig) -> tuple[str, str, str]:
    """(env JSON, collect JSON, identity); `steps` is a target, not part of the identity."""
    ej = env_json(env)
    cd = to_dict(cfg)
    cd.pop("steps")
    cj = schema.dumps(cd)
    return ej, cj, schema.identity(ej, cj)


def _check_folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise CollectError(f"cannot write to {out}: {e.strerror or e}") from None


def pending(
    out: Path, tasks: list[Task], ident: str, overwrite: bool, warn: Callable[[str], None]
) -> list[Task]:
    """Tasks still to do; refuses a folder that holds another dataset unless ``overwrite``."""
    done: dict[int, int] = {}
    for path in list_shards(out):
        try:
            info = read_info(path)
        except ShardError as e:
            if overwrite:
                path.unlink()
                continue
            # keep the bytes for inspection but out of the dataset; the shard is redone
            path.rename(path.with_name(path.name + ".corrupt"))
            warn(f"set aside {e} -> {path.name}.corrupt; it will be collected again")
            continue
        if info.identity != ident:
            if not overwrite:
                raise CollectError(
                    f"{out} holds shards of a different dataset (config or seed differs, e.g. "
                    f"{path.name}); pass --overwrite to replace them or choose another --out"
                )
            path.unlink()
            continue
        done[info.index] = info.transitions
    if overwrite:
        (out / schema.MANIFEST).unlink(missing_ok=True)
    return [t for t in tasks if done.get(t.index) != t.transitions]


# --- the worker side -------------------------------------------------------------------------
_WORLD: World | None = None
_QUEUE: Any = None
_PARENT = 0


def _init_worker(env: EnvConfig, queue: Any, parent: int) -> None:
    global _WORLD, _QUEUE, _PARENT
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    _WORLD, _QUEUE, _PARENT = World(env), queue, parent


def _run_task(task: Task, out: str, cfg: CollectConfig, attrs: dict[str, Any]) -> tuple[int, str]:
    """Explore and write one shard; returns (index, sha256)."""
    assert _WORLD is not None
    rng = np.random.default_rng(schema.shard_seed(cfg.seed, task.index))
    last = [0]

    def on_step(done: int) -> None:
        if done % 50 == 0 or done == task.transitions:
            if _PARENT and os.getppid() != _PARENT:  # orphaned (parent SIGKILLed): stop writing
                os._exit(1)
            if _QUEUE is not None:
                _QUEUE.put(done - last[0])
            last[0] = done

    traj = explore(_WORLD, task.transitions, rng, cfg, on_step)
    path = Path(out) / schema.shard_name(task.index)
    write_shard(
        path,
        traj,
        {**attrs, "shard_index": task.index, "transitions": task.transitions},
        cfg.compression,
        cfg.compression_level,
        cfg.chunk_frames,
    )
    return task.index, sha256(path)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


@dataclass(frozen=True)
class Job:
    """What one `collect` invocation will do, decided before anything is written."""

    out: Path
    env: EnvConfig
    cfg: CollectConfig
    workers: int
    todo: list[Task]
    attrs: dict[str, Any]


def prepare(
    out: Path,
    env: EnvConfig,
    cfg: CollectConfig,
    workers: int = 1,
    shard_range: tuple[int, int] | None = None,
    overwrite: bool = False,
    warn: Callable[[str], None] = print,
) -> Job:
    """Check the request and the folder, and list the shards still to collect."""
    if cfg.steps <= 0:
        raise CollectError(f"--steps must be positive, got {cfg.steps}")
    if cfg.shard_size <= 0:
        raise CollectError(f"shard_size must be positive, got {cfg.shard_size}")
    if workers < 1:
        raise CollectError(f"--workers must be at least 1, got {workers}")
    out = Path(out)
    ej, cj, ident = collect_identity(env, cfg)
    _check_folder(out)
    tasks = plan(cfg.steps, cfg.shard_size)
    if shard_range is not None:
        lo, hi = shard_range
        tasks = [t for t in tasks if lo <= t.index < hi]
    todo = pending(out, tasks, ident, overwrite, warn)
    attrs = {"env": ej, "collect": cj, "identity": ident, "seed": cfg.seed}
    return Job(out, env, cfg, workers, todo, attrs)


def run_job(
    job: Job,
    progress: Callable[[int, int], Any] | None = None,
    on_shard: Callable[[Task], Any] | None = None,
) -> dict[str, Any]:
    """Collect the job's shards and rebuild the manifest; returns the manifest.

    ``progress(total, advance)`` is called with the total first (advance 0), then with steps
    done; ``on_shard(task)`` once each shard is written (in the order they finish).
    """
    for t in job.todo:  # temporary files of shards we are about to write are ours to discard
        for tmp in job.out.glob(schema.shard_name(t.index) + ".tmp-*"):
            tmp.unlink(missing_ok=True)
    if progress:
        progress(sum(t.transitions for t in job.todo), 0)
    checksums: dict[int, str] = {}
    start = time.perf_counter()
    if job.todo:
        checksums = _run(job, progress, on_shard)
    manifest = write_manifest(job.out, job.cfg.steps, job.cfg.shard_size, known=checksums)
    manifest["collect_seconds"] = round(time.perf_counter() - start, 2)
    return manifest


def collect(
    out: Path,
    env: EnvConfig,
    cfg: CollectConfig,
    workers: int = 1,
    shard_range: tuple[int, int] | None = None,
    overwrite: bool = False,
    progress: Callable[[int, int], Any] | None = None,
    warn: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Collect what is missing of the dataset in ``out`` and rebuild its manifest (``progress``:
    see ``run_job``)."""
    return run_job(prepare(out, env, cfg, workers, shard_range, overwrite, warn), progress)


def _run(
    job: Job,
    progress: Callable[[int, int], Any] | None,
    on_shard: Callable[[Task], Any] | None,
) -> dict[int, str]:
    old_term = signal.signal(signal.SIGTERM, _raise_interrupt)
    ctx = mp.get_context("spawn")  # pybullet clients must not be forked from a live parent
    queue = ctx.Queue()
    # the workers start with Ctrl-C ignored (inherited): one pressed while they import would
    # otherwise print a traceback from each of them; the parent alone handles it
    old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        pool = ctx.Pool(
            min(job.workers, len(job.todo)),
            initializer=_init_worker,
            initargs=(job.env, queue, os.getpid()),
        )
    finally:
        signal.signal(signal.SIGINT, old_int)
    checksums: dict[int, str] = {}
    try:
        args = (str(job.out), job.cfg, job.attrs)
        waiting = {t: pool.apply_async(_run_task, (t, *args)) for t in job.todo}
        pool.close()
        while waiting:
            _drain(queue, progress, timeout=0.2)
            for task in [t for t, r in waiting.items() if r.ready()]:
                index, digest = waiting.pop(task).get()  # a worker's error is raised here
                checksums[index] = digest
                if on_shard:
                    on_shard(task)
        _drain(queue, progress, timeout=0.0)
        return dict(sorted(checksums.items()))
    except BaseException:
        pool.terminate()  # workers die mid-shard: only their .tmp files are left
        raise
    finally:
        pool.join()
        signal.signal(signal.SIGTERM, old_term)


def _drain(queue: Any, progress: Callable[[int, int], Any] | None, timeout: float) -> None:
    import queue as queue_mod

    try:
        while True:
            n = queue.get(timeout=timeout) if timeout else queue.get_nowait()
            if progress:
                progress(0, n)
            timeout = 0.0
    except queue_mod.Empty:
        pass
