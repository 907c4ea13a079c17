"""Failure diagnosis: hand-made trials whose answer is known, and one real run through the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import EvalConfig
from vaimitate.navigate.diagnosis import GraphTruth, diagnose, pose_error
from vaimitate.navigate.trials import CAUSES, SPIN_STEPS, Trial, failures

CFG = EvalConfig()  # success region: 0.5 m, 45°
GOAL = (0.0, 0.0, 0.0)
runner = CliRunner()


def make_trial(traj: list[list[float]], stopped: bool) -> Trial:
    """A trial along ``traj`` toward GOAL, its success and reached flags as run_trial sets them."""
    m, deg = pose_error(np.array(traj), np.array(GOAL))
    inside = (m <= CFG.success_m) & (deg <= CFG.success_deg)
    success = stopped and bool(inside[-1])
    final_m, final_deg = round(float(m[-1]), 3), round(float(deg[-1]), 1)
    return Trial(
        "M", "E", 0, [0, 0, 0], success, stopped, len(traj) - 1, 5, 1.0, final_m, final_deg, 0,
        reached=bool(inside.any()), trajectory=traj,
    )  # fmt: skip


# memory frames' recorded poses: 0 at the goal, 1 and 2 the same place 3 m away, 3 next to the
# goal, 4 on the goal's spot but turned 90°
POSES = np.array([[0, 0, 0], [3, 0, 0], [3, 0.1, 0], [0.2, 0, 0], [0, 0, math.pi / 2]], np.float32)
# closures: 1-2 right (0.1 m), 2-3 wrong (2.8 m), 0-4 wrong (90°)
TRUTH = GraphTruth(POSES, np.array([[1, 2], [2, 3], [0, 4]]))


def entry(node: int | None, plan: list[int] | None = None, goals: list[int] | None = None) -> dict:
    return {"node": node, "plan": plan or [], "goal_nodes": [0] if goals is None else goals}


def test_passing_through_the_region_without_stopping() -> None:
    t = make_trial([[1.0, 0, 0], [0.3, 0, 0], [0.0, 0, 0], [-0.8, 0, 0]], stopped=False)
    d = diagnose(t, GOAL, CFG)
    assert d["cause"] == "passed without stopping" and d["reached_without_stopping"]
    assert d["entered_at"] == 1 and d["closest_m"] == 0 and d["false_stop_m"] is None
    # stopping elsewhere after passing is the same cause, with a false stop 0.8 m away
    d = diagnose(make_trial(t.trajectory, stopped=True), GOAL, CFG)
    assert d["cause"] == "passed without stopping" and d["false_stop_m"] == pytest.approx(0.8)


def test_a_stop_one_metre_away_is_a_false_stop() -> None:
    d = diagnose(make_trial([[2.0, 0, 0], [1.0, 0, 0]], stopped=True), GOAL, CFG)
    assert d["cause"] == "stopped early" and not d["reached_without_stopping"]
    assert d["false_stop_m"] == pytest.approx(1.0) and d["false_stop_deg"] == 0
    assert diagnose(make_trial([[2.0, 0, 0]], stopped=False), GOAL, CFG)["cause"] == "timed out"
    d = diagnose(make_trial([[1.0, 0, 0], [0.1, 0, 0]], stopped=True), GOAL, CFG)
    assert d["cause"] == "success" and d["false_stop_m"] is None


def test_closure_precision_counts_far_and_turned_pairs_as_wrong() -> None:
    assert TRUTH.precision == pytest.approx(1 / 3, abs=1e-4)
    assert TRUTH.wrong == {(2, 3), (3, 2), (0, 4), (4, 0)}
    assert GraphTruth(POSES, np.zeros((0, 2), np.int64)).precision is None


def test_localised_nodes_a_known_distance_off_are_lost() -> None:
    # the robot walks toward the goal along y = 1.5 while it believes it is on node 1 or 3
    # (recorded on y = 0): 1.5 m off each view it has a node, 1 m less than the true x at view 1
    traj = [[3.0, 1.5, 0], [2.0, 1.5, math.pi / 2], [1.0, 1.5, 0], [0.2, 1.5, 0]]
    trace = [entry(1), entry(1), entry(None), entry(3)]
    d = diagnose(make_trial(traj, stopped=False), GOAL, CFG, trace, TRUTH)
    assert d["nodes"] == [1, 1, None, 3] and d["node_error"][2] is None
    assert d["node_error"][0] == [1.5, 0] and d["node_error"][3] == [1.5, 0]
    assert d["node_error"][1] == [pytest.approx(math.hypot(1, 1.5), abs=1e-3), 90]
    assert d["lost_share"] == 1 and d["goal_localised"]
    assert d["goal_nodes"] == [{"node": 0, "m": 0, "deg": 0}]
    assert d["cause"] == "lost on the way"
    # on the nodes it should be: no longer lost, so the trajectory tells (it timed out)
    near = diagnose(make_trial(traj, False), GOAL, CFG, [entry(1), entry(None)], TRUTH)
    assert near["node_error"][0] == [1.5, 0] and near["lost_share"] == 1  # one of one
    on = [entry(None)] * 4
    assert diagnose(make_trial(traj, False), GOAL, CFG, on, TRUTH)["cause"] == "timed out"


def test_a_followed_wrong_closure_and_a_mis_localised_goal() -> None:
    traj = [[3.0, 0, 0], [3.0, 0.1, 0], [3.0, 0.2, 0]]
    # planned 1 -> 2 -> (wrong closure) -> 3 -> 0, then believed it was at 3
    trace = [entry(1, [1, 2, 3, 0]), entry(3), entry(3)]
    d = diagnose(make_trial(traj, stopped=True), GOAL, CFG, trace, TRUTH)
    assert d["wrong_edges"] == [{"step": 0, "from": 2, "to": 3, "m": 2.802, "deg": 0}]
    assert d["cause"] == "wrong edge taken"  # before "lost", though node 3 is 2.8 m off
    # the same plan, but a bump sent it back to localising on node 1: never crossed
    unfollowed = [entry(1, [1, 2, 3, 0]), entry(1, [1, 2]), entry(2)]
    d = diagnose(make_trial(traj, stopped=True), GOAL, CFG, unfollowed, TRUTH)
    assert d["wrong_edges"] == [] and d["cause"] == "stopped early"
    # a goal matched only to frames 3 m away explains it first
    wrong_goal = [{**e, "goal_nodes": [1, 2]} for e in trace]
    d = diagnose(make_trial(traj, stopped=True), GOAL, CFG, wrong_goal, TRUTH)
    assert not d["goal_localised"] and d["cause"] == "goal mis-localised"
    assert [g["node"] for g in d["goal_nodes"]] == [1, 2]


def test_turning_in_place_for_two_full_turns_is_a_spin() -> None:
    still = [[1.0, 0, math.radians(15 * k)] for k in range(SPIN_STEPS + 1)]
    d = diagnose(make_trial([[2.0, 0, 0], *still], stopped=False), GOAL, CFG)
    assert d["cause"] == "spun in place"
    # one action short of it, or a move in between: it timed out
    short = [[2.0, 0, 0], *still[:-1]]
    assert diagnose(make_trial(short, stopped=False), GOAL, CFG)["cause"] == "timed out"
    moved = [*still[:20], [1.1, 0, 0], *still[20:]]
    assert diagnose(make_trial(moved, stopped=False), GOAL, CFG)["cause"] == "timed out"


def test_a_followed_closure_under_a_metre_off_is_listed_but_no_cause() -> None:
    poses = np.array([[3, 0, 0], [3.6, 0, 0], [0, 0, 0]], np.float32)  # 0 ~ 1 is 0.6 m off
    truth = GraphTruth(poses, np.array([[0, 1]]))
    traj = [[3.0, 0, 0], [3.0, 0.1, 0], [3.0, 0.2, 0]]
    trace = [entry(0, [0, 1, 2], goals=[2]), entry(1, goals=[2]), entry(1, goals=[2])]
    d = diagnose(make_trial(traj, stopped=False), GOAL, CFG, trace, truth)
    assert [w["to"] for w in d["wrong_edges"]] == [1] and d["cause"] == "timed out"


def test_failure_table_counts_each_cause() -> None:
    lost = make_trial([[2.0, 0, 0]], stopped=False)
    lost.diagnosis = {"cause": "lost on the way"}
    plain = make_trial([[2.0, 0, 0], [1.0, 0, 0]], stopped=True)  # no diagnosis: its outcome
    md, rows = failures([lost, plain])
    assert md.splitlines()[0] == "| Method | " + " | ".join(c.capitalize() for c in CAUSES) + " |"
    assert "| M | 0/2 | 0/2 | 1/2 | 0/2 | 0/2 | 0/2 | 1/2 | 0/2 |" in md
    assert rows[0]["lost on the way"] == rows[0]["stopped early"] == 1 and rows[0]["trials"] == 2


@pytest.mark.slow  # ~10 s on a busy CPU: a world, 8 trials, the figures
def test_cli_evaluate_writes_diagnoses(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "eval"
    args = ["evaluate", "--agent", "nav", "--agent", "random", "--trials", "1"]
    args += ["--checkpoint", str(tiny_checkpoints["zsi"]), "--videos", "0"]
    res = runner.invoke(app, [*args, "--set", "max_steps=4", "--out", str(out)])
    assert res.exit_code == 0, res.output
    trials = json.loads((out / "trials.json").read_text())
    name = "ZSI+nav(pixels)"  # the stack on the reach stage's pixel encoder (the default)
    graph = [t for t in trials if t["method"] == name]
    assert len(graph) == 4 and all(t["diagnosis"]["cause"] in CAUSES for t in trials)
    for t in graph:
        d = t["diagnosis"]
        assert len(d["node_error"]) == len(d["nodes"]) >= t["steps"]
        assert len(d["goal_nodes"]) == CFG.nav.goal.nodes and isinstance(d["goal_localised"], bool)
    assert "node_error" not in trials[0]["diagnosis"]  # Random: the trajectory only
    rows = json.loads((out / "summary.json").read_text())["rows"]
    nav = next(r for r in rows if r["method"] == name)
    assert nav["closures"] >= 0 and sum(nav["causes"].values()) == 4
    assert next(r for r in rows if r["method"] == "Random")["closure_precision"] is None
    md = (out / "table.md").read_text()
    assert "| Method | Success | Goal mis-localised | Lost on the way |" in md
    assert md.count(f"| {name} |") == 2
