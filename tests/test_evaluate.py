"""Goal-finding evaluation: episodes, the success rule, agents, Table IV, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.agents import LearnedAgent, OracleAgent, RandomAgent, StopAtOnce, Stopper
from vaimitate.navigate.episodes import (
    Episode,
    EpisodeError,
    check_episode,
    file_checks,
    load_episodes,
)
from vaimitate.navigate.trials import Trial, cell, run_trial, table, wilson
from vaimitate.sim.world import World

CFG = EvalConfig()
runner = CliRunner()


@pytest.fixture(scope="module")
def episodes(world: World) -> list[Episode]:
    _, eps = load_episodes("default")
    return [check_episode(world, ep, CFG) for ep in eps]


def test_default_episodes_are_valid(episodes: list[Episode]) -> None:
    assert len(episodes) == 4
    assert all(CFG.min_path <= ep.path <= CFG.max_path for ep in episodes)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "least"),
    [
        ("dev", 8),
        ("dev2", 12),
        ("dev3", 11),
        ("near", 8),
        ("extended", 16),
        ("holdout", 16),
        ("dev-walls", 10),
    ],
)
def test_every_episodes_file_passes_its_checks(world: World, name: str, least: int) -> None:
    cfg = file_checks(dataclasses.replace(CFG, episodes=name))
    _, eps = load_episodes(name)
    checked = [check_episode(world, ep, cfg) for ep in eps]
    assert len(checked) >= least
    assert all(cfg.min_path <= ep.path <= cfg.max_path for ep in checked)
    if name == "near":
        assert (cfg.min_path, cfg.max_path, cfg.overlap) == (5, 15, "allow")
        return
    assert cfg.overlap == "forbid" and (cfg.min_path, cfg.max_path) == (20, 40)
    # tuning and reported episodes share no place: no start or goal within 0.5 m of another
    # file's (dev3 keeps only 0.3 m from the other tuning files, and holdout 0.15 m from
    # them: the room is full)
    others = {
        "dev": [("default", 0.5)],
        "dev2": [("default", 0.5), ("extended", 0.5)],
        "dev3": [("default", 0.5), ("extended", 0.5), ("dev", 0.3), ("dev2", 0.3)],
        "extended": [("default", 0.5), ("dev", 0.5)],
        "holdout": [("default", 0.5), ("extended", 0.5)]
        + [(f, 0.15) for f in ("dev", "dev2", "dev3")],
        "dev-walls": [("default", 0.5), ("extended", 0.5)]
        + [(f, 0.15) for f in ("dev", "dev2", "dev3", "holdout")],
    }[name]
    if name == "dev-walls":  # the file's point: every goal near a wall
        hx, hy = world.room.half
        assert all(min(hx - abs(ep.goal[0]), hy - abs(ep.goal[1])) <= 0.5 for ep in eps)
    taken = [(*p[:2], m) for o, m in others for e in load_episodes(o)[1] for p in (e.start, e.goal)]
    for ep in eps:
        for x, y, _ in (ep.start, ep.goal):
            assert all(math.hypot(x - u, y - v) >= m for u, v, m in taken), (name, ep.name)


def test_a_files_check_block_is_validated(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "check: {min_path: 5, far: 3}\nepisodes:\n  - {start: [0, 0, 0], goal: [1, 1, 0]}\n"
    )
    with pytest.raises(EpisodeError, match="'check' takes min_path, max_path, overlap"):
        file_checks(dataclasses.replace(CFG, episodes=str(bad)))
    bad.write_text(
        "check: {overlap: sometimes}\nepisodes:\n  - {start: [0, 0, 0], goal: [1, 1, 0]}\n"
    )
    with pytest.raises(EpisodeError, match="overlap is one of forbid, allow"):
        file_checks(dataclasses.replace(CFG, episodes=str(bad)))


def test_oracle_succeeds_on_every_episode(world: World, episodes: list[Episode]) -> None:
    for e, ep in enumerate(episodes):
        t = run_trial(world, OracleAgent(world, ep.region(CFG)), ep, e, 0, CFG)
        assert t.success and t.stopped and t.reached, (ep.name, t.final_m, t.final_deg)
        assert t.steps <= CFG.max_path + 5 and t.spl > 0.8


def test_agent_that_stops_at_once_fails(world: World, episodes: list[Episode]) -> None:
    for e, ep in enumerate(episodes):
        t = run_trial(world, StopAtOnce(), ep, e, 0, CFG)
        assert t.stopped and not t.success and t.steps == 0 and t.spl == 0
        assert not t.reached


def test_episode_checks_reject_bad_episodes(world: World, episodes: list[Episode]) -> None:
    ep = episodes[0]
    near = Episode("near", ep.goal, ep.goal)  # already at the goal: 0 actions
    with pytest.raises(EpisodeError, match="only 0 actions"):
        check_episode(world, near, CFG)
    with pytest.raises(EpisodeError, match="not reachable within 10 actions"):
        check_episode(world, ep, EvalConfig(max_path=10, min_path=5))
    # a goal 20+ actions away but facing the same landmarks as the start
    overlap = Episode("same-view", ep.start, ep.start)
    with pytest.raises(EpisodeError, match="overlap"):
        check_episode(world, overlap, EvalConfig(min_path=0))
    inside = Episode("in-pillar", (-1.0, 0.2, 0.0), ep.goal)
    with pytest.raises(EpisodeError, match="inside an obstacle"):
        check_episode(world, inside, CFG)


def trial(method: str, episode: str, success: bool, steps: int) -> Trial:
    return Trial(method, episode, 0, [0, 0, 0], success, True, steps, 20, 1.0, 0.1, 5.0, 0)


def test_table_renders_the_papers_format() -> None:
    trials = [
        trial("Ours-C-N", "A", True, 20),
        trial("Ours-C-N", "A", True, 30),
        trial("Ours-C-N", "A", False, 150),
        trial("Ours-C-N", "B", False, 150),
        trial("Random", "A", False, 150),
        trial("Random", "B", False, 150),
    ]
    assert cell(trials[:3]) == "2/3 (25.0)" and cell(trials[3:4]) == "Fail"
    md, rows = table(trials, ["A", "B"])
    assert md.splitlines()[0].startswith("| Method | A | B | Success (95% CI) | SPL")
    assert "| Ours-C-N | 2/3 (25.0) | Fail | 2/4 [" in md
    assert "| Random | Fail | Fail | 0/2 [0.00, 0.66]" in md
    assert md.splitlines()[0].endswith("| Collisions | Stopped | Reached goal |")
    assert rows[0]["successes"] == 2 and rows[0]["spl"] == pytest.approx((1 + 20 / 30) / 4, 1e-3)


def test_wilson_interval() -> None:
    lo, hi = wilson(14, 20)  # the paper's Ours-C-N
    assert (lo, hi) == pytest.approx((0.481, 0.855), abs=1e-3)
    assert wilson(0, 20)[0] == 0 and wilson(20, 20)[1] == 1


def test_every_agent_runs_a_short_trial(
    world: World, episodes: list[Episode], tiny_checkpoints: dict[str, Path]
) -> None:
    short = EvalConfig(max_steps=6)
    systems = {k: load_system(p) for k, p in tiny_checkpoints.items()}
    agents = [RandomAgent(), RandomAgent(Stopper(systems["ours"]))]
    agents += [LearnedAgent(s, k) for k, s in systems.items()]
    for agent in agents:
        t = run_trial(world, agent, episodes[0], 0, 0, short)
        assert 0 <= t.steps <= 6 and len(t.trajectory) == t.steps + 1
    # same seed, same trial
    a = run_trial(world, LearnedAgent(systems["ours"], "x"), episodes[1], 1, 2, short)
    b = run_trial(world, LearnedAgent(systems["ours"], "x"), episodes[1], 1, 2, short)
    assert a.trajectory == b.trajectory


def test_cli_evaluate_end_to_end(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "eval"
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--checkpoint",
            str(tiny_checkpoints["ours"]),
            "--checkpoint",
            str(tiny_checkpoints["zsi"]),
            "--agent",
            "random",
            "--agent",
            "ours",
            "--agent",
            "zsi",
            "--trials",
            "1",
            "--set",
            "max_steps=4",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "| Method |" in res.output
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["method"] for r in rows] == ["Random", "Ours-C-N", "ZSI"]
    # the random walker borrows the first checkpoint's stop rule
    assert rows[0]["stop_threshold"] == rows[1]["stop_threshold"] is not None
    trials = json.loads((out / "trials.json").read_text())
    assert len(trials) == 3 * 4 and {"success", "steps", "trajectory", "spl"} <= set(trials[0])
    assert (out / "trajectories-Ours-C-N.png").exists()
    assert (out / "similarity-Ours-C-N.png").exists()
    assert list(out.glob("video-*.gif"))


def test_cli_stop_threshold_override(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    # Every unit distance is under 2: with that threshold each agent stops at its first view.
    out = tmp_path / "eval"
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--checkpoint",
            str(tiny_checkpoints["ours"]),
            "--trials",
            "1",
            "--set",
            "stop_threshold=2",
            "--videos",
            "0",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    trials = json.loads((out / "trials.json").read_text())
    assert trials and all(t["stopped"] and t["steps"] == 0 for t in trials)
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--checkpoint",
            str(tiny_checkpoints["ours"]),
            "--set",
            "stop_threshold=3",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 2 and "stop_threshold must be a unit distance in (0, 2]" in res.output
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--checkpoint",
            str(tiny_checkpoints["ours"]),
            "--set",
            "stop_threshold=1e-6",
            "--trials",
            "1",
            "--videos",
            "0",
            "--set",
            "max_steps=2",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output  # YAML's string "1e-6" is a number too
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert rows[0]["stop_threshold"] == pytest.approx(1e-6, abs=1e-5)


def test_policy_agent_forgets_after_a_bump_and_resets_its_lstm(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    """In the real room: facing a wall 0.05 m away, forward is blocked, and the trial loop tells
    the agent, which then forgets its previous action (and, with reset, its LSTM state)."""
    system = load_system(tiny_checkpoints["ours"])
    # the same trial, with and without the bump handling: only the handling differs
    wall = Episode("wall", (2.7, 0.0, 0.0), (0.0, 0.0, 0.0))
    calls: list[tuple[int, bool]] = []

    class Pushing(LearnedAgent):
        def act(self, obs: np.ndarray) -> int:
            super().act(obs)
            self.prev = torch.tensor([0])  # it pushed forward
            return 0

        def bumped(self) -> None:
            super().bumped()
            calls.append((int(self.prev[0]), self.state is None))

    for mode, expect in (("keep", (0, False)), ("forget-prev", (-1, False)), ("reset", (-1, True))):
        calls.clear()
        t = run_trial(
            world, Pushing(system, "p", after_bump=mode), wall, 0, 0, EvalConfig(max_steps=3)
        )
        assert t.collisions == 3 and calls and all(c == expect for c in calls), (mode, calls)
    agent = LearnedAgent(system, "r", lstm_reset=2)
    agent.stopper.system.stop_threshold.fill_(1e-9)  # never stop: we watch the LSTM state
    rng = np.random.default_rng(0)
    agent.reset(rng.integers(0, 256, (42, 42), dtype=np.uint8), rng)
    states: list[bool] = []
    real_act = system.act

    def act(*args, **kw):  # records the state the agent hands on
        states.append(args[3] is None)
        return real_act(*args, **kw)

    system.act = act
    for _ in range(4):
        assert agent.act(rng.integers(0, 256, (42, 42), dtype=np.uint8)) in range(4)
    assert states == [True, False, True, False]  # fresh at steps 0 and 2


def test_cli_evaluate_bad_input(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    outputs: list[str] = []

    def run(*args: str) -> tuple[int, str]:
        r = runner.invoke(app, ["evaluate", "--out", str(tmp_path / "o"), *args])
        outputs.append(r.output)
        return r.exit_code, r.output

    code, text = run("--checkpoint", str(tmp_path / "missing.ckpt"))
    assert code == 2 and "does not exist" in text
    code, text = run("--agent", "ours", "--runs", str(tmp_path / "no-runs"))
    assert code == 2 and "no checkpoint found" in text
    code, text = run("--agent", "zsi", "--checkpoint", str(tiny_checkpoints["ours"]))
    assert code == 2 and "needs a checkpoint of a `--model zsi` fit" in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "room: default\nepisodes:\n  - {name: X, start: [-1.0, 0.2, 0], goal: [0, 0, 0]}\n"
    )
    code, text = run("--checkpoint", str(tiny_checkpoints["ours"]), "--episodes", str(bad))
    assert code == 2 and "episode X: start (-1.00, 0.20) is inside an obstacle" in text
    bad.write_text("room: default\nepisodes:\n  - {name: Y, start: [0, 0], goal: [0, 0, 0]}\n")
    code, text = run("--checkpoint", str(tiny_checkpoints["ours"]), "--episodes", str(bad))
    assert code == 2 and "a pose is [x, y, yaw_degrees]" in text
    bad.write_text("room: attic\nepisodes:\n  - {name: Z, start: [0, 0, 0], goal: [1, 1, 0]}\n")
    code, text = run("--checkpoint", str(tiny_checkpoints["ours"]), "--episodes", str(bad))
    assert code == 2 and "episodes are for room 'attic'" in text
    code, text = run("--agent", "dqn", "--checkpoint", str(tiny_checkpoints["ours"]))
    assert code == 2 and "unknown agent 'dqn'" in text
    ours = str(tiny_checkpoints["ours"])
    code, text = run("--checkpoint", ours, "--set", "after_bump=turn")
    assert code == 2 and "unknown after_bump 'turn' (valid: keep, forget-prev, reset)" in text
    code, text = run("--checkpoint", ours, "--set", "lstm_reset=-3")
    assert code == 2 and "lstm_reset must be 0 (never)" in text
    code, text = run("--checkpoint", ours, "--set", "motion=wheels")
    assert code == 2 and "unknown motion 'wheels'" in text
    assert len(outputs) == 10
    assert all("Traceback" not in t and len(t.strip().splitlines()) == 1 for t in outputs)
    assert not (tmp_path / "o").exists()  # no run got far enough to write anything


def test_test_motion_changes_the_body_not_the_frames(world: World) -> None:
    """``motion=dynamic`` at test: the same actions move the wheeled body a little off the
    nominal moves (the unmodelled error the robustness row measures), the frames at a pose are
    the checkpoint's, and "" leaves the environment as it was."""
    from vaimitate.navigate.evaluate import with_motion
    from vaimitate.sim.world import describe_env, world_from_description

    env = describe_env(world.env)
    assert with_motion(env, "") is env
    start = (-1.5, -0.5, 0.3)
    assert world.is_free(*start)
    actions = [0, 0, 0, 2, 2, 0, 0, 1, 0, 0]
    ends = []
    for motion in ("kinematic", "dynamic"):
        with world_from_description(with_motion(env, motion)) as w:
            assert w.robot.motion == motion
            w.robot.set_pose(*start)
            assert not any(w.step(a) for a in actions)
            ends.append(np.asarray(w.pose))
            frame = w.camera.render(*start)
        assert np.array_equal(frame, world.camera.render(*start))
    off = math.hypot(*(ends[1][:2] - ends[0][:2]))
    assert 0.002 < off < 0.1, off  # a few per cent of the 0.7 m driven, not a different path


