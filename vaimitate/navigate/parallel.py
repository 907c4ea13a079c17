"""An evaluation's units played by worker processes (``vaimitate evaluate --workers N``).

Each worker builds its world and agents once (the nav agent's graph and metric map come from
the dataset's .cache, filled by the parent's own build before the workers start), then plays
the units it is handed, one at a time. Results do not depend on which worker played a unit
(runner.py), so the run's files are the same bytes as with one process.

Workers are forked from a fork server started before any simulator or thread exists in it, with
torch and the navigation stack already imported (fast to start; pybullet and torch are never
forked live). They ignore Ctrl-C: the parent handles it, terminates them and writes nothing.
A worker whose parent is gone (SIGKILL) exits on its own.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import Agent
from vaimitate.navigate.runner import Plan, Result, Runner, Unit
from vaimitate.sim.world import world_from_description

Build = Callable[[], tuple[list[Agent], list[VARSystem]]]
"""a picklable function that builds the run's agents and checkpoints (evaluate.Lineup)"""
PRELOAD = ["vaimitate.navigate.evaluate", "vaimitate.navigate.nav.build"]
"""imported once by the fork server, so that no worker imports them again"""

_RUNNER: Runner | None = None
_VIDEOS: Path | None = None
_FAILED: BaseException | None = None


def _alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's: the pid was reused
        return False
    try:  # Linux: a killed parent stays a zombie until its own parent reaps it
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _watch_parent(parent: int) -> None:
    """Exit when the evaluating process is gone (SIGKILL). Its fork server is no sign: it
    lives as long as any worker does."""

    def watch() -> None:
        while _alive(parent):
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _init(plan: Plan, build: Build, videos_to: str, parent: int) -> None:
    global _RUNNER, _VIDEOS, _FAILED
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    _watch_parent(parent)
    try:
        import torch

        torch.set_num_threads(1)  # as one process plays (runner.one_thread)
        agents, systems = build()
        world = world_from_description(plan.env)  # lives as long as the worker
        _RUNNER, _VIDEOS = Runner(plan, world, agents, systems), Path(videos_to)
    except BaseException as e:  # an initializer that raises would be restarted forever
        _FAILED = e


def _play(unit: Unit) -> Result:
    if _FAILED is not None:
        raise _FAILED
    assert _RUNNER is not None and _VIDEOS is not None
    return _RUNNER.run(unit, _VIDEOS)


ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""set to 1 for the fork server, before it imports numpy and torch: each worker is one thread"""


def _context() -> Any:
    """The fork-server context, its server started with Ctrl-C ignored (its workers inherit
    that, so a Ctrl-C while they start prints no traceback from them) and one-thread maths."""
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    from multiprocessing import forkserver

    old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    old_env = {k: os.environ.get(k) for k in ONE_THREAD}
    os.environ.update(dict.fromkeys(ONE_THREAD, "1"))
    try:
        forkserver.ensure_running()  # returns at once: the server imports PRELOAD on its own
    finally:
        signal.signal(signal.SIGINT, old_int)
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return ctx


def run_parallel(
    plan: Plan,
    build: Build,
    units: list[Unit],
    videos_to: Path,
    workers: int,
    on_result: Callable[[Result], Any],
) -> list[Result]:
    """Play ``units`` in ``workers`` processes; ``on_result`` as each finishes (in any order)."""
    workers = max(1, min(workers, len(units)))
    ctx = _context()
    args = (plan, build, str(videos_to), os.getpid())
    pool = ctx.Pool(workers, initializer=_init, initargs=args)
    try:
        results = []
        it = pool.imap_unordered(_play, units, chunksize=1)
        pool.close()
        while len(results) < len(units):
            try:
                results.append(it.next(timeout=0.5))  # a timeout keeps Ctrl-C responsive
            except mp.TimeoutError:
                continue
            on_result(results[-1])
        return results
    except BaseException:
        pool.terminate()  # mid-trial: the parent writes nothing
        raise
    finally:
        pool.join()
