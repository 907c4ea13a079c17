"""The belief filter of the `nav` agent (localiser=filter) and the turn algebra of macros.py,
on hand-made graphs whose answers are known."""

from __future__ import annotations

import numpy as np

from vaimitate.navigate.belief import BeliefFilter, closure_matrix, first_actions, successors
from vaimitate.navigate.macros import compress
from vaimitate.navigate.memory import TopoMemory

# two segments: 0 -F-> 1 -R-> 2 -F-> 3 (end) and 4 -L-> 5 -F-> 6 -F-> 7 (end); closure 1 ~ 5
ACTION = np.array([0, 1, 0, -1, 2, 0, 0, -1])
FEATS = np.eye(8, dtype=np.float32)


def graph(pairs=((1, 5),)) -> TopoMemory:
    return TopoMemory.build(FEATS, ACTION, np.asarray(pairs, np.int64).reshape(-1, 2), 20.0)


def near(ui: np.ndarray, uj: np.ndarray) -> np.ndarray:
    return (ui * uj).sum(1)  # one-hot features: 1 at the same frame, 0 elsewhere


def test_successors_follow_recorded_and_reversed_edges() -> None:
    s = successors(graph())
    assert s[0].tolist() == [1, -1, 3, -1, -1, 6, 7, -1]  # forward: recorded only
    assert s[1].tolist() == [-1, 2, -1, -1, -1, 4, -1, -1]  # right: 1 -> 2, and 5 -> 4 undoes L
    assert s[2].tolist() == [-1, -1, 1, -1, 5, -1, -1, -1]  # left: 2 -> 1 undoes R, 4 -> 5


def test_closure_matrix_is_row_stochastic() -> None:
    c = closure_matrix(graph()).toarray()
    assert np.allclose(c.sum(1), 1)
    assert c[1, 5] == 1 and c[5, 1] == 1 and c[0, 0] == 1


def test_predict_moves_the_belief_along_the_action() -> None:
    f = BeliefFilter(graph(), spread=0.0, stay=0.0, floor=0.01, reseed=0.0, top=3)
    f.belief[:] = 0
    f.belief[0] = 1
    f.predict(0)
    assert f.belief[1] == 1
    f.predict(0, moved=False)  # blocked: it stays
    assert f.belief[1] == 1
    f.predict(3)  # a no-op moves nothing
    assert f.belief[1] == 1
    # node 1 has no forward edge, its closure 5 has: with spread the belief crosses it
    f.spread = 0.5
    f.predict(0)
    assert np.argmax(f.belief) == 6
    # a routed node's belief goes where its plan said, whole
    f.belief[:] = 0
    f.belief[1] = 1
    f.spread = 0.0
    f.stay = 0.1
    f.predict(0, routed=(np.array([1]), np.array([6])))
    assert f.belief[6] == 1


def test_update_locates_the_view_and_reseed_recovers() -> None:
    f = BeliefFilter(graph(), spread=0.0, stay=0.0, floor=0.01, reseed=0.0, top=3)
    f.update(near, FEATS[6])
    assert f.best(1)[0][0] == 6 and f.belief[6] > 0.9
    # a belief sure of the wrong node: without reseed one view barely moves it, with reseed
    # the view's own node takes a share at once
    f.belief[:] = 0
    f.belief[2] = 1
    f.update(near, FEATS[6])
    assert f.best(1)[0][0] == 2
    f.reseed = 0.3
    f.belief[:] = 0
    f.belief[2] = 1
    f.update(near, FEATS[6])
    assert f.belief[6] >= 0.3


def test_first_actions_cross_closures_to_the_first_move() -> None:
    g = graph()
    to_goal = g.cost_to(np.array([7]))
    steps = first_actions(g, g.cost, to_goal, np.array([0, 1, 5, 7, 3]))
    assert steps[0][0] == 0  # 0 -F-> 1 ~ 5 -F-> 6 -F-> 7
    assert steps[1][0] == 0 and g.cost.indices[steps[1][1]] == 6  # via the closure to 5
    assert steps[2][0] == 0 and steps[3] is None and steps[4] is None  # goal; no path


def test_compress_cancels_turns_the_short_way() -> None:
    assert compress([1, 2, 0, 3, 1, 1, 2]) == [0, 1]
    assert compress([1] * 20 + [0], full_turn=24) == [2] * 4 + [0]
    assert compress([3, 3]) == []
