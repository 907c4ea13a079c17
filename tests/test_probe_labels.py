"""The map-label probe's graph labels (scripts/probes/policy_graph.py) on a hand-made graph."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts" / "probes"))

from policy_graph import graph_labels, optimal_actions, path_actions  # noqa: E402

from vaimitate.learn.odometry import FORWARD, LEFT  # noqa: E402
from vaimitate.navigate.memory import TopoMemory  # noqa: E402


def _graph() -> TopoMemory:
    """Segment 0: frames 0 -> 1 -> 2 -> 3 forward. Segment 1: 4 -left-> 5 -forward-> 6.
    A loop closure joins 2 and 5 (cost 20)."""
    action = np.array([FORWARD, FORWARD, FORWARD, -1, LEFT, FORWARD, -1])
    return TopoMemory.build(np.eye(7, dtype=np.float32), action, np.array([[2, 5]]), 20.0)


def test_optimal_moves_follow_a_closure_one_hop():
    graph = _graph()
    to_goal = graph.cost_to(np.array([6]))
    mask = optimal_actions(graph, to_goal)
    fwd, left = 1 << FORWARD, 1 << LEFT
    # 2's own forward leads to 3, a dead end; across the closure 5's forward reaches the goal
    assert mask.tolist() == [fwd, fwd, fwd, 0, left, fwd, 0]


def test_actions_on_the_path_leave_out_closures():
    graph = _graph()
    masks, hops = graph_labels(graph, np.array([6]))
    assert hops[0].tolist()[:3] == [3, 2, 1]  # 0 -> 1 -> 2 ~ 5 -> 6: three moves
    assert hops[0, 4] == 2 and hops[0, 5] == 1 and hops[0, 6] == 0
    assert hops[0, 3] == 65535  # no way from the dead end
    assert masks[0].tolist() == optimal_actions(graph, graph.cost_to(np.array([6]))).tolist()


def test_pointer_doubling_counts_a_long_chain():
    n = 1000
    to_goal = np.arange(n, dtype=float)[::-1].copy()  # frame k is n - 1 - k moves away
    nxt = np.r_[np.arange(1, n), -9999]
    assert path_actions(to_goal, nxt).tolist() == to_goal.astype(int).tolist()
