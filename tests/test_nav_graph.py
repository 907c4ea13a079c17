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
from vaimitate.navigate.nav.closures import near_and_offset_scores, per_frame, verified_closures
from vaimitate.navigate.nav.neighbours import coarse_dtype, mutual_neighbours, nearest
from vaimitate.navigate.nav.scores import FramePairs, HeadPairs, HeadScore, both_ways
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


def test_mutual_neighbours_skip_own_segment_and_need_both_ways() -> None:
    rng = np.random.default_rng(0)
    base = rng.normal(size=(4, 16)).astype(np.float32)
    feats = np.stack([base[0], base[0], base[0] + 0.01, base[1], base[2] + 0.5 * base[3]])
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.array([0, 0, 1, 1, 2])
    pairs = mutual_neighbours(feats, segment, k=1, max_dist=0.5, min_gap=10)
    # 0 and 1 are the same view but one step apart in one segment: never a closure. 2 is
    # nearest to both; 2's nearest is 0 or 1 (a tie), so exactly one of them pairs with it.
    assert len(pairs) == 1 and pairs[0, 1] == 2 and pairs[0, 0] in (0, 1)
    assert len(mutual_neighbours(feats, segment, k=1, max_dist=1e-4, min_gap=10)) == 0


def _full_matrix_pairs(
    feats: np.ndarray, segment: np.ndarray, k: int, max_dist: float, gap: int
) -> set[tuple[int, int]]:
    """The mutual k-nearest pairs from the whole F x F matrix (float64) with the whole mask,
    ties to the lowest column: the answer."""
    n = len(feats)
    cos = feats.astype(np.float64) @ feats.T.astype(np.float64)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    cos[(segment[i] == segment[j]) & (np.abs(i - j) < gap)] = -2.0  # the full mask
    knn = np.argsort(-cos, axis=1, kind="stable")[:, :k]
    dist = np.sqrt(np.clip(2 - 2 * np.take_along_axis(cos, knn, 1), 0, None))
    return {
        (a, int(b))
        for a in range(n)
        for b, d in zip(knn[a], dist[a], strict=True)
        if d < max_dist and a < b and a in knn[b]
    }


def test_mutual_neighbours_mask_only_the_diagonal_band_in_every_chunk() -> None:
    """The own-segment mask is applied to a band of columns per chunk (for speed): the pairs
    are those of the full-matrix mask, at chunk sizes that cut segments anywhere."""
    rng = np.random.default_rng(3)
    feats = rng.normal(size=(97, 6)).astype(np.float32)
    feats[40:60] = feats[:20] + 0.01 * rng.normal(size=(20, 6)).astype(np.float32)  # a loop
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.repeat(np.arange(5), [30, 25, 12, 20, 10])
    want = _full_matrix_pairs(feats, segment, 4, 1.5, 8)
    assert len(want) > 20
    for chunk in (1, 7, 16, 97, 200):
        got = mutual_neighbours(feats, segment, 4, 1.5, 8, chunk=chunk)
        assert {(int(a), int(b)) for a, b in got} == want, chunk


def _brute_nearest(x: np.ndarray, segment: np.ndarray, k: int, gap: int) -> np.ndarray:
    """(F, D) -> (F, k) each row's k nearest by float64 similarity over every column, the own
    segment's band masked, ties to the lowest column, in column order: the answer."""
    n = len(x)
    cos = x.astype(np.float64) @ x.T.astype(np.float64)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    cos[(segment[i] == segment[j]) & (np.abs(i - j) < gap)] = -2.0
    return np.sort(np.argsort(-cos, axis=1, kind="stable")[:, :k], axis=1)


