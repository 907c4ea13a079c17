"""The topological memory (navigate/memory.py), the `nav` agent's graph core: graph search, loop
closures, the closures' cache, and the dataset the graph is built from."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import NavConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate import graph
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.navigate.neighbours import coarse_dtype, mutual_neighbours, nearest

runner = CliRunner()


def chain_memory(closure_cost: float = 5.0) -> TopoMemory:
    # segment 0: frames 0-3, three forwards; segment 1: frames 4-7, three right turns.
    # A loop closure says frame 3 and frame 4 are the same place.
    action = np.array([0, 0, 0, -1, 1, 1, 1, -1])
    feats = np.eye(8, dtype=np.float32)
    return TopoMemory.build(feats, action, np.array([[3, 4]]), closure_cost)


def test_cost_and_plan_follow_the_recorded_actions_across_a_closure() -> None:
    mem = chain_memory(closure_cost=5.0)
    cost = mem.cost_to(np.array([7]))
    assert cost[0] == 3 + 5 + 3 and cost[4] == 3 and cost[7] == 0
    # a right turn is undone by a left one: from 7 back to 4 costs 3, but not the forwards
    back = mem.cost_to(np.array([4]))
    assert back[7] == 3 and back[1] == 2 + 5 and math.isinf(mem.cost_to(np.array([0]))[3])
    plan = mem.plan(0, cost, max_actions=10)
    assert plan == [(0, 1), (0, 2), (0, 3), (1, 5), (1, 6), (1, 7)]  # the closure needs no action
    assert mem.plan(0, cost, max_actions=2) == [(0, 1), (0, 2)]
    assert mem.plan(7, cost, max_actions=5) == []  # at the goal
    assert mem.plan(0, mem.cost_to(np.array([0])), 5) == []
    assert SAME_PLACE == -1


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


def test_a_damaged_closures_cache_is_rebuilt(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path]
) -> None:
    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    # unverified and loose enough that the tiny graph has closures
    cfg = NavConfig(data=str(dataset_copy), closures="mutual", closure_dist=2.0)
    for old in (dataset_copy / ".cache").glob("nav-closures-*.npy"):  # other tests' graphs
        old.unlink()
    first = make_nav_agent(system, ckpt, cfg).memory
    (cache,) = (dataset_copy / ".cache").glob("nav-closures-*.npy")
    whole = np.load(cache)  # the closures before the map's check (nav.map_check)
    cache.write_bytes(cache.read_bytes()[:20])  # truncated mid-header
    again = make_nav_agent(system, ckpt, cfg).memory
    assert np.array_equal(again.pairs, first.pairs) and len(first.pairs) > 0
    assert np.array_equal(np.load(cache), whole) and len(whole) >= len(first.pairs)


def test_the_closures_cache_is_keyed_by_the_code_that_builds_it(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path], monkeypatch
) -> None:
    """A cache written by other build code is never read: round 13 read one written between two
    commits (graph.BUILD_CODE). The key holds every module's source and the torch version."""
    code = graph.build_code()
    for name in graph.BUILD_CODE:
        assert (Path(graph.__file__).parent / name).read_bytes() in code
    assert torch.__version__.encode() in code
    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    cfg = NavConfig(data=str(dataset_copy), closures="mutual", closure_dist=2.0)
    make_nav_agent(system, ckpt, cfg)
    before = {p.name for p in (dataset_copy / ".cache").glob("nav-closures-*.npy")}
    monkeypatch.setattr(graph, "build_code", lambda: code + b"# an edit")
    make_nav_agent(system, ckpt, cfg)
    after = {p.name for p in (dataset_copy / ".cache").glob("nav-closures-*.npy")}
    assert len(after - before) == 1  # built anew under its own key


def test_old_caches_of_one_kind_are_pruned_least_recently_used_first(tmp_path: Path) -> None:
    """Writing a cache keeps the ``keep`` most recently used of its kind (a load counts as a
    use); other kinds and the temporary files of a save in progress are left alone."""
    import os

    from vaimitate.navigate.memory import load_pairs, save_atomic

    pairs = np.zeros((3, 2), dtype=np.int64)
    old = [tmp_path / f"nav-closures-{k:04d}.npy" for k in range(5)]
    for k, path in enumerate(old):
        np.save(path, pairs)
        os.utime(path, (1000 + k, 1000 + k))  # 0000 oldest
    other = tmp_path / "nav-emb-aaaa.npy"
    np.save(other, np.zeros((2, 2), dtype=np.float32))
    os.utime(other, (1, 1))  # older than all, but another kind
    busy = tmp_path / "nav-closures-ffff.123.tmp.npy"
    np.save(busy, pairs)
    os.utime(busy, (1, 1))
    assert load_pairs(old[0]) is not None  # used now: the newest
    save_atomic(tmp_path / "nav-closures-new0.npy", pairs, keep=3)
    left = sorted(p.name for p in tmp_path.glob("nav-closures-*.npy") if ".tmp." not in p.name)
    assert left == ["nav-closures-0000.npy", "nav-closures-0004.npy", "nav-closures-new0.npy"]
    assert other.exists() and busy.exists()


def test_the_metric_map_is_cached_and_a_damaged_cache_solved_again(
    dataset_copy: Path, tiny_checkpoints: dict[str, Path]
) -> None:
    """The agent's map is the solver's own answer, whether solved or read back; a truncated
    cache is solved again and rewritten."""
    from vaimitate.data.frames import load_catalog
    from vaimitate.learn.odometry import catalog_odometry
    from vaimitate.navigate import posegraph

    ckpt = tiny_checkpoints["ours"]
    system = load_system(ckpt)
    cfg = NavConfig(data=str(dataset_copy), closures="mutual", closure_dist=2.0)
    for old in (dataset_copy / ".cache").glob("nav-map-*.npz"):  # other tests' maps
        old.unlink()
    first = make_nav_agent(system, ckpt, cfg)
    (cache,) = (dataset_copy / ".cache").glob("nav-map-*.npz")
    cat = load_catalog(dataset_copy)
    pairs = graph.graph_closures(first.scorer, first.u, cat, dataset_copy, cfg)
    pose, part, _ = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
    again = make_nav_agent(system, ckpt, cfg)  # read back
    for agent in (first, again):
        assert np.array_equal(agent.map_pose, pose) and np.array_equal(agent.map_part, part)
    cache.write_bytes(cache.read_bytes()[:40])
    third = make_nav_agent(system, ckpt, cfg)
    assert np.array_equal(third.map_pose, pose)
    with np.load(cache) as z:
        assert np.array_equal(z["pose"], pose)
