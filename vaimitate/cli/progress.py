"""Progress of `collect` and `evaluate`: a bar on a terminal, plain lines in a log.

Off a terminal (CI, nohup, a pipe) a bar would either be dropped or redrawn as a stream of
carriage returns, so each command prints a few complete lines instead: `collect` one per
shard or per tenth of its shards (whichever is rarer), `evaluate` one per (agent, episode).
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from datetime import timedelta
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the CLI imports the collector only when it runs
    from vaimitate.data.collect import Task

Echo = Callable[[str], Any]


def on_terminal() -> bool:
    """Whether stdout is a terminal (a bar can redraw in place there)."""
    return sys.stdout.isatty()


def clock(seconds: float) -> str:
    """Seconds as H:MM:SS."""
    return str(timedelta(seconds=round(max(seconds, 0.0))))


def _echo(line: str) -> None:
    print(line, flush=True)


class CollectLines:
    """`collect` into a log: a line each time another tenth of the shards (at most one line a
    shard) is written, with shards and steps done, steps/s and the time left."""

    def __init__(self, todo: list[Task], echo: Echo = _echo):
        self.shards, self.steps = len(todo), sum(t.transitions for t in todo)
        lines = min(self.shards, 10)
        self.marks = {math.ceil(i * self.shards / lines) for i in range(1, lines + 1)}
        self.done_shards = self.done_steps = 0
        self.echo, self.start = echo, time.perf_counter()

    def __call__(self, task: Task) -> None:
        """One more shard written (the collector's ``on_shard``)."""
        self.done_shards += 1
        self.done_steps += task.transitions
        if self.done_shards not in self.marks:
            return
        elapsed = time.perf_counter() - self.start
        rate = self.done_steps / max(elapsed, 1e-9)
        left = (self.steps - self.done_steps) / max(rate, 1e-9)
        self.echo(
            f"collect {self.done_shards}/{self.shards} shards  "
            f"{self.done_steps}/{self.steps} steps  {rate:,.1f} steps/s  "
            f"elapsed {clock(elapsed)}  ETA {clock(left)}"
        )


class TrialLines:
    """`evaluate` into a log: a line when an agent has played every trial of an episode, with
    that episode's successes, the agent's so far, the trials done of the run, and the time."""

    def __init__(self, echo: Echo = _echo):
        self.echo, self.start = echo, time.perf_counter()
        self.size: Counter[tuple[str, str]] = Counter()
        self.played: Counter[tuple[str, str]] = Counter()
        self.wins: Counter[tuple[str, str]] = Counter()
        self.total = self.done_count = 0

    def begin(self, trials: list[tuple[str, str]]) -> None:
        """(method, episode) of every trial the run will play."""
        self.size.update(trials)
        self.total = len(trials)
        self.start = time.perf_counter()

    def done(self, trial: dict) -> None:
        """A trial has finished (its trials.json record)."""
        key = (trial["method"], trial["episode"])
        self.played[key] += 1
        self.wins[key] += bool(trial["success"])
        self.done_count += 1
        if self.played[key] < self.size[key]:
            return
        method, episode = key
        mine = [k for k in self.played if k[0] == method]
        wins, played = sum(self.wins[k] for k in mine), sum(self.played[k] for k in mine)
        self.echo(
            f"trials {self.done_count}/{self.total}  {method}  episode {episode}  "
            f"{self.wins[key]}/{self.size[key]} successes  agent {wins}/{played}  "
            f"elapsed {clock(time.perf_counter() - self.start)}"
        )


class TrialBar:
    """`evaluate` on a terminal: the rich bar of trials done."""

    def __init__(self) -> None:
        from vaimitate.cli.common import progress_bar

        self.bar, self.update = progress_bar("trials", "trials")

    def begin(self, trials: list[tuple[str, str]]) -> None:
        self.update(len(trials), 0)

    def done(self, trial: dict) -> None:
        self.update(0, 1)
