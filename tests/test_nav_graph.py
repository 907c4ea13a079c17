"""The nav agent's graph: k-nearest neighbours, loop closures, the graph and one trial's costs
on it, the one cache, and the dataset the graph is built from (navigate/nav/topo.py,
closures.py, neighbours.py, scores.py, cache.py, build.py)."""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import torch
from typer.testing import CliRunner

from tests.conftest import nav_config
from vaimitate.cli import app
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.models.reach import PairHeads
from vaimitate.navigate.nav import build, posegraph
from vaimitate.navigate.nav.cache import Cache, prune
from vaimitate.navigate.nav.closures import per_frame, verified_closures
from vaimitate.navigate.nav.neighbours import mutual_neighbours
from vaimitate.navigate.nav.topo import FAILED, LOOP_PENALTY, SAME_PLACE, TopoMemory, TrialCosts

runner = CliRunner()


def chain_memory(closure_cost: float = 5.0) -> TopoMemory:
    """Segment 0: frames 0-3, three forwards; segment 1: frames 4-7, three right turns. A loop
    closure says frame 3 and frame 4 are the same place."""
    action = np.array([0, 0, 0, -1, 1, 1, 1, -1])
    segment = np.repeat([0, 1], 4)
    return TopoMemory.build(
        np.eye(8, dtype=np.float32), action, segment, np.array([[3, 4]]), closure_cost
    )


def test_costs_and_walks_follow_the_recorded_actions_across_a_closure() -> None:
    mem = chain_memory(closure_cost=5.0)
    to7 = TrialCosts(mem, [7])
    assert to7.to_goal[0] == 3 + 5 + 3 and to7.to_goal[4] == 3 and to7.to_goal[7] == 0
    # a right turn is undone by a left one: from 7 back to 4 costs 3, but not the forwards
    to4 = TrialCosts(mem, [4])
    assert to4.to_goal[7] == 3 and to4.to_goal[1] == 2 + 5
    assert math.isinf(TrialCosts(mem, [0]).to_goal[3])
    # the walk shows the closure as two consecutive nodes, and counts actions, not hops
    assert to7.walk(0, 10) == [0, 1, 2, 3, 4, 5, 6, 7]
    assert to7.walk(0, 2) == [0, 1, 2] and to7.walk(7, 5) == [7]
    assert [a for _, _, a in to7.moves(to7.walk(0, 10))] == [0, 0, 0, 1, 1, 1]
    assert to7.next_move([3, 4, 5]) == (2, 1)  # the closure hop has no action
    assert SAME_PLACE == -1


def test_a_failed_edge_is_dear_for_one_trial_and_the_plan_goes_round_it() -> None:
    """Segment A: 0 -F-> 1 -F-> 2 (the goal); segment B: 3 -L-> 4 -F-> 5 -F-> 6, with closures
    0~3 and 6~2 (cost 20). Worked by hand: from 0 the plan is A's two moves (cost 2); with
    0 -> 1 failed it is the closure, B's three moves and the closure back: 20 + 3 + 20."""
    action = np.array([0, 0, -1, 2, 0, 0, -1])
    segment = np.array([0, 0, 0, 1, 1, 1, 1])
    mem = TopoMemory.build(
        np.eye(7, dtype=np.float32), action, segment, np.array([[0, 3], [2, 6]]), 20.0
    )
    costs = TrialCosts(mem, [2])
    assert costs.to_goal[0] == 2 and costs.walk(0, 10) == [0, 1, 2]
    edge = costs.edge(0, 1)
    costs.fail_first_forward([0, 1, 2])
    assert costs.cost.data[edge] == FAILED and mem.cost.data[edge] != FAILED
    assert costs.to_goal[0] == 43 and costs.walk(0, 10) == [0, 3, 4, 5, 6, 2]
    assert TrialCosts(mem, [2]).to_goal[0] == 2  # the next trial starts from the graph's costs


def test_the_third_replan_from_a_node_makes_it_dear_and_the_plan_leaves_another_way() -> None:
    """Frame 5 reaches the goal 2 through 0 (the closure 5~0 at cost 1, then 0 -F-> 1 -F-> 2:
    3) or along its own segment (5 -F-> 6 -F-> 7 -F-> 8, the closure 8~2: 4). Replanning from
    0 a third time adds LOOP_PENALTY to 0's edges, and 5's plan takes its own way."""
    action = np.array([0, 0, -1, -1, -1, 0, 0, 0, -1])
    segment = np.array([0, 0, 0, 1, 2, 3, 3, 3, 3])
    pairs = np.array([[0, 5], [2, 8]])
    mem = TopoMemory.build(np.eye(9, dtype=np.float32), action, segment, pairs, 1.0)
    costs = TrialCosts(mem, [2])
    assert costs.to_goal[5] == 3 and costs.walk(5, 10) == [5, 0, 1, 2]
    for _ in range(2):
        costs.replanned_from(0)
        assert costs.to_goal[5] == 3  # twice is no loop yet
    costs.replanned_from(0)
    assert costs.visits[0] == 3 and costs.to_goal[0] == 2 + LOOP_PENALTY
    assert costs.to_goal[5] == 4 and costs.walk(5, 10) == [5, 6, 7, 8, 2]


