"""The simulated world: a TurtleBot 2 in a furnished pybullet room (no torch in here)."""

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_c_output() -> Iterator[None]:
    """Send C-level stdout and stderr to /dev/null for the block.

    pybullet prints its build time from C, to stderr, on import and again on ``connect`` (so once
    per collect worker); users should see our progress bar, not that. C's stdio buffers are
    flushed into /dev/null before the descriptors come back.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no real descriptors (some embedded runners): leave output alone
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
        ctypes.CDLL(None).fflush(None)
    finally:
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


if "pybullet" not in sys.modules:
    with quiet_c_output():
        import pybullet  # noqa: F401