def test_start_jitter_is_small_and_seeded(world: World, episodes: list[Episode]) -> None:
    from vaimitate.navigate.trials import jittered_start

    ep = episodes[0]
    a = jittered_start(world, ep, CFG, np.random.default_rng([0, 0, 1]))
    b = jittered_start(world, ep, CFG, np.random.default_rng([0, 0, 1]))
    assert a == b and math.hypot(a[0] - ep.start[0], a[1] - ep.start[1]) < 0.3


def eval_files(args: list[str], out: Path) -> dict[str, bytes]:
    res = runner.invoke(app, ["evaluate", *args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    return {n: (out / n).read_bytes() for n in ("trials.json", "summary.json", "table.md")}


@pytest.mark.slow
def test_the_same_command_writes_the_same_bytes_and_an_agent_alone_its_trials(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    """random, ours and nav; the nav agent on a fresh copy of its data, so that the first run
    builds its graph and metric map and the second reads them from the .cache folder."""
    data = tmp_path / "data"
    data.mkdir()
    for f in [*tiny_dataset.glob("shard-*.h5"), tiny_dataset / "manifest.json"]:
        (data / f.name).write_bytes(f.read_bytes())
    common = ["--checkpoint", str(tiny_checkpoints["ours"]), "--trials", "2", "--videos", "0"]
    common += ["--workers", "1"]  # the first run plays on the graph it has just built
    common += ["--set", "max_steps=6", "--set", "min_path=1", "--set", f"nav.data={data}"]
    agents = ["--agent", "random", "--agent", "ours", "--agent", "nav"]
    first = eval_files([*common, *agents], tmp_path / "a")
    assert list((data / ".cache").glob("nav-map-*.npz"))  # built by the first run
    assert eval_files([*common, *agents], tmp_path / "b") == first
    summary = json.loads(first["summary.json"])
    assert "seconds" not in summary and summary["figures"][0] == "trajectories-Random.png"
    assert json.loads((tmp_path / "a" / "timing.json").read_text())["seconds"] > 0
    together = json.loads(first["trials.json"])
    assert [t["method"] for t in together[::8]] == ["Random", "Ours-C-N", "Ours-C-N+nav(pixels)"]
    # a trial's seeds are (seed, episode, trial) whatever else is evaluated beside it
    for agent, method in (
        ("nav", "Ours-C-N+nav(pixels)"),
        ("random", "Random"),
        ("ours", "Ours-C-N"),
    ):
        alone = json.loads(eval_files([*common, "--agent", agent], tmp_path / agent)["trials.json"])
        assert alone == [t for t in together if t["method"] == method], agent
