"""The simulated world: a TurtleBot 2 in a furnished pybullet room (no torch in here)."""

import ctypes
import os
import sys


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time to C stdout on import; keep CLI output clean."""
    if "pybullet" in sys.modules:
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real fd 1 (some embedded runners): just import
        import pybullet  # noqa: F401
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        import pybullet  # noqa: F401

        # the banner sits in C's stdio buffer: flush it into /dev/null before fd 1 comes back
        ctypes.CDLL(None).fflush(None)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


_import_pybullet_quietly()
