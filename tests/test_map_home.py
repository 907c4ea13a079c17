"""Homing on the metric map where the stop fires (navigate/map_home.py, the nav agent's
``map_home_*``): the moves, the goal's place, and the agent running them in the real room."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.agents import STOP
from vaimitate.navigate.map_home import (
    FORWARD,
    LEFT,
    MOST_MOVES,
    RIGHT,
    carry,
    dead_reckon,
    goal_place,
    homing_moves,
    plan_home,
    turns_only,
)
from vaimitate.navigate.nav_agent import NavAgent, still_after
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World


def test_homing_drives_to_the_goal_then_turns_to_its_heading() -> None:
    ahead = homing_moves(np.zeros(3), np.array([0.5, 0.0, 0.0]), 0.1, 15.0, tol=0.2)
    assert ahead == [FORWARD] * 3  # 0.5 m, stopping within 0.2 m
    left = homing_moves(np.zeros(3), np.array([0.0, 0.6, math.pi]), 0.1, 15.0, tol=0.15)
    # six left turns face it, five steps reach it, six more face the goal's heading
    assert left == [LEFT] * 6 + [FORWARD] * 5 + [LEFT] * 6
    behind_right = homing_moves(np.zeros(3), np.array([0.0, -0.4, 0.0]), 0.1, 15.0, tol=0.1)
    assert behind_right[:6] == [RIGHT] * 6 and behind_right[-6:] == [LEFT] * 6
    # without the last turns it ends facing the way it drove
    assert homing_moves(np.zeros(3), np.array([0.0, 0.6, math.pi]), 0.1, 15.0, 0.15, False) == (
        [LEFT] * 6 + [FORWARD] * 5
    )
    assert homing_moves(np.zeros(3), np.array([0.05, 0.0, 0.1]), 0.1, 15.0, tol=0.2) == []


def test_a_blocked_step_home_still_turns_the_robot_to_the_goals_heading(
    world: World, tiny_checkpoints: dict[str, Path], blocked_pose: tuple[float, float, float]
) -> None:
    """Homing toward a goal place beyond a wall: the first forward move is blocked, so the
    approach ends, but the robot still turns to the goal's heading before it STOPs (the plan's
    net turn), where it used to stop facing the wall. The cap never cuts those turns."""
    assert turns_only([FORWARD, LEFT, FORWARD, RIGHT, LEFT, LEFT]) == [LEFT, LEFT]
    assert turns_only([RIGHT, FORWARD, RIGHT]) == [RIGHT, RIGHT] and turns_only([FORWARD]) == []
    far = homing_moves(np.zeros(3), np.array([-3.0, 0.0, math.pi / 2]), 0.1, 15.0, tol=0.05)
    assert len(far) > MOST_MOVES and far[-6:] == [RIGHT] * 6  # capped approach, full turns
    system = load_system(tiny_checkpoints["ours"])
    x, y, yaw = blocked_pose
    world.robot.set_pose(x, y, yaw)
    view = to_model_view(world.render()[None])[0]
    cfg = NavConfig(execute="macro", map_home_max=1.0, arrive_m=0.0, map_veto_m=0.0)
    agent = make_nav_agent(system, tiny_checkpoints["ours"], cfg)
    agent.reset(view, np.random.default_rng(0))
    n = len(agent.u)
    here = int(np.setdiff1d(np.arange(n), agent.goal_nodes)[0])
    agent.map_pose, agent.map_part = np.zeros((n, 3)), np.zeros(n, np.int64)
    agent.map_pose[here] = [0.0, 0.0, 0.0]
    agent.map_pose[agent.goal_nodes] = [0.5, 0.0, math.pi / 2]  # 0.5 m ahead, facing left
    agent._matched, agent._match = view, (np.array([here]), np.array([1.0]))
    moves = [agent._stop(view)]
    while moves[-1] != STOP:
        if world.step(moves[-1]):
            agent.bumped()
        moves.append(agent.act(to_model_view(world.render()[None])[0]))
    assert moves[0] == FORWARD and moves[1:-1] == [LEFT] * 6  # blocked, then the turns
    assert world.pose[:2] == (x, y) and abs(world.pose[2] - (yaw + math.pi / 2)) < 0.14


def test_homing_under_half_a_step_ends_at_the_nearest_point_and_does_not_turn_back() -> None:
    """A tolerance under half a forward step: the approach stops where the next step would not
    get nearer (0.53 m ahead: five steps leave 0.03 m, a sixth would leave 0.07 m), instead of
    overshooting and turning round; above half a step the guard never fires."""
    goal = np.array([0.53, 0.0, 0.0])
    assert homing_moves(np.zeros(3), goal, 0.1, 15.0, tol=0.01) == [FORWARD] * 5
    assert homing_moves(np.zeros(3), goal, 0.1, 15.0, tol=0.05) == [FORWARD] * 5
    assert homing_moves(np.zeros(3), goal, 0.1, 15.0, tol=0.2) == [FORWARD] * 4
    # beside the line of travel: it turns toward the goal, then stops at the nearest point
    side = homing_moves(np.zeros(3), np.array([0.3, 0.1, 0.0]), 0.1, 15.0, tol=0.01)
    assert side.count(FORWARD) == 3 and len(side) <= 3 + 2 * 3 and side[-1] != FORWARD
    rng = np.random.default_rng(0)
    for _ in range(200):  # never the round-12 loop: a plan home within 0.6 m (12 turns to
        # face the goal, 6 steps, 12 to its heading at most) ends inside MOST_MOVES
        start = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-math.pi, math.pi)]
        r, a = rng.uniform(0, 0.6), rng.uniform(-math.pi, math.pi)
        end = start + [r * math.cos(a), r * math.sin(a), rng.uniform(-math.pi, math.pi)]
        assert len(homing_moves(start, end, 0.1, 15.0, tol=0.01)) < MOST_MOVES


def test_the_goal_place_is_the_median_of_its_nodes_on_the_best_ones_map() -> None:
    pose = np.array([[0, 0, 0.5], [0.2, 0, 0], [0.1, 0.3, 0], [9, 9, 0]], float)
    part = np.array([0, 0, 0, 1])
    place = goal_place(pose, part, [1, 0, 3, 2])  # node 3 is on another part of the map
    assert np.allclose(place, [0.1, 0.0, 0.0])  # median of nodes 1, 0, 2; node 1's heading


def test_goal_place_m_keeps_the_nodes_beside_the_best_one() -> None:
    """Four nodes, the best at the goal and three strung 0.6-1.0 m from it on one side (as a
    goal view's look-alikes lie): their median lands 0.7 m off, the nodes within 0.3 m of the
    best stay at the goal; nodes on another part are left out either way."""
    pose = np.array([[0, 0, 0], [-0.6, 0, 0], [-0.8, 0, 0], [-1.0, 0, 0], [0.1, 0, 0]], float)
    part = np.array([0, 0, 0, 0, 1])
    nodes = [0, 1, 2, 4, 3]
    assert np.allclose(goal_place(pose, part, nodes), [-0.7, 0, 0])  # today's: pulled back
    assert np.allclose(goal_place(pose, part, nodes, near_m=0.3), [0, 0, 0])
    assert np.allclose(goal_place(pose, part, nodes, near_m=0.7), [-0.3, 0, 0])  # 0 and 1


def test_goal_place_centre_hedges_between_look_alikes() -> None:
    """The best node at the goal, two more at a look-alike 0.8 m to its side and one across
    the room: the median within 1 m lands on the look-alike (0.8 m from the goal), the box's
    centre 0.4 m from both; with the look-alike best it is the same point. One node alone is
    its own place under either rule."""
    pose = np.array([[0, 0, 0.3], [0, 0.8, 0], [0, 0.8, 0], [3, 3, 0]], float)
    part = np.zeros(4, int)
    assert np.allclose(goal_place(pose, part, [0, 1, 2, 3], 1.0), [0, 0.8, 0.3])
    assert np.allclose(goal_place(pose, part, [0, 1, 2, 3], 1.0, "centre"), [0, 0.4, 0.3])
    assert np.allclose(goal_place(pose, part, [1, 0, 2, 3], 1.0, "centre"), [0, 0.4, 0])
    assert np.allclose(goal_place(pose, part, [3, 0], 1.0, "centre"), [3, 3, 0])


def test_the_agent_homes_on_the_map_before_it_stops(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    world.robot.set_pose(0.0, 0.0, 0.0)
    view = to_model_view(world.render()[None])[0]
    off, on = (
        make_nav_agent(
            system,
            tiny_checkpoints["ours"],
            # the macro agent: the drive (execute=map, the default) reads the map as well
            NavConfig(execute="macro", map_home_max=m, arrive_m=a, map_veto_m=v),
        )
        for m, a, v in ((0.0, 0.0, 0.0), (1.0, 0.5, 1.0))
    )
    assert off.map_pose is None and on.map_pose is not None
    for agent in (off, on):
        agent.reset(view, np.random.default_rng(0))
        # a map whose goal nodes sit 0.4 m ahead of the node the view matches, facing left
        # (the room blocks a step from 0.5 m on)
        n = len(agent.u)
        agent.map_pose, agent.map_part = np.zeros((n, 3)), np.zeros(n, np.int64)
        agent.map_pose[agent.goal_nodes] = [0.4, 0.0, math.pi / 2]
        here = int(np.setdiff1d(np.arange(n), agent.goal_nodes)[0])
        agent._matched, agent._match = view, (np.array([here]), np.array([1.0]))
    assert off._stop(view) == STOP  # no homing when it is off
    # the real room: drive the moves the agent gives until it stops
    moves = [on._stop(view)]
    while moves[-1] != STOP:
        blocked = world.step(moves[-1])
        if blocked:
            on.bumped()
        moves.append(on.act(to_model_view(world.render()[None])[0]))
    # to the nearest point its steps reach (map_home_tol 0.05, under half a step), then turn
    assert moves[:-1] == [FORWARD] * 4 + [LEFT] * 6
    x, y, yaw = world.pose
    assert math.hypot(x - 0.4, y) <= 0.05 + 1e-6 and abs(yaw - math.pi / 2) < 0.14


def test_arrival_homes_only_near_the_goals_place_on_its_part_of_the_map() -> None:
    pose = np.array([[0, 0, 0], [0.6, 0, 0], [0.62, 0.02, 0], [3, 0, 0], [0.6, 0, 0]], float)
    part = np.array([0, 0, 0, 0, 1])
    cfg = NavConfig(arrive_m=0.7, arrive_tol=0.2)  # round 9's tolerance: the steps below
    goal = [1, 2]  # their place: (0.61, 0.01), heading 0
    assert plan_home(pose, part, 0, goal, cfg, 0.1, 15.0, True) == [FORWARD] * 5  # 0.61 m
    assert plan_home(pose, part, 3, goal, cfg, 0.1, 15.0, True) is None  # 2.4 m away: drive on
    assert plan_home(pose, part, 4, goal, cfg, 0.1, 15.0, True) is None  # another part of the map
    assert plan_home(pose, part, 1, goal, cfg, 0.1, 15.0, True) == []  # there already: STOP
    off = NavConfig(arrive_m=0.0)
    assert plan_home(pose, part, 0, goal, off, 0.1, 15.0, True) is None
    # round 12: the goal's place from its best k nodes, and the homing's own tolerance
    pose = np.array([[0, 0, 0], [0.6, 0, 0], [1.6, 0, 0], [1.6, 0, 0]], float)
    part, goal = np.zeros(4, np.int64), [1, 2, 3]  # all three: (1.6, 0); the best one: (0.6, 0)
    assert plan_home(pose, part, 0, goal, cfg, 0.1, 15.0, True) is None  # 1.6 m: drive on
    for tol, ahead in ((0.15, 5), (0.35, 3)):
        best = NavConfig(arrive_m=0.7, arrive_goal_k=1, arrive_tol=tol)
        assert plan_home(pose, part, 0, goal, best, 0.1, 15.0, True) == [FORWARD] * ahead
    # the stop's homing keeps all of them and map_home_tol (1.6 m is past map_home_max)
    assert plan_home(pose, part, 0, goal, best, 0.1, 15.0, False) is None


def arrival_agent(world: World, ckpt: Path, cfg: NavConfig) -> tuple[NavAgent, np.ndarray]:
    """A nav agent at (0, 0, 0) in the room, on a hand-made map: the goal's nodes 0.6 m ahead,
    the view's best node (P 0.9) at the robot; with the view."""
    world.robot.set_pose(0.0, 0.0, 0.0)
    view = to_model_view(world.render()[None])[0]
    agent = make_nav_agent(load_system(ckpt), ckpt, cfg)
    assert agent.map_pose is not None  # arrival needs the map without stop homing
    agent.reset(view, np.random.default_rng(0))
    n = len(agent.u)
    here = int(np.setdiff1d(np.arange(n), agent.goal_nodes)[0])
    agent.map_pose, agent.map_part = np.zeros((n, 3)), np.zeros(n, np.int64)
    agent.map_pose[agent.goal_nodes] = [0.6, 0.0, 0.0]
    agent._matched, agent._match = view, (np.array([here]), np.array([0.9]))
    return agent, view


def test_the_agent_homes_where_the_map_says_it_has_arrived(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    # a stop rule that never passes: only the map can end the trial (round 9's tolerance; the
    # room blocks a step from 0.5 m on)
    cfg = NavConfig(map_home_max=0.0, arrive_m=0.7, stop_p=1.0, arrive_tol=0.2)
    agent, view = arrival_agent(world, tiny_checkpoints["ours"], cfg)
    assert agent._arrival(view) is None  # the view's score with the goal is below 0.1
    agent.goal_p = (0.3, 0.3)
    assert agent._arrival(view) == [FORWARD] * 4
    sure = agent.cfg
    agent.cfg = NavConfig(map_home_max=0.0, arrive_m=0.7, arrive_p=0.95, stop_p=1.0)
    assert agent._arrival(view) is None  # the view's best node is not sure enough
    agent.cfg = NavConfig(map_home_max=0.0, arrive_m=0.5, stop_p=1.0)
    assert agent._arrival(view) is None  # 0.6 m: not arrived
    agent.cfg = sure
    moves = [agent._finish(view)]
    while moves[-1] != STOP:
        if world.step(moves[-1]):
            agent.bumped()
        moves.append(agent.act(to_model_view(world.render()[None])[0]))
    assert moves[:-1] == [FORWARD] * 4
    assert agent.trace[0]["event"] == "arrive"
    assert math.hypot(world.pose[0] - 0.6, world.pose[1]) <= 0.2 + 1e-6


def test_after_turning_in_place_arrival_needs_no_goal_score(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    """nav.arrive_stuck (round 23): the views in place are counted (a turn or a blocked move
    adds one, a forward move that went through resets), and from that many on, arrival asks the
    map alone; below it, or with the setting off, the goal's score still has to pass."""
    counts, still = [], 0
    for action, blocked in ((LEFT, False), (FORWARD, True), (RIGHT, False), (FORWARD, False)):
        still = still_after(still, action, blocked)
        counts.append(still)
    assert counts == [1, 2, 3, 0]
    cfg = NavConfig(map_home_max=0.0, arrive_m=0.7, stop_p=1.0, arrive_tol=0.2, arrive_stuck=3)
    agent, view = arrival_agent(world, tiny_checkpoints["ours"], cfg)
    agent.goal_p = (0.0, 0.0)  # the view does not look like the goal
    agent.still = 2
    assert agent._arrival(view) is None
    agent.still = 3
    assert agent._arrival(view) == [FORWARD] * 4
    agent.cfg = dataclasses.replace(cfg, arrive_stuck=0)
    agent.still = 100
    assert agent._arrival(view) is None  # off: the goal's score still decides


def test_nearer_than_the_gate_the_agent_only_turns_to_the_goals_heading() -> None:
    pose = np.array([[0, 0, 0], [0.1, 0, math.pi / 2], [3, 0, 0]], float)
    part = np.zeros(3, np.int64)
    at_once, turn = NavConfig(), NavConfig(map_home_turn=True)
    assert plan_home(pose, part, 0, [1], at_once, 0.1, 15.0) is None  # 0.1 m: inside, stop
    assert plan_home(pose, part, 0, [1], turn, 0.1, 15.0) == [LEFT] * 6  # no step, 90° turned
    assert plan_home(pose, part, 2, [1], turn, 0.1, 15.0) is None  # 2.9 m: a look-alike, stop


def test_dead_reckoning_carries_an_earlier_fix_by_the_moves_since() -> None:
    odo = np.zeros(3)
    for action, blocked in ((FORWARD, False), (LEFT, False), (FORWARD, True), (FORWARD, False)):
        odo = dead_reckon(odo, action, blocked, 0.1, 90.0)
    assert np.allclose(odo, [0.1, 0.1, math.pi / 2])  # the blocked move moved nothing
    # a fix at map pose (1, 2) facing -y, matched when the agent's own pose was (0.1, 0, 0):
    # since then it turned left and stepped once, so on the map it is at (1, 2 - 0.0) + 0.1 east
    fix = np.array([1.0, 2.0, -math.pi / 2])
    now = carry(fix, np.array([0.1, 0.0, 0.0]), odo)
    assert np.allclose(now, [1.1, 2.0, 0.0])
    assert np.allclose(carry(fix, odo, odo), fix)  # no move: the fix itself


def test_arrival_waits_for_a_fix_its_dead_reckoning_confirms(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    """With ``arrive_confirm``, a best node near the goal's place that no earlier fix of the
    last ``arrive_confirm`` views, carried forward by the moves since, lands near (a look-alike
    seen once) does not end the trial; one that one does, does."""
    system = load_system(tiny_checkpoints["ours"])
    world.robot.set_pose(0.0, 0.0, 0.0)
    view = to_model_view(world.render()[None])[0]
    cfg = NavConfig(map_home_max=0.0, arrive_m=0.7, stop_p=1.0, arrive_confirm=3, arrive_tol=0.2)
    agent = make_nav_agent(system, tiny_checkpoints["ours"], cfg)
    n = len(agent.u)

    def trial() -> tuple[int, int, int]:
        """A fresh trial on a hand-made map: nodes a at 0 m, b 0.1 m ahead, far 2 m ahead,
        the goal's 0.65 m ahead (a and b near it, far not)."""
        agent.reset(view, np.random.default_rng(0))
        a, b, far = (int(i) for i in np.setdiff1d(np.arange(n), agent.goal_nodes)[:3])
        agent.map_pose, agent.map_part = np.zeros((n, 3)), np.zeros(n, np.int64)
        agent.map_pose[agent.goal_nodes] = [0.65, 0.0, 0.0]
        agent.map_pose[[a, b, far]] = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [2.0, 0.0, 0.0]]
        agent.goal_p = (0.3, 0.3)
        return a, b, far

    def seen(node: int, moved: bool, p: float = 0.9) -> list[int] | None:
        """A view whose best node is ``node`` (P ``p``), after a forward move or a blocked one."""
        agent.odo = dead_reckon(agent.odo, FORWARD, not moved, 0.1, 15.0)
        agent.views += 1
        agent._matched, agent._match = view, (np.array([node]), np.array([p]))
        return agent._arrival(view)

    a, b, far = trial()
    assert seen(a, False) is None  # near the goal, but nothing earlier confirms it
    assert seen(far, True) is None  # not near the goal
    assert seen(b, False) == [FORWARD] * 4  # a, carried 0.1 m ahead, lands on b: arrived
    a, b, far = trial()
    assert seen(far, False) is None
    assert seen(b, True) is None  # far, carried 0.1 m ahead, is 1.9 m from b: a look-alike?
    # the window: a fix 3 views back confirms, one 4 views back does not (nor do unsure views)
    for unsure, arrives in ((2, True), (3, False)):
        a, b, far = trial()
        assert seen(a, False) is None
        for _ in range(unsure):
            assert seen(far, False, p=0.1) is None
        assert (seen(b, False) is not None) is arrives
    # off: b arrives at once
    agent.cfg = NavConfig(map_home_max=0.0, arrive_m=0.7, stop_p=1.0, arrive_tol=0.2)
    a, b, far = trial()
    assert seen(b, False) == [FORWARD] * 4
    # arrive_fuse: the homing starts from the mean of b's pose and the fix carried to it
    for fuse, ahead in ((False, 2), (True, 3)):
        agent.cfg = NavConfig(
            map_home_max=0.0,
            arrive_m=0.7,
            stop_p=1.0,
            arrive_confirm=3,
            arrive_fuse=fuse,
            arrive_tol=0.2,
        )
        a, b, far = trial()
        agent.map_pose[b] = [0.3, 0.0, 0.0]  # a, carried 0.1 m ahead, lands 0.2 m short of b
        assert seen(a, False) is None
        assert seen(b, True) == [FORWARD] * ahead  # from 0.3 m or from 0.2 m to 0.5 m


def test_the_map_vetoes_a_stop_it_puts_far_from_the_goal(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    """nav.map_veto_m: where the stop rule passes at a view the map places 1.5 m from the goal,
    the agent drives on (the trace marks the veto); 0.6 m away, or with the veto off, it stops
    (its homing off here), and an unsure match or another part of the map vetoes nothing."""
    system = load_system(tiny_checkpoints["ours"])
    world.robot.set_pose(0.0, 0.0, 0.0)
    view = to_model_view(world.render()[None])[0]
    base = dict(execute="macro", map_home_max=0.0, arrive_m=0.0, stop_p=0.0, stop_hops=1e9)
    veto = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(**base, map_veto_m=1.0))
    off = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(**base, map_veto_m=0.0))
    assert veto.map_pose is not None and off.map_pose is None  # the veto needs the map

    def at(agent, goal_x: float, other_part: bool = False) -> int | None:
        agent.reset(view, np.random.default_rng(0))
        n = len(agent.u)
        here = int(np.setdiff1d(np.arange(n), agent.goal_nodes)[0])
        agent.map_pose, agent.map_part = np.zeros((n, 3)), np.zeros(n, np.int64)
        agent.map_pose[agent.goal_nodes] = [goal_x, 0.0, 0.0]
        if other_part:
            agent.map_part[here] = 1
        agent._matched, agent._match = view, (np.array([here]), np.array([0.9]))
        agent.hits, agent.to_goal = 1, np.zeros(n)  # the stop's score passed, beside the goal
        return agent._finish(view)

    assert at(veto, 1.5) is None and veto.vetoed  # a look-alike: drive on
    assert at(veto, 0.6) == STOP and not veto.vetoed  # near enough: the stop stands
    sure = veto.cfg
    veto.cfg = NavConfig(**base, map_veto_m=1.0, arrive_p=0.95)
    assert at(veto, 1.5) == STOP  # the match (0.9) is not sure enough: no veto
    veto.cfg = sure
    assert at(veto, 1.5, other_part=True) == STOP  # the map cannot tell: no veto
    assert at(off, 1.5) == STOP  # off: the stop rule alone
    at(veto, 1.5)
    veto._log([])  # the view's trace entry marks the veto (the diagnosis counts them)
    assert veto.trace[-1].get("veto") is True and "event" not in veto.trace[-1]


def test_drive_home_homes_from_the_drives_map_pose(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    """nav.drive_home: arrival's distance test and its homing use the drive's map pose (the
    vote of its fixes), not the view's best node; off, the node's, as before."""
    system = load_system(tiny_checkpoints["ours"])
    world.robot.set_pose(0.0, 0.0, 0.0)
    view = to_model_view(world.render()[None])[0]
    for home in (False, True):
        cfg = NavConfig(execute="map", drive_home=home, arrive_m=0.5, arrive_tol=0.15)
        agent = make_nav_agent(system, tiny_checkpoints["ours"], cfg)
        agent.reset(view, np.random.default_rng(0))
        goal = goal_place(agent.map_pose, agent.map_part, agent.goal_nodes)
        node = int(agent.goal_nodes[0])
        # the drive's pose 0.4 m behind the goal's place, facing it: 3 steps home from there
        agent.est = goal - 0.4 * np.array([math.cos(goal[2]), math.sin(goal[2]), 0.0])
        moves = agent._plan(node, arriving=True)
        from_node = plan_home(
            agent.map_pose, agent.map_part, node, agent.goal_nodes, cfg, 0.1, 15.0, True
        )
        if home:
            assert moves == [FORWARD] * 3, moves
        else:
            assert moves == from_node
        agent.est = goal + np.array([0.8, 0.0, 0.0])  # the drive's pose beyond arrive_m
        assert (agent._plan(node, arriving=True) is None) == home