def test_the_nav_agent_reads_the_fit_data_or_says_which_to_pass(
    tiny_checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    def run(ckpt: Path, *sets: str) -> tuple[int, str]:
        args = ["evaluate", "--agent", "nav", "--checkpoint", str(ckpt), "--out", str(tmp_path)]
        res = runner.invoke(app, [*args, *(a for s in sets for a in ("--set", s))])
        return res.exit_code, res.output

    code, text = run(tiny_checkpoints["ours"], f"nav.data={tmp_path / 'nowhere'}")
    assert code == 2 and "does not exist" in text and len(text.strip().splitlines()) == 1
    # a checkpoint outside its run folder: no config.yaml names its dataset
    bare = tmp_path / "bare" / "checkpoints" / "last.ckpt"
    bare.parent.mkdir(parents=True)
    shutil.copy2(tiny_checkpoints["ours"], bare)
    code, text = run(bare)
    assert code == 2 and "pass --set nav.data=DIR" in text, text


def _layout() -> tuple[np.ndarray, np.ndarray]:
    """Segments A (frames 0-20) and B (21-41) along smooth random walks. B 30-34 revisit A 5-9
    (a true loop: aligned neighbours match); B 38 alone looks like A 15 (a look-alike: its
    neighbours do not)."""
    rng = np.random.default_rng(0)

    def walk(n: int, dim: int = 64, step: float = 0.15) -> np.ndarray:
        x, out = rng.normal(size=dim), []
        for _ in range(n):
            x = x / np.linalg.norm(x)
            out.append(x)
            x = x + rng.normal(scale=step / np.sqrt(dim), size=dim)
        return np.array(out, np.float32)

    u = np.concatenate([walk(21), walk(21)])
    u[30:35] = u[5:10]
    u[38] = u[15]
    return u, np.repeat([0, 1], 21)


def _feature_scorer():
    from vaimitate.config import FitConfig
    from vaimitate.learn.system import VARSystem
    from vaimitate.navigate.nav.scores import FeatureScore

    system = VARSystem(FitConfig(dim=8))
    system.stop_threshold.fill_(0.3)
    return FeatureScore(system, PairHeads(64, 8))


def test_the_sequence_check_rejects_a_look_alike_closure() -> None:
    u, segment = _layout()
    cfg = nav_config("graph.candidates=2", "graph.closure_dist=0.1", "same_p=0.8")
    pairs, score = verified_closures(_feature_scorer(), u, segment, cfg)
    found = {tuple(p) for p in pairs.tolist()}
    assert (7, 32) in found and (5, 30) in found and (score >= 0.8).all()
    assert (15, 38) not in found
    assert all(i < 21 and 30 <= j <= 34 for i, j in found)  # only the revisit of A by B
    # mutual nearest neighbours (the ablation) take the look-alike
    assert [15, 38] in mutual_neighbours(u, segment, 1, 0.1, min_gap=6).tolist()


def test_a_frame_keeps_at_most_its_limit_of_closures_best_first() -> None:
    # closures (best first): 0-1, 0-2, 3-4, 1-2, 0-3; frame 0 is in three of them
    pairs = np.array([[0, 1], [0, 2], [3, 4], [1, 2], [0, 3]])
    order = np.arange(5)
    assert per_frame(order, pairs, 1, 5).tolist() == [0, 2]  # 0-2 and 1-2 reuse a frame
    assert per_frame(order, pairs, 2, 5).tolist() == [0, 1, 2, 3]  # 0-3: frame 0 is full
    assert per_frame(order, pairs, 3, 5).tolist() == [0, 1, 2, 3, 4]
    assert per_frame(order[::-1], pairs, 1, 5).tolist() == [4, 3]  # the order decides
    u, segment = _layout()
    base = ("graph.candidates=3", "graph.closure_dist=0.3", "same_p=0.8")
    free, _ = verified_closures(
        _feature_scorer(), u, segment, nav_config(*base, "graph.closures_per_frame=0")
    )
    assert np.bincount(free.ravel()).max() == 3  # the revisit: a frame with 3 closures
    for limit in (1, 2):
        cfg = nav_config(*base, f"graph.closures_per_frame={limit}")
        kept, _ = verified_closures(_feature_scorer(), u, segment, cfg)
        assert {tuple(p) for p in kept.tolist()} < {tuple(p) for p in free.tolist()}
        assert np.bincount(kept.ravel()).max() == limit


def test_a_damaged_closures_cache_is_rebuilt(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path]
) -> None:
    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    # unverified and loose enough that the tiny graph has closures
    cfg = nav_config(f"data={dataset_copy}", "closures=mutual", "graph.closure_dist=2.0")
    for old in (dataset_copy / ".cache").glob("nav-closures-*.npy"):  # other tests' graphs
        old.unlink()
    first = build.make_nav_agent(system, ckpt, cfg).memory
    (cache,) = (dataset_copy / ".cache").glob("nav-closures-*.npy")
    whole = np.load(cache)  # the closures before the map's check (nav.graph.map_check)
    cache.write_bytes(cache.read_bytes()[:20])  # truncated mid-header
    again = build.make_nav_agent(system, ckpt, cfg).memory
    assert np.array_equal(again.pairs, first.pairs) and len(first.pairs) > 0
    assert np.array_equal(np.load(cache), whole) and len(whole) >= len(first.pairs)


