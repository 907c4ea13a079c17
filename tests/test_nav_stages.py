"""The nav agent's decisions on hand-built graphs and maps, each answer worked out by hand.

The scorer is the product's own ``FeatureScore`` (P(same place) a steep logistic of the unit
feature distance: 1 for equal views, 0 for orthogonal ones, 0.5 at the threshold 0.3), so a
view's match is set by where its feature vector lies. The stages are the product's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import nav_config
from vaimitate.config import FORWARD, LEFT, NOOP, RIGHT, FitConfig
from vaimitate.learn.system import VARSystem
from vaimitate.models.reach import PairHeads
from vaimitate.navigate.nav.agent import STOP, NavAgent
from vaimitate.navigate.nav.drive import FreeSpace, Lattice, MapDrive
from vaimitate.navigate.nav.localise import Localiser, MapFixes
from vaimitate.navigate.nav.pose import carry, dead_reckon
from vaimitate.navigate.nav.scores import FeatureScore
from vaimitate.navigate.nav.stop import MOST_MOVES, StopRule, homing_moves, turns_only
from vaimitate.navigate.nav.topo import FAILED, TopoMemory

D = 16
STEPS = (0.1, 90.0)  # a forward step of 0.1 m, turns of 90 degrees: four headings


def scorer() -> FeatureScore:
    system = VARSystem(FitConfig(dim=8))
    system.stop_threshold.fill_(0.3)
    return FeatureScore(system, PairHeads(D, 8))


def near(k: int, d: float) -> np.ndarray:
    """A unit vector at unit distance ``d`` from e_k (towards the last axis)."""
    theta = 2 * math.asin(d / 2)
    v = np.zeros(D, np.float32)
    v[k], v[-1] = math.cos(theta), math.sin(theta)
    return v


def feats(n: int) -> np.ndarray:
    return np.eye(D, dtype=np.float32)[:n].copy()


def agent(u, action, segment, pairs, metric_map, *sets: str) -> NavAgent:
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    memory = TopoMemory.build(u, np.asarray(action), np.asarray(segment), pairs, 20.0)
    cfg = nav_config("goal.nodes=1", "graph.window=0", *sets)
    return NavAgent("test", lambda v: v, scorer(), memory, cfg, STEPS, metric_map)


def corridor_agent(*sets: str) -> NavAgent:
    """Frames 0-5, five recorded forward moves; the goal is frame 5. The map puts frames 1-5
    0.1 m apart along +y facing +y, and frame 0 at the origin facing +x: the graph's plan says
    forward, the drive turns left first."""
    pose = np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.1 * k, math.pi / 2] for k in range(1, 6)])
    mapped = (pose, np.zeros(6, np.int64))
    return agent(feats(6), [0, 0, 0, 0, 0, -1], [0] * 6, np.zeros((0, 2), int), mapped, *sets)


def test_the_drive_acts_where_it_has_a_map_pose_and_the_plan_where_it_has_none() -> None:
    a = corridor_agent()
    a.reset(np.eye(D, dtype=np.float32)[5], np.random.default_rng(0))
    assert a.goal_nodes == [5] and a.drive is not None
    # the view is frame 0's, sure (P ~ 1): a fix at (0, 0) facing +x; the goal's place is
    # frame 5's, (0, 0.5) facing +y: one left turn, then four steps
    assert a.act(np.eye(D, dtype=np.float32)[0]) == LEFT
    assert a.trace[-1]["plan"] == [0] and a.drive.drove == 1  # the drive acted
    # the same view unsure (P 0.42 < same_p): no fix, no map pose, the graph's plan acts
    b = corridor_agent()
    b.reset(np.eye(D, dtype=np.float32)[5], np.random.default_rng(0))
    assert b.act(near(0, 0.31)) == FORWARD
    assert b.trace[-1]["plan"] == [0, 1, 2, 3, 4, 5] and b.drive.drove == 0
    # without the drive (execute=macro) the plan acts on the sure view too
    c = corridor_agent("execute=macro")
    c.reset(np.eye(D, dtype=np.float32)[5], np.random.default_rng(0))
    assert c.drive is None and c.act(np.eye(D, dtype=np.float32)[0]) == FORWARD


def test_after_a_bump_the_plan_fails_the_edge_and_replans_round_it() -> None:
    """Segment A: 0 -F-> 1 -F-> 2 (the goal); segment B: 3 -L-> 4 -F-> 5 -F-> 6, with closures
    0~3 and 2~6; frame 3 looks like 0 and 6 like 2. The first plan is A's forward moves; blocked
    at once, edge 0 -> 1 fails, and the new plan from 0 is the closure to 3 and B's moves: its
    chunk starts with the left turn."""
    u = feats(7)
    u[3], u[6] = near(0, 0.05), near(2, 0.05)
    a = agent(
        u, [0, 0, -1, 2, 0, 0, -1], [0] * 3 + [1] * 4, [[0, 3], [2, 6]], None, "execute=macro"
    )
    a.reset(u[2], np.random.default_rng(0))
    edge = a.costs.edge(0, 1)
    assert a.act(u[0]) == FORWARD and a.plan.plan == [0, 1, 2]
    a.bumped()  # the trial loop: the move was blocked, the view is the same
    assert a.act(u[0]) == LEFT
    assert a.costs.cost.data[edge] == FAILED and a.memory.cost.data[edge] != FAILED
    assert a.plan.plan == [0, 3, 4, 5, 6, 2] and a.plan.queue == [FORWARD, FORWARD]
    assert np.array_equal(a.odo, np.zeros(3))  # the blocked move moved nothing
    a.reset(u[2], np.random.default_rng(0))
    assert a.costs.cost.data[edge] != FAILED  # a failed edge is that trial's only


def test_localising_tracks_the_plan_unless_a_frame_elsewhere_is_clearly_better() -> None:
    """Plan 0-1-2-3; the view is frame 7's exactly. Frame 2 at distance 0.2 scores P 0.97,
    within the margin (0.2) of frame 7's 1.0: tracking holds at index 2. At distance 0.29 it
    scores 0.58: frame 7 wins and the caller replans from it."""
    for d, want in ((0.2, (2, 2)), (0.29, (7, None))):
        u = feats(8)
        u[2] = near(7, d)
        where = Localiser(scorer(), u, nav_config())
        to_goal = np.zeros(8)
        assert where.locate(u[7].copy(), to_goal, [0, 1, 2, 3], lo=1) == want
    # a frame without a path to the goal is passed over for one with a path
    u = feats(8)
    u[2] = near(7, 0.2)
    to_goal = np.r_[np.zeros(7), np.inf]
    assert Localiser(scorer(), u, nav_config()).locate(u[7].copy(), to_goal, [], None) == (2, None)


def stop_rule(pose: np.ndarray | None, *sets: str) -> StopRule:
    """A stop on frames 0-5 whose goal node is frame 4; the goal view looks like frame 5."""
    rule = StopRule(scorer(), Localiser(scorer(), feats(6), nav_config()), nav_config(*sets), STEPS)
    rule.where.cfg = rule.cfg
    rule.map = None if pose is None else (pose, np.zeros(len(pose), np.int64))
    rule.reset(np.eye(D, dtype=np.float32)[5], [4])
    return rule


def test_the_stop_fires_after_its_count_of_views_and_not_under_the_maps_veto() -> None:
    goal, other, to_goal = (
        np.eye(D, dtype=np.float32)[5],
        np.eye(D, dtype=np.float32)[0],
        np.zeros(6),
    )
    rule = stop_rule(None, "stop.views=3")
    fired = []
    for view in (goal, goal, other, goal, goal, goal):
        v = view.copy()
        rule.score(v)
        fired.append(rule.fires(v, to_goal))
    assert fired == [False, False, False, False, False, True]  # a view unlike it restarts
    # the view's best frame (5) 1.5 m from the goal node's place: a look-alike, vetoed
    pose = np.zeros((6, 3))
    for x, vetoed in ((1.5, True), (0.6, False)):
        pose[5, 0] = x
        rule = stop_rule(pose)
        v = goal.copy()
        rule.score(v)
        assert rule.fires(v, to_goal) is not vetoed and rule.vetoed is vetoed
    rule = stop_rule(pose, "stop.veto_m=0")  # off: the rule alone
    rule.score(goal)
    assert rule.fires(goal.copy(), to_goal) and not rule.vetoed
    # too far on the graph: no frame of the view's place within stop.hops of a goal node
    rule.score(goal)
    assert not rule.fires(goal.copy(), np.full(6, 11.0))


def test_homing_ends_at_the_nearest_point_its_steps_reach() -> None:
    """Worked by hand with steps of 0.1 m and 15-degree turns."""
    zero = np.zeros(3)
    # 0.53 m ahead: five steps leave 0.03 m, a sixth would leave 0.07 m
    assert homing_moves(zero, np.array([0.53, 0, 0]), 0.1, 15.0, tol=0.01) == [FORWARD] * 5
    assert homing_moves(zero, np.array([0.53, 0, 0]), 0.1, 15.0, tol=0.2) == [FORWARD] * 4
    # 0.6 m to the left facing back: six left turns face it, five steps (0.1 m left, under
    # tol 0.15), six more face the goal's heading
    left = homing_moves(zero, np.array([0.0, 0.6, math.pi]), 0.1, 15.0, tol=0.15)
    assert left == [LEFT] * 6 + [FORWARD] * 5 + [LEFT] * 6
    assert homing_moves(zero, np.array([0.05, 0.0, 0.1]), 0.1, 15.0, tol=0.2) == []
    far = homing_moves(zero, np.array([-3.0, 0.0, math.pi / 2]), 0.1, 15.0, tol=0.05)
    assert len(far) > MOST_MOVES and far[-6:] == [RIGHT] * 6  # capped approach, full turns
    assert turns_only([FORWARD, LEFT, FORWARD, RIGHT, LEFT, LEFT]) == [LEFT, LEFT]
    assert turns_only([RIGHT, FORWARD, RIGHT]) == [RIGHT, RIGHT] and turns_only([FORWARD]) == []
    # the stop's homing: from the view's best frame (5, at the origin) to the goal node's
    # place (frame 4) 0.53 m ahead, inside 0.35-1.0 m; 0.2 m ahead is inside already
    goal = np.eye(D, dtype=np.float32)[5]
    for x, moves in ((0.53, [FORWARD] * 5), (0.2, None), (2.0, None)):
        pose = np.zeros((6, 3))
        pose[4, 0] = x
        rule = stop_rule(pose, "stop.p=0.0")
        rule.score(goal)
        steps = [FORWARD] * 5 if moves else None
        assert rule.home(goal.copy(), None, arriving=False) == steps, x
    # arrival: the same place 0.53 m off is within arrive_m 0.6, but only once the goal view
    # scores arrive_goal_p with the view
    pose = np.zeros((6, 3))
    pose[4, 0] = 0.53
    rule = stop_rule(pose, "stop.arrive_m=0.6")
    rule.score(np.eye(D, dtype=np.float32)[0])  # the goal view does not look like it
    assert rule.home(goal.copy(), None, arriving=True) is None
    rule.score(goal)
    assert rule.home(goal.copy(), None, arriving=True) == [FORWARD] * 5
    assert stop_rule(pose, "stop.arrive_m=0").home(goal.copy(), None, arriving=True) is None


def test_the_agent_stops_homes_and_a_blocked_step_leaves_only_the_turns() -> None:
    """The goal view is frame 5's, and the view too: the stop fires at once. The map puts the
    goal's place (frame 4's, facing +y) 0.5 m ahead of frame 5, inside 0.35-1.0 m: homing is
    five steps, then a 90-degree left turn. The second step is blocked: only the left turn is
    left, then STOP."""
    pose = np.zeros((6, 3))
    pose[4] = [0.5, 0.0, math.pi / 2]
    mapped = (pose, np.zeros(6, np.int64))
    a = agent(feats(6), [0, 0, 0, 0, 0, -1], [0] * 6, [], mapped, "execute=macro")
    goal = np.eye(D, dtype=np.float32)[5]
    a.reset(goal, np.random.default_rng(0))
    a.goal_nodes[:] = [4]  # the stop's place is frame 4's
    a.stop.reset(goal, [4])
    assert a.act(goal.copy()) == FORWARD and a.trace[-1]["event"] == "stop"
    assert a.homing == [FORWARD] * 4 + [LEFT]
    assert a.act(goal.copy()) == FORWARD
    a.bumped()
    assert a.act(goal.copy()) == LEFT and a.act(goal.copy()) == STOP


def test_the_lattice_drives_down_a_corridor_by_hand() -> None:
    """Visited positions every 0.1 m along y = 0 from x = 0 to 1: cells of 0.05 m, a forward
    step is two cells. The start cell's centre is (0.025, 0.025); nine steps put it at 0.925,
    0.079 m from the goal (1, 0): within drive.goal_m 0.1. Facing +y it turns right first,
    facing -y left, facing +x it steps."""
    xy = np.stack([np.linspace(0, 1, 11), np.zeros(11)], 1)
    lattice = Lattice(FreeSpace(xy, 0.1), 0.1, 90.0)
    values = lattice.values(np.array([1.0, 0.0, 0.0]), 0.1, 30.0)
    start = np.array([0.0, 0.0, 0.0])
    assert values.ravel()[lattice.state(start)] == 9
    assert lattice.action(values, start) == FORWARD
    assert lattice.action(values, np.array([0.0, 0.0, math.pi / 2])) == RIGHT
    assert lattice.action(values, np.array([0.0, 0.0, -math.pi / 2])) == LEFT
    assert lattice.action(values, np.array([0.95, 0.0, 0.0])) is None  # at the goal
    assert lattice.action(values, np.array([0.0, 3.0, 0.0])) is None  # off the free cells
    lattice.block(start)  # a bump: no forward move from here, the cell ahead not free
    assert lattice.action(lattice.values(np.array([1.0, 0.0, 0.0]), 0.1, 30.0), start) != FORWARD


def test_a_bump_while_driving_yields_to_the_plan_for_its_views() -> None:
    xy = np.stack([np.linspace(0, 1, 11), np.zeros(11)], 1)
    pose = np.c_[xy, np.zeros(11)]
    drive = MapDrive(pose, np.zeros(11, np.int64), [10], nav_config(), *STEPS)
    odo = np.zeros(3)
    assert drive.action(1, odo, 0, 1.0, False, NOOP) == FORWARD and drive.driving
    odo = dead_reckon(odo, FORWARD, False, *STEPS)
    assert drive.action(2, odo, 1, 1.0, True, FORWARD) is None  # bumped while driving
    assert all(drive.action(v, odo, 1, 1.0, False, LEFT) is None for v in range(3, 12))
    assert drive.action(12, odo, 1, 1.0, False, LEFT) is not None  # drive.yield_views = 10


def test_dead_reckoning_carries_an_earlier_fix_by_the_moves_since() -> None:
    odo = np.zeros(3)
    for action, blocked in ((FORWARD, False), (LEFT, False), (FORWARD, True), (FORWARD, False)):
        odo = dead_reckon(odo, action, blocked, 0.1, 90.0)
    assert np.allclose(odo, [0.1, 0.1, math.pi / 2])  # the blocked move moved nothing
    # a fix at (1, 2) facing -y when the agent's own pose was (0.1, 0, 0): since then it
    # turned left (to face +x on the map) and stepped once: (1.1, 2)
    fix = np.array([1.0, 2.0, -math.pi / 2])
    assert np.allclose(carry(fix, np.array([0.1, 0.0, 0.0]), odo), [1.1, 2.0, 0.0])
    assert np.allclose(carry(fix, odo, odo), fix)  # no move: the fix itself
    # the vote: two fixes agree, a look-alike 1 m off is an outlier
    fixes = MapFixes(window=3)
    for view, x in ((1, 0.0), (2, 0.02), (3, 1.0)):
        fixes.add(view, np.zeros(3), np.array([x, 0.0, 0.1]))
    assert np.allclose(fixes.estimate(3, np.zeros(3)), [0.01, 0.0, 0.1])
    assert fixes.estimate(6, np.zeros(3)) is None  # all out of the window


@pytest.mark.parametrize("key", ["nav.drive_p", "nav.localiser", "nav.stop_where", "nav.home"])
def test_a_removed_setting_is_refused_in_one_line(key: str) -> None:
    from vaimitate.config import ConfigError, EvalConfig, load

    with pytest.raises(ConfigError) as err:
        load(EvalConfig, overrides=[f"{key}=1"])
    assert "unknown config key" in str(err.value) and "\n" not in str(err.value)
