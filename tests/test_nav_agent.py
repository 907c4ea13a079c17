"""The nav agent in the real room on a tiny checkpoint: every execution mode runs a trial, a
bump's edges fail, a blocked turn is not repeated, the CLI end to end, bad settings."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from tests.conftest import nav_config
from vaimitate.cli import app
from vaimitate.config import FORWARD, LEFT, RIGHT, EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.episodes import Episode
from vaimitate.navigate.nav.build import make_nav_agent
from vaimitate.navigate.nav.pose import carry
from vaimitate.navigate.nav.topo import FAILED
from vaimitate.navigate.trials import run_trial
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World

runner = CliRunner()


def never_stops(*sets: str):
    return nav_config("stop.p=1.0", "stop.arrive_m=0", *sets)


@pytest.mark.parametrize("execute", ["map", "macro", "replay"])
def test_every_execution_mode_runs_a_trial_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path], execute: str
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    cfg = EvalConfig(max_steps=6, jitter_m=0.0, jitter_deg=0.0)
    episode = Episode("R", (0.0, 0.0, 0.0), (1.0, 0.5, 1.5))
    agent = make_nav_agent(system, tiny_checkpoints["ours"], never_stops(f"execute={execute}"))
    t = run_trial(world, agent, episode, 0, 0, cfg)
    # it never stops, so it acts max_steps times, and logs every view
    assert t.steps == 6 and not t.stopped and len(agent.trace) == 6, t
    assert all(e["node"] is not None and e["goal_nodes"] for e in agent.trace)
    # its dead reckoning from its moves and bumps alone puts it where the room did after the
    # first five (the sixth is reckoned at the next view)
    x, y, yaw = carry(np.asarray(t.trajectory[0]), np.zeros(3), agent.odo)
    tx, ty, tyaw = t.trajectory[5]
    assert agent.views == 6 and math.hypot(x - tx, y - ty) < 1e-3, agent.odo
    assert abs((yaw - tyaw + math.pi) % (2 * math.pi) - math.pi) < 1e-3


def test_a_bump_fails_every_forward_edge_of_the_place_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path], blocked_pose: tuple[float, float, float]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    cfg = never_stops("execute=macro", "same_p=0.0")  # every near frame: the place
    agent = make_nav_agent(system, tiny_checkpoints["ours"], cfg)
    world.robot.set_pose(*blocked_pose)
    view = to_model_view(world.render()[None])[0]
    agent.reset(view, np.random.default_rng(0))
    agent.act(view)
    assert world.step(FORWARD)  # blocked: the bumper fires
    agent.bumped()
    action = agent.act(to_model_view(world.render()[None])[0])
    u = agent.embed(view)
    near = np.argsort(-(agent.u @ u))[: cfg.localise.nearest]
    forward = [agent.costs.edge(int(n), int(n) + 1) for n in near]
    forward = [e for e in forward if e is not None and agent.memory.label[e] == FORWARD]
    assert forward and all(agent.costs.cost.data[e] == FAILED for e in forward)
    assert action in (RIGHT, LEFT) and not (agent.memory.cost.data == FAILED).any()


STUCK_POSE = (-1.6118, -2.4415, 2.503)
"""a pose of the default room where forward and turn_right are blocked, turn_left free (a dev
trial stayed there for 110 steps)"""


def test_a_blocked_turn_is_not_repeated_in_a_real_room(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    agent = make_nav_agent(system, tiny_checkpoints["ours"], never_stops("execute=macro"))
    pose = STUCK_POSE
    for a, blocked in ((FORWARD, True), (RIGHT, True), (LEFT, False)):  # the room as it is
        world.robot.set_pose(*pose)
        assert world.step(a) == blocked
    world.robot.set_pose(*pose)
    view = to_model_view(world.render()[None])[0]
    agent.reset(view, np.random.default_rng(0))
    agent.act(view)
    # every chunk from here says: turn right, then forward (what kept the dev trial in place);
    # the chunk is pinned so that only the rule under test decides
    agent.plan._chunk = lambda path: ([RIGHT, FORWARD], [None, None], 0)
    agent.plan.queue, agent.last = [], RIGHT
    world.robot.set_pose(*pose)
    assert world.step(RIGHT)
    agent.bumped()
    first = agent.act(view)
    assert first == LEFT  # the other turn: the blocked one and forward are not tried again
    assert not world.step(first) and world.pose != pose


def test_cli_nav_agent_end_to_end(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    summary = json.loads((tiny_checkpoints["ours"].parents[1] / "summary.json").read_text())
    reach = summary["reach"]  # the fit's reach stage ran and was calibrated
    assert {"by_distance", "auc_near_vs_region", "controller_acc_by_gap"} <= set(reach)
    out = tmp_path / "eval"
    args = ["evaluate", "--agent", "nav", "--checkpoint", str(tiny_checkpoints["ours"])]
    args += ["--trials", "1", "--videos", "0", "--out", str(out)]
    res = runner.invoke(app, [*args, "--set", "max_steps=8", "--set", "min_path=1"])
    assert res.exit_code == 0, res.output
    trials = json.loads((out / "trials.json").read_text())
    assert {t["method"] for t in trials} == {"Ours-C-N+nav(pixels)"}
    assert all("goal_nodes" in t["diagnosis"] and "node_error" in t["diagnosis"] for t in trials)
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert "closure_precision" in rows[0]


BAD = (
    "nav.score=bogus",
    "nav.execute=teleport",
    "nav.closures=all",
    "nav.goal.nodes=0",
    "nav.stop.p=2",
    "nav.same_p=1.5",
    "nav.graph.closures_per_frame=-1",
    "nav.graph.map_check=maybe",
    "nav.stop.home_max=0.2",
    "nav.stop.home_tol=0",
    "nav.stop.arrive_m=-0.5",
    "nav.stop.arrive_goal_p=-0.1",
    "nav.stop.veto_m=-1",
    "nav.stop.veto_m=nan",
    "nav.drive.window=0",
    "nav.drive.goal_m=-0.1",
    "nav.drive.goal_deg=-5",
    "nav.drive.yield_views=-1",
    # removed variants: unknown keys, refused listing the valid ones
    "nav.localiser=filter",
    "nav.controller=inverse",
    "nav.stop_where=node",
    "nav.arrive_confirm=3",
    "nav.goal_vote=2",
    "nav.drive_p=0.5",
)


def test_bad_nav_settings_are_one_line(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    ckpt = str(tiny_checkpoints["ours"])
    for setting in BAD:
        args = ["evaluate", "--agent", "nav", "--checkpoint", ckpt, "--set", setting]
        res = runner.invoke(app, [*args, "--out", str(tmp_path / "x")])
        assert res.exit_code != 0 and len(res.output.strip().splitlines()) == 1, res.output
        assert "nav." in res.output, (setting, res.output)


def test_a_checkpoint_without_reach_heads_says_how_to_add_them(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    old = tmp_path / "old" / "checkpoints" / "last.ckpt"
    old.parent.mkdir(parents=True)
    blob = torch.load(tiny_checkpoints["ours"], map_location="cpu", weights_only=False)
    del blob["reach"]
    torch.save(blob, old)
    args = ["evaluate", "--agent", "nav", "--checkpoint", str(old), "--out", str(tmp_path / "y")]
    res = runner.invoke(app, [*args, "--set", f"nav.data={tiny_dataset}"])
    assert res.exit_code != 0 and "--stage reach" in res.output, res.output
