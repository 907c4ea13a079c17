"""scripts/paired.py: the trial-by-trial comparison behind every "saved / spoiled" figure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from paired import by_episode, compare, sign_test  # noqa: E402


def run(folder: Path, wins: dict[str, list[int]]) -> Path:
    """A run folder whose trials.json has these successes per episode, trial by trial."""
    folder.mkdir()
    trials = [
        {"episode": ep, "trial": k, "success": bool(s), "trajectory": [[k, s]]}
        for ep, row in wins.items()
        for k, s in enumerate(row)
    ]
    (folder / "trials.json").write_text(json.dumps(trials))
    return folder


def test_sign_test_matches_the_binomial() -> None:
    assert sign_test(0, 0) == 1.0
    assert sign_test(5, 0) == sign_test(0, 5) == 2 / 32  # two-sided, exact
    assert abs(sign_test(7, 14) - 0.189) < 0.001  # round 20's goal-place test


def test_saved_spoiled_and_episodes_on_a_hand_made_pair(tmp_path: Path) -> None:
    a = run(tmp_path / "a", {"A": [1, 1, 0, 0, 0], "B": [1, 1, 1, 1, 1], "C": [0, 0, 0, 0, 0]})
    b = run(tmp_path / "b", {"A": [1, 1, 1, 1, 0], "B": [1, 1, 1, 1, 0], "C": [0, 0, 0, 0, 0]})
    # A: 2 saved; B: 1 spoiled; C: level. Trajectories follow the successes here.
    assert compare(a, b) == (7, 8, 2, 1, 12, 15)
    assert by_episode(a, b) == (1, 1, 1)  # ahead on A, behind on B, level on C


def test_a_missing_run_is_a_one_line_error(tmp_path: Path) -> None:
    a = run(tmp_path / "a", {"A": [1]})
    res = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "paired.py"), str(a), str(tmp_path / "none")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 1 and "no trials.json in" in res.stderr
    assert "Traceback" not in res.stderr