def test_nearest_is_exact_whatever_precision_picks_the_candidates() -> None:
    """bfloat16 and float32 candidates give float64's k nearest with ties to the lowest
    column: few frames (every column a candidate) and many (blocks and the columns past the
    last whole one), identical twins across blocks, near ties finer than bfloat16 can see, and
    rows whose nearest crowd into one block."""
    rng = np.random.default_rng(5)
    for n, k, block, chunk in ((50, 4, 64, 16), (1000, 5, 64, 300), (777, 3, 16, 128)):
        x = rng.normal(size=(n, 12))
        t = n // 5
        x[n // 2 : n // 2 + t] = x[:t]  # identical twins, far apart in time
        x[n - 3 * t : n - 2 * t] = x[t] + 1e-4 * rng.normal(size=(t, 12))  # beyond bfloat16
        x[n - 3 :] = x[5]  # twins in the tail
        x = (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
        segment = np.repeat(np.arange(n // 25 + 1), 25)[:n]
        want = _brute_nearest(x, segment, k, 6)
        for coarse in (torch.bfloat16, torch.float32):
            got, val = nearest(
                torch.from_numpy(x), torch.from_numpy(segment), k, 6, chunk, coarse, block
            )
            assert np.array_equal(got.numpy(), want), (n, coarse)
            assert val.dtype == torch.float64
    assert coarse_dtype() in (torch.bfloat16, torch.float32)


def test_mutual_neighbours_on_blocks_match_the_full_matrix() -> None:
    """Enough frames for the blocked top-k (F > k * 64) and a threshold under sqrt 2."""
    rng = np.random.default_rng(4)
    feats = rng.normal(size=(700, 8)).astype(np.float32)
    feats[300:420] = feats[:120] + 0.05 * rng.normal(size=(120, 8)).astype(np.float32)
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.repeat(np.arange(7), 100)
    want = _full_matrix_pairs(feats, segment, 5, 0.5, 10)
    assert len(want) > 50
    got = mutual_neighbours(feats, segment, 5, 0.5, 10, chunk=128)
    assert {(int(a), int(b)) for a, b in got} == want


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


def _unit(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    u = rng.normal(size=(n, d)).astype(np.float32)
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _scorer(d: int) -> HeadScore:
    torch.manual_seed(0)
    heads = PairHeads(d, hidden=32).eval()
    return HeadScore(None, heads)  # the scores read only the heads


def test_the_head_on_pairs_by_index_matches_two_calls_on_their_features() -> None:
    rng = np.random.default_rng(0)
    u = _unit(rng, 50, 8)
    scorer = _scorer(8)
    i, j = rng.integers(0, 50, 300), rng.integers(0, 50, 300)
    fast, plain = HeadPairs(scorer.heads, u), FramePairs(scorer, u)
    for kind in ("near", "reach"):
        want = both_ways(getattr(scorer, kind), u[i], u[j])
        assert np.allclose(getattr(plain, kind)(i, j), want, atol=1e-7)
        assert np.allclose(getattr(fast, kind)(i, j), want, atol=1e-6), kind
        assert not np.allclose(want, want[::-1])  # the pairs differ: the check can fail
    HeadPairs.BATCH = 7  # batches cut anywhere give the same scores
    try:
        assert np.allclose(fast.reach(i, j), both_ways(scorer.reach, u[i], u[j]), atol=1e-6)
    finally:
        HeadPairs.BATCH = 65536
    assert fast.near(i[:0], j[:0]).shape == (0,)
    for pairs in (fast, plain):  # one pass for both gives each as its own call does
        near, reach = pairs.near_reach(i, j)
        assert np.allclose(near, pairs.near(i, j), atol=1e-7)
        assert np.allclose(reach, pairs.reach(i, j), atol=1e-7)
    assert fast.near_reach(i[:0], j[:0])[0].shape == (0,)


def test_aligned_scores_score_each_aligned_pair_as_the_plain_loop_does() -> None:
    rng = np.random.default_rng(1)
    u = _unit(rng, 120, 8)
    segment = np.repeat(np.arange(4), 30)
    scorer = _scorer(8)
    # a run along a revisit (its aligned pairs recur) and pairs at the segments' edges
    pairs = np.array([[3, 40], [4, 41], [5, 42], [0, 59], [29, 60], [31, 119], [10, 70]])
    window = 3
    got, near = near_and_offset_scores(scorer, u, segment, pairs, window)
    want = np.full(got.shape, np.nan, np.float32)
    for c, (a, b) in enumerate(pairs):
        for k, o in enumerate(range(-window, window + 1)):
            i, j = a + o, b + o
            inside = 0 <= i < 120 and 0 <= j < 120
            if inside and segment[i] == segment[a] and segment[j] == segment[b]:
                want[c, k] = both_ways(scorer.reach, u[[i]], u[[j]])[0]
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(want).sum() > 5 and (~np.isnan(want[:, window])).all()  # edges, o = 0
    assert np.allclose(got[~np.isnan(got)], want[~np.isnan(want)], atol=1e-6)
    # the pairs' own P(same place), from the same pass
    assert np.allclose(near, both_ways(scorer.near, u[pairs[:, 0]], u[pairs[:, 1]]), atol=1e-6)
    assert not np.allclose(near, got[:, window])  # near is bin 0 alone, not reach: it can fail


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
