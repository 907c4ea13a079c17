"""An evaluation's outputs, written whole or not at all.

Everything a run writes (videos, figures, table.md, trials.json, summary.json) goes first into a
hidden folder inside ``--out``; only when the run ends without error do its files move into
``--out``, the three that say a run is complete last. An interrupted or failed run leaves
nothing behind that looks like a result.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LAST = ("trials.json", "summary.json", "table.md")
"""moved into place last: a folder holding these holds a whole run"""


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A hidden folder to write a run's files into; they move into ``out`` when the block ends
    without error, and the folder is removed either way (``out`` too if it was made for us).
    SIGTERM ends the block as Ctrl-C does (in the main thread, where signals are handled)."""
    main = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _raise_interrupt) if main else None
    try:
        with _staged(out) as stage:
            yield stage
    finally:
        if main:
            signal.signal(signal.SIGTERM, old_term)


@contextmanager
def _staged(out: Path) -> Iterator[Path]:
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".partial-", dir=out))
    try:
        yield stage
        publish(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if made:
            try:
                out.rmdir()
            except OSError:  # something else was written there meanwhile: leave it
                pass
        raise


def publish(stage: Path, out: Path) -> None:
    """Move ``stage``'s files into ``out`` (the ``LAST`` ones last) and remove ``stage``."""
    rank = {name: i + 1 for i, name in enumerate(LAST)}
    for f in sorted(stage.iterdir(), key=lambda p: (rank.get(p.name, 0), p.name)):
        os.replace(f, out / f.name)
    stage.rmdir()