def test_the_closures_cache_is_keyed_by_the_code_that_builds_it(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path], monkeypatch
) -> None:
    """A cache written by other build code is never read: the key holds every build module's
    source and the torch version."""
    code = build.build_code()
    for name in build.BUILD_CODE:
        assert (Path(build.__file__).parent / name).read_bytes() in code
    assert torch.__version__.encode() in code
    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    cfg = nav_config(f"data={dataset_copy}", "closures=mutual", "graph.closure_dist=2.0")
    build.make_nav_agent(system, ckpt, cfg)
    before = {p.name for p in (dataset_copy / ".cache").glob("nav-closures-*.npy")}
    monkeypatch.setattr(build, "build_code", lambda: code + b"# an edit")
    build.make_nav_agent(system, ckpt, cfg)
    after = {p.name for p in (dataset_copy / ".cache").glob("nav-closures-*.npy")}
    assert len(after - before) == 1  # built anew under its own key


def test_old_entries_of_one_kind_are_pruned_least_recently_used_first(tmp_path: Path) -> None:
    """Saving keeps the ``keep`` most recently used of its kind (a load counts as a use);
    other kinds and the temporary files of a save in progress are left alone."""
    cache = Cache(tmp_path, keep=3)
    cache.folder.mkdir()
    pairs = np.zeros((3, 2), dtype=np.int64)
    old = [cache.path("closures", f"{k:04d}") for k in range(5)]
    for k, path in enumerate(old):
        np.save(path, pairs)
        os.utime(path, (1000 + k, 1000 + k))  # 0000 oldest
    other = cache.path("emb", "aaaa")
    np.save(other, np.zeros((2, 2), dtype=np.float32))
    os.utime(other, (1, 1))  # older than all, but another kind
    busy = cache.folder / "nav-closures-ffff.123.tmp.npy"
    np.save(busy, pairs)
    os.utime(busy, (1, 1))
    assert cache.get(old[0], lambda: pairs + 1, lambda a: True).sum() == 0  # read: used now
    cache.save(cache.path("closures", "new0"), pairs)
    left = sorted(p.name for p in cache.folder.glob("nav-closures-*.npy") if ".tmp." not in p.name)
    assert left == ["nav-closures-0000.npy", "nav-closures-0004.npy", "nav-closures-new0.npy"]
    assert other.exists() and busy.exists()
    assert prune(other, keep=1) == []  # alone of its kind
    # an entry the check refuses is computed again and replaced
    assert cache.get(old[0], lambda: pairs + 1, lambda a: a.sum() > 0).sum() == 6
    assert np.load(old[0]).sum() == 6


def test_the_metric_map_is_cached_and_a_damaged_cache_solved_again(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path]
) -> None:
    """The agent's map is the solver's own answer, whether solved or read back; a truncated
    cache is solved again and rewritten."""
    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    cfg = nav_config(f"data={dataset_copy}", "closures=mutual", "graph.closure_dist=2.0")
    for old in (dataset_copy / ".cache").glob("nav-map-*.npz"):  # other tests' maps
        old.unlink()
    first = build.make_nav_agent(system, ckpt, cfg)
    (cache,) = (dataset_copy / ".cache").glob("nav-map-*.npz")
    cat = load_catalog(dataset_copy)
    pairs = build.graph_closures(first.scorer, first.u, cat, Cache(dataset_copy), cfg)
    pose, part, _ = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
    again = build.make_nav_agent(system, ckpt, cfg)  # read back
    for agent in (first, again):
        assert np.array_equal(agent.metric_map[0], pose)
        assert np.array_equal(agent.metric_map[1], part)
    cache.write_bytes(cache.read_bytes()[:40])
    third = build.make_nav_agent(system, ckpt, cfg)
    assert np.array_equal(third.metric_map[0], pose)
    with np.load(cache) as z:
        assert np.array_equal(z["pose"], pose)


def test_map_check_plans_without_the_closures_the_map_rejects(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path
) -> None:
    system = load_system(tiny_checkpoints["ours"])
    # the tiny fit's head verifies no closure: mutual neighbours give the map some to test
    off = nav_config("closures=mutual", "graph.map_check=false")
    every = build.make_nav_agent(system, tiny_checkpoints["ours"], off)
    on = nav_config("closures=mutual", "graph.map_check=true")
    checked = build.make_nav_agent(system, tiny_checkpoints["ours"], on)
    cat = load_catalog(tiny_dataset)
    pairs = every.memory.pairs
    _, _, kept = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
    want = pairs[posegraph.checked(cat.segment, pairs, kept)]
    assert len(pairs) > len(want) > 0  # some dropped, some kept
    assert np.array_equal(checked.memory.pairs, want)
    # the map is the same either way: its last solve used the kept closures alone
    assert np.allclose(checked.metric_map[0], every.metric_map[0])
