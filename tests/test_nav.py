"""The `nav` stack (issue 9): reach labels, verified closures, goal attachment, closed loop."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import FitConfig, NavConfig, ReachConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach import FAR, Frames, controller_pairs, reach_pairs
from vaimitate.learn.system import VARSystem
from vaimitate.models.reach import PairHeads, gap_bins
from vaimitate.navigate import posegraph
from vaimitate.navigate.goal import attach_goal
from vaimitate.navigate.graph import per_frame, verified_closures
from vaimitate.navigate.map_home import carry
from vaimitate.navigate.memory import TopoMemory
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.navigate.neighbours import mutual_neighbours
from vaimitate.navigate.plan_edges import FAILED, FORWARD
from vaimitate.navigate.scores import FeatureScore
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World

runner = CliRunner()
CONTROL = ("head", "inverse")
SPANS = np.array([[0, 9], [10, 19]])  # two segments: frames 0-9 and 10-29


def test_reach_pairs_are_labelled_by_their_segments() -> None:
    cfg = ReachConfig(near=1, reach=2, max_gap=3, far_gap=12, far_weight=0.25)
    frames = Frames(SPANS, 30)
    pairs, bins, weight = reach_pairs(frames, 3000, cfg, np.random.default_rng(0))
    seg = frames.seg
    one = seg[pairs[:, 0]] == seg[pairs[:, 1]]
    d = pairs[:, 1] - pairs[:, 0]
    pos = one & (d >= 0) & (d <= 3)
    assert pos.any() and (bins[~pos] == 3).all() and (~pos).any()
    # positives: one segment, i before j, 0..max_gap apart, binned by gap, weight 1
    assert d[pos].min() >= 0 and (bins[pos] == np.array([0, 0, 1, 2])[d[pos]]).all()
    assert (weight[pos] == 1).all()
    # same-segment negatives only where a segment is long enough, at the lower weight
    same = one & ~pos
    assert same.any() and (d[same] >= 12).all()
    assert (weight[same] == 0.25).all() and (weight[~one] == 1).all()
    gaps = gap_bins(torch.tensor([0, 1, 2, 3, 4, FAR]), near=1, reach=2, max_gap=3)
    assert gaps.tolist() == [0, 0, 1, 2, 3, 3]


def test_controller_labels_are_the_first_recorded_move() -> None:
    cfg = ReachConfig(controller_gap=3)
    action = np.array([3, 3, 1, 0, 2, 3, 0, 0, 1, -1] + [0] * 19 + [-1])
    pairs, label = controller_pairs(Frames(SPANS, 30), action, 2000, cfg, np.random.default_rng(1))
    assert len(pairs) > 100
    for (i, j), a in zip(pairs, label, strict=True):
        moves = [int(x) for x in action[i:j] if x not in (3, -1)]
        assert 1 <= j - i <= 3 and a == moves[0]
    # a pair with only no-ops between it has no label and is left out
    assert not ((pairs[:, 0] == 0) & (pairs[:, 1] == 2)).any()


def _walk_features(rng: np.random.Generator, n: int, dim: int = 64, step: float = 0.15):
    """(n, dim) unit features along a smooth random walk: frames k steps apart are about
    step * sqrt(k) apart; two walks from different starts are far apart."""
    x = rng.normal(size=dim)
    out = []
    for _ in range(n):
        x = x / np.linalg.norm(x)
        out.append(x)
        x = x + rng.normal(scale=step / np.sqrt(dim), size=dim)
    return np.array(out, np.float32)


def _layout() -> tuple[np.ndarray, np.ndarray]:
    """Segments A (frames 0-20) and B (21-41). B 30-34 revisit A 5-9 (a true loop: aligned
    neighbours match); B 38 alone looks like A 15 (a look-alike: its neighbours do not)."""
    rng = np.random.default_rng(0)
    u = np.concatenate([_walk_features(rng, 21), _walk_features(rng, 21)])
    u[30:35] = u[5:10]
    u[38] = u[15]
    return u, np.repeat([0, 1], 21)


def _scorer(dim: int = 64) -> FeatureScore:
    system = VARSystem(FitConfig(dim=8))
    system.stop_threshold.fill_(0.3)
    return FeatureScore(system, PairHeads(dim, 8))


def test_the_sequence_check_rejects_a_look_alike_closure() -> None:
    u, segment = _layout()
    cfg = NavConfig(candidates=2, closure_dist=0.1, min_gap=6, window=2, closure_p=0.8)
    pairs, score = verified_closures(_scorer(), u, segment, cfg)
    found = {tuple(p) for p in pairs.tolist()}
    assert (7, 32) in found and (5, 30) in found and (score >= 0.8).all()
    assert (15, 38) not in found
    assert all(i < 21 and 30 <= j <= 34 for i, j in found)  # only the revisit of A by B
    # mutual nearest neighbours (the ablation) take the look-alike
    assert [15, 38] in mutual_neighbours(u, segment, 1, 0.1, min_gap=6).tolist()


def test_goal_attaches_to_several_nodes_and_not_to_a_look_alike() -> None:
    u, segment = _layout()
    action = np.r_[np.zeros(20), -1, np.zeros(20), -1].astype(int)
    graph = TopoMemory.build(u, action, np.zeros((0, 2), int))
    graph.segment = segment
    cfg = NavConfig(goal_nodes=3, goal_candidates=6, window=2)
    goals = attach_goal(_scorer(), u, graph, u[15], cfg)
    assert len(goals) == 3 and goals[0] == 15 and 38 not in goals
    assert set(goals) <= {13, 14, 15, 16, 17}
    single = attach_goal(_scorer(), u, graph, u[15], NavConfig(goal_nodes=1, window=0))
    assert single in ([15], [38])  # one frame, no check: the look-alike ties


def test_the_goal_vote_takes_the_place_most_candidates_agree_on() -> None:
    u, segment = _layout()
    rng = np.random.default_rng(3)
    goal = u[15].copy()
    u[38] = goal  # the look-alike matches the goal view exactly, the true place nearly
    u[15] = goal + rng.normal(scale=0.02 / np.sqrt(len(goal)), size=len(goal))
    u[15] /= np.linalg.norm(u[15])
    action = np.r_[np.zeros(20), -1, np.zeros(20), -1].astype(int)
    graph = TopoMemory.build(u, action, np.zeros((0, 2), int))
    graph.segment = segment
    cfg = NavConfig(goal_nodes=1, goal_candidates=8, window=0)
    assert attach_goal(_scorer(), u, graph, goal, cfg) == [38]  # the best single match
    # the true place's frames are a short path apart and vote together; 38 stands alone
    voted = attach_goal(_scorer(), u, graph, goal, replace(cfg, goal_nodes=3, goal_vote=3.0))
    assert len(voted) == 3 and set(voted) <= {13, 14, 15, 16, 17}
    # a radius of 0 is no vote: today's ranking
    assert attach_goal(_scorer(), u, graph, goal, replace(cfg, goal_vote=0.0)) == [38]


def test_closed_loop_replans_after_a_blocked_edge(
    world: World,
    tiny_dataset: Path,
    tiny_checkpoints: dict[str, Path],
    blocked_pose: tuple[float, float, float],
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    nav = NavConfig(execute="replay", stop_p=1.0)
    agent = make_nav_agent(system, tiny_checkpoints["ours"], nav)
    cat = load_catalog(tiny_dataset)
    pose = blocked_pose
    world.robot.set_pose(*pose)
    agent.reset(to_model_view(world.render()[None])[0], np.random.default_rng(0))
    # the agent believes it is on a recorded forward move and that the plan goes through it
    i = int(np.flatnonzero(cat.action == FORWARD)[0])
    edge = agent._edge(i, i + 1)
    agent.node, agent.plan, agent.at = i, [i, i + 1], 0
    before = agent.to_goal.copy()
    assert world.step(FORWARD)  # blocked: the bumper fires
    agent.bumped()
    action = agent.act(to_model_view(world.render()[None])[0])
    assert agent.cost.data[edge] == FAILED and agent.memory.cost.data[edge] != FAILED
    assert action in (1, 2)  # a turn, not the blocked move again
    assert np.isfinite(agent.to_goal).sum() <= np.isfinite(before).sum()
    agent.reset(to_model_view(world.render()[None])[0], np.random.default_rng(0))
    assert agent.cost.data[edge] != FAILED  # a failed edge is that trial's only


def test_the_stop_reads_only_the_best_goal_nodes_when_asked(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    view = to_model_view(world.render()[None])[0]
    every = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(stop_p=1.0))
    every.reset(view, np.random.default_rng(0))
    assert every.to_stop is None and len(every.goal_nodes) > 1
    one = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(stop_p=1.0, stop_nodes=1))
    one.reset(view, np.random.default_rng(0))
    assert one.goal_nodes == every.goal_nodes  # plans still go to all of them
    assert np.array_equal(one.to_goal, every.to_goal)
    best = one._walker.cost_to(np.asarray(one.goal_nodes[:1]))
    assert np.array_equal(one.to_stop, best)
    # the other goal nodes are at cost 0 for the plan, not for the stop's hop test
    other = one.goal_nodes[1]
    assert one.to_goal[other] == 0 and one.to_stop[other] > 0
    # a view at another goal node passes the hop test with every node, not with the best one
    u = every.u[other]
    for agent in (one, every):
        agent.hits = 1  # the goal score passed
        agent._matched, agent._match = u, (np.array([other]), np.array([1.0]))
    assert every._at_goal(u)
    assert one._at_goal(u) == (one.to_stop[other] <= one.cfg.stop_hops)


def test_map_check_plans_without_the_closures_the_map_rejects(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    # the tiny fit's head verifies no closure: mutual neighbours give the map some to test
    off = NavConfig(closures="mutual", map_check=False)
    every = make_nav_agent(system, tiny_checkpoints["ours"], off)
    checked = make_nav_agent(system, tiny_checkpoints["ours"], replace(off, map_check=True))
    cat = load_catalog(tiny_dataset)
    pairs = every.memory.pairs
    _, _, kept = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
    want = pairs[posegraph.checked(cat.segment, pairs, kept)]
    assert len(pairs) > len(want) > 0  # some dropped, some kept
    assert np.array_equal(checked.memory.pairs, want)
    assert checked.memory.closures == len(want)
    # the map is the same either way: its last solve used the kept closures alone
    assert np.allclose(checked.map_pose, every.map_pose)


def test_cli_nav_agent_end_to_end(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    summary = json.loads((tiny_checkpoints["ours"].parents[1] / "summary.json").read_text())
    reach = summary["reach"]  # the fit's reach stage ran and was calibrated
    assert {"by_distance", "auc_near_vs_region", "controller_acc_by_gap"} <= set(reach)
    out = tmp_path / "eval"
    args = ["evaluate", "--agent", "nav", "--checkpoint", str(tiny_checkpoints["ours"])]
    res = runner.invoke(
        app,
        [
            *args,
            "--trials",
            "1",
            "--videos",
            "0",
            "--out",
            str(out),
            "--set",
            "max_steps=8",
            "--set",
            "min_path=1",
        ],
    )
    assert res.exit_code == 0, res.output
    trials = json.loads((out / "trials.json").read_text())
    assert {t["method"] for t in trials} == {"Ours-C-N+nav(pixels)"}
    assert all("goal_nodes" in t["diagnosis"] and "node_error" in t["diagnosis"] for t in trials)
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert "closure_precision" in rows[0]


def test_a_frame_keeps_at_most_its_limit_of_closures_best_first() -> None:
    # closures (best first): 0-1, 0-2, 3-4, 1-2, 0-3; frame 0 is in three of them
    pairs = np.array([[0, 1], [0, 2], [3, 4], [1, 2], [0, 3]])
    order = np.arange(5)
    assert per_frame(order, pairs, 1, 5).tolist() == [0, 2]  # 0-2 and 1-2 reuse a frame
    assert per_frame(order, pairs, 2, 5).tolist() == [0, 1, 2, 3]  # 0-3: frame 0 is full
    assert per_frame(order, pairs, 3, 5).tolist() == [0, 1, 2, 3, 4]
    assert per_frame(order[::-1], pairs, 1, 5).tolist() == [4, 3]  # the order decides
    # the graph's closures with a limit: a subset of those without, none over the limit
    u, segment = _layout()
    cfg = NavConfig(
        candidates=3, closure_dist=0.3, min_gap=6, window=2, closure_p=0.8, closures_per_frame=0
    )
    free, _ = verified_closures(_scorer(), u, segment, cfg)
    assert np.bincount(free.ravel()).max() == 3  # the revisit: a frame with 3 closures
    for limit in (1, 2):
        kept, _ = verified_closures(
            _scorer(), u, segment, NavConfig(**{**vars(cfg), "closures_per_frame": limit})
        )
        assert {tuple(p) for p in kept.tolist()} < {tuple(p) for p in free.tolist()}
        assert np.bincount(kept.ravel()).max() == limit


def test_bad_nav_and_reach_settings_are_one_line(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    ckpt = str(tiny_checkpoints["ours"])
    for setting in (
        "nav.score=bogus",
        "nav.goal_nodes=0",
        "nav.stop_p=2",
        "nav.closures_per_frame=-1",
        "nav.stop_nodes=-1",
        "nav.goal_vote=-1",
        "nav.goal_vote_k=0",
        "nav.map_home_max=0.2",
        "nav.map_home_tol=-1",
        "nav.arrive_m=-0.5",
        "nav.arrive_p=1.5",
        "nav.arrive_goal_p=-0.1",
        "nav.arrive_confirm=-1",
        "nav.arrive_confirm_m=-0.3",
        "nav.arrive_goal_k=-1",
        "nav.arrive_stuck=-1",
        "nav.arrive_tol=0",
        "nav.map_check=maybe",
        "nav.map_veto_m=-1",
        "nav.map_veto_m=nan",
        "nav.execute=teleport",
        "nav.drive_window=0",
        "nav.drive_p=1.5",
        "nav.drive_free_m=0",
        "nav.drive_goal_m=-0.1",
        "nav.drive_goal_deg=-5",
        "nav.drive_clear_m=nan",
        "nav.drive_yield=-1",
        "nav.goal_place_m=-0.3",
        "nav.goal_place=mean",
    ):
        res = runner.invoke(
            app,
            [
                "evaluate",
                "--agent",
                "nav",
                "--checkpoint",
                ckpt,
                "--set",
                setting,
                "--out",
                str(tmp_path / "x"),
            ],
        )
        assert res.exit_code != 0 and len(res.output.strip().splitlines()) == 1, res.output
        assert "nav." in res.output
    res = runner.invoke(app, ["fit", "--data", str(tiny_dataset), "--set", "reach.near=9"])
    assert res.exit_code != 0 and "reach" in res.output and res.output.count("\n") == 1
    res = runner.invoke(app, ["fit", "--data", str(tiny_dataset), "--stage", "reach"])
    assert res.exit_code != 0 and "--resume" in res.output
    # a checkpoint fit before the reach stage: the error says how to add the heads
    old = tmp_path / "old" / "checkpoints" / "last.ckpt"
    old.parent.mkdir(parents=True)
    blob = torch.load(ckpt, map_location="cpu", weights_only=False)
    del blob["reach"]
    torch.save(blob, old)
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--agent",
            "nav",
            "--checkpoint",
            str(old),
            "--set",
            f"nav.data={tiny_dataset}",
            "--out",
            str(tmp_path / "y"),
        ],
    )
    assert res.exit_code != 0 and "--stage reach" in res.output, res.output
    res = runner.invoke(
        app, ["fit", "--data", str(tiny_dataset), "--stage", "reach", "--resume", str(old)]
    )
    assert res.exit_code == 0, res.output
    assert load_system(old).reach_heads is not None


def test_every_execution_mode_runs_a_trial_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    from vaimitate.config import EvalConfig
    from vaimitate.navigate.episodes import Episode
    from vaimitate.navigate.trials import run_trial

    system = load_system(tiny_checkpoints["ours"])
    cfg = EvalConfig(max_steps=6, jitter_m=0.0, jitter_deg=0.0)
    episode = Episode("R", (0.0, 0.0, 0.0), (1.0, 0.5, 1.5))
    modes = [{"execute": e, "controller": c} for e in ("replay", "closed", "edge") for c in CONTROL]
    for mode in [*modes, {"execute": "macro"}, {"execute": "map"}, {"localiser": "filter"}]:
        agent = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(**mode, stop_p=1.0))
        t = run_trial(world, agent, episode, 0, 0, cfg)
        # it never stops (stop_p 1), so it acts max_steps times, and logs every view
        assert t.steps == 6 and not t.stopped and len(agent.trace) == 6, (mode, t)
        assert all(e["node"] is not None and e["goal_nodes"] for e in agent.trace)
        # its dead reckoning (arrival's confirming fixes) from its moves and bumps alone puts
        # it where the room did after the first five (the sixth is reckoned at the next view)
        x, y, yaw = carry(np.asarray(t.trajectory[0]), np.zeros(3), agent.odo)
        tx, ty, tyaw = t.trajectory[5]
        assert agent.views == 6 and math.hypot(x - tx, y - ty) < 1e-3, (mode, agent.odo)
        assert abs((yaw - tyaw + math.pi) % (2 * math.pi) - math.pi) < 1e-3


def test_a_macro_chunk_is_the_plan_with_its_turns_cancelled(
    tiny_checkpoints: dict[str, Path],
) -> None:
    from vaimitate.navigate.macros import compress

    system = load_system(tiny_checkpoints["ours"])
    agent = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(execute="macro", replay=3))
    agent.goal_nodes, agent.cost = [len(agent.u) - 2], agent.memory.cost.copy()
    agent._costs()
    start = int(np.flatnonzero(np.isfinite(agent.to_goal) & (agent.to_goal > 30))[0])
    path = agent._walk(start, 300)
    actions, edges, end = agent._macro(path)
    recorded = agent._recorded(path[: end + 1])
    assert actions == compress(recorded, agent.full_turn) and recorded.count(FORWARD) == 3
    assert len(actions) <= len(recorded) and len(edges) == len(actions)
    # each forward carries its own edge, which leads along the path
    forward = [e for a, e in zip(actions, edges, strict=True) if a == FORWARD]
    assert None not in forward and all(agent.memory.label[e] == FORWARD for e in forward)
    assert agent.cost.indices[forward[-1]] == path[end]


def test_a_bump_fails_every_forward_edge_of_the_place_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path], blocked_pose: tuple[float, float, float]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    nav = NavConfig(execute="macro", stop_p=1.0, closure_p=0.0)  # every near frame: the place
    agent = make_nav_agent(system, tiny_checkpoints["ours"], nav)
    world.robot.set_pose(*blocked_pose)
    view = to_model_view(world.render()[None])[0]
    agent.reset(view, np.random.default_rng(0))
    agent.act(view)
    assert world.step(FORWARD)  # blocked: the bumper fires
    agent.bumped()
    action = agent.act(to_model_view(world.render()[None])[0])
    u = agent._unit(view)
    near = np.argsort(-(agent.u @ u))[: nav.localise]
    forward = [agent._edge(int(n), int(n) + 1) for n in near]
    forward = [e for e in forward if e is not None and agent.memory.label[e] == FORWARD]
    assert forward and all(agent.cost.data[e] == FAILED for e in forward)
    assert action in (1, 2) and not (agent.memory.cost.data == FAILED).any()


STUCK_POSE = (-1.6118, -2.4415, 2.503)
"""a pose of the default room where forward and turn_right are blocked, turn_left free (one
dev trial, results/nav-dev5, episode D, stayed there for 110 steps)"""


def test_a_blocked_turn_is_not_repeated_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    agent = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(execute="macro", stop_p=1.0))
    pose, turn = STUCK_POSE, 1
    for a, blocked in ((FORWARD, True), (1, True), (2, False)):  # the room has not changed
        world.robot.set_pose(*pose)
        assert world.step(a) == blocked
    world.robot.set_pose(*pose)
    view = to_model_view(world.render()[None])[0]
    agent.reset(view, np.random.default_rng(0))
    agent.act(view)
    # every plan from here says: that turn, then forward (what kept the dev trial in place);
    # the planner is pinned so that only the rule under test decides
    agent._macro = lambda path: ([turn, FORWARD], [None, None], 0)
    agent.queue, agent.edges, agent.last = [], [], turn
    world.robot.set_pose(*pose)
    assert world.step(turn)
    agent.bumped()
    first = agent.act(view)
    assert first == 3 - turn  # the other turn: the blocked one and forward are not tried again
    assert not world.step(first) and world.pose != pose


def test_the_plans_offset_composes_the_recorded_moves_and_not_the_closures() -> None:
    # segment A: 3 forward moves, a left turn, 2 forward (frames 0-6); segment B (7-9) ends at
    # a frame that is A's frame 0 again (a loop closure 9-0, which moves nothing)
    action = np.array([0, 0, 0, 2, 0, 0, -1, 0, 0, -1])
    graph = TopoMemory.build(np.eye(10, dtype=np.float32), action, np.array([[0, 9]]))
    to_goal = graph.cost_to(np.array([6]))
    x, y, yaw = graph.offset(0, to_goal, step_m=0.1, turn_deg=90.0)
    assert np.allclose([x, y, yaw], [0.3, 0.2, np.pi / 2])
    x, y, yaw = graph.offset(7, to_goal, step_m=0.1, turn_deg=90.0)  # 2 moves, the closure
    assert np.allclose([x, y, yaw], [0.5, 0.2, np.pi / 2])
    assert graph.offset(6, to_goal, 0.1, 90.0) == (0.0, 0.0, 0.0)  # at the goal node
    # frame 8 is on B before the closure: A's frames have no path to it
    assert graph.offset(0, graph.cost_to(np.array([8])), 0.1, 90.0)[0] == np.inf


def test_the_stop_asks_the_plans_offset_when_set(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    view = to_model_view(world.render()[None])[0]
    for limit in (0.0, 0.3):
        agent = make_nav_agent(system, tiny_checkpoints["ours"], NavConfig(stop_offset_m=limit))
        agent.reset(view, np.random.default_rng(0))
        goal = agent.goal_nodes[0]
        # the view passes the score and the hop test (its one same-place frame is a goal node)
        u = agent.u[goal]
        agent.hits, agent._matched, agent._match = 1, u, (np.array([goal]), np.array([1.0]))
        agent.node = goal  # located at the goal node: the plan's offset is 0
        assert agent._at_goal(u)
        # located where the plan to the goal node moves more than 0.3 m
        offsets = {
            n: np.hypot(*agent._walker.offset(n, agent.to_goal, agent.step_m, agent.turn_deg)[:2])
            for n in np.flatnonzero(np.isfinite(agent.to_goal) & (agent.to_goal < 60))[:400]
        }
        agent.node = int(max(offsets, key=offsets.get))
        assert offsets[agent.node] > 0.3
        assert agent._at_goal(u) == (limit == 0.0)
