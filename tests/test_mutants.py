"""Behaviours that only a mutation check found untested (docs/mutation.md): each test kills
mutants of learn/losses.py, learn/threshold.py, navigate/episodes.py, navigate/nav/posegraph.py
or data/checks.py that the rest of the suite let live. Expected values are worked by hand."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
import torch

from vaimitate.config import EvalConfig
from vaimitate.data import checks
from vaimitate.data.shards import ShardError, ShardInfo
from vaimitate.learn import losses, threshold
from vaimitate.learn.odometry import window_odometry
from vaimitate.navigate.episodes import (
    Episode,
    EpisodeError,
    check_episode,
    file_checks,
    load_episodes,
    resolve_episodes,
    visible_landmarks,
)
from vaimitate.navigate.nav.posegraph import solve
from vaimitate.sim.world import World

CFG = EvalConfig()


# learn/losses.py


def test_squared_distance_takes_any_leading_shape() -> None:
    a = torch.zeros(2, 2, 3)
    b = torch.tensor([[[1.0, 1.0, 1.0], [0.0, 0.0, 3.0]], [[0.0, 0.0, 0.0], [2.0, 2.0, 2.0]]])
    # per row: 3/3, 9/3, 0, 12/3
    assert losses.squared_distance(a, b).tolist() == [[1.0, 3.0], [0.0, 4.0]]


def test_ntuple_computes_in_float32_under_bfloat16() -> None:
    pred = torch.tensor([[1.0, 0.0]], dtype=torch.bfloat16)
    target = torch.tensor([[2.0, 0.0]], dtype=torch.bfloat16)
    negatives = torch.tensor([[[1.0, 0.0], [0.0, 5.0], [-1.0, 0.0]]], dtype=torch.bfloat16)
    value = losses.ntuple(pred, target, negatives)
    assert value.dtype == torch.float32
    expected = math.log(1 + math.exp(1 - 2) + math.exp(0 - 2) + math.exp(-1 - 2))
    assert value.item() == pytest.approx(expected, rel=1e-6)


def test_action_ce_weighted_mean() -> None:
    logits = torch.tensor([[0.0, 0.0, 0.0, 0.0], [math.log(3.0), 0.0, 0.0, 0.0]])
    action = torch.tensor([2, 0])
    # CE log 4 and log 2, weights 1 and 3: (2 log 2 + 3 log 2) / 4
    got = losses.action_ce(logits, action, torch.tensor([1.0, 3.0]))
    assert got.item() == pytest.approx(5 * math.log(2.0) / 4)


# learn/threshold.py


def test_unit_distance_is_per_row() -> None:
    a = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    b = torch.tensor([[0.0, 3.0], [0.0, 1.0]])
    got = threshold.unit_distance(a, b)
    assert got.shape == (2,)
    assert got.tolist() == pytest.approx([math.sqrt(2.0), 0.0], abs=1e-6)


def _two_frames(x: float, yaw_a: float, yaw_b: float) -> tuple[torch.Tensor, torch.Tensor]:
    """phi (1, 2, 2) of two different views, pose (1, 2, 3): x metres apart, yaws in degrees."""
    phi = torch.tensor([[[1.0, 0.0], [0.0, 1.0]]])
    pose = torch.tensor([[[0.0, 0.0, math.radians(yaw_a)], [x, 0.0, math.radians(yaw_b)]]])
    return phi, pose


def test_pose_pairs_compare_headings_by_their_difference() -> None:
    near, far = threshold.pose_pairs(*_two_frames(0.1, 100.0, 100.0))  # same heading
    assert (near.numel(), far.numel()) == (1, 0)


def test_pose_pairs_defaults_are_the_success_region_bounds_included() -> None:
    def near(x: float, yaw: float) -> int:
        return threshold.pose_pairs(*_two_frames(x, 0.0, yaw))[0].numel()

    assert near(0.5, 0.0) == 1 and near(0.0, 45.0) == 1 and near(0.5, 45.0) == 1
    assert near(0.5003, 0.0) == 0 and near(1.0, 0.0) == 0
    assert near(0.0, 45.001) == 0 and near(0.0, 45.5) == 0


def test_across_and_odometry_pairs_default_to_the_success_region() -> None:
    for x, yaw in ((1.0, 0.0), (0.0, 45.5)):
        phi, pose = _two_frames(x, 0.0, yaw)
        # two windows of one frame each
        near, far = threshold.across_pairs(phi.view(2, 1, 2), pose.view(2, 1, 3))
        assert (near.numel(), far.numel()) == (0, 1)
        near, far = threshold.odometry_pairs(phi, pose)
        assert (near.numel(), far.numel()) == (0, 1)


def test_pose_pairs_keep_an_even_stride_of_a_large_far_set() -> None:
    n = 400  # 79,800 pairs, all far: more than MAX_FAR_PAIRS, so every second one
    phi = torch.randn(1, n, 4, generator=torch.Generator().manual_seed(0))
    pose = torch.zeros(1, n, 3)
    pose[0, :, 0] = torch.arange(n, dtype=torch.float32)
    near, far = threshold.pose_pairs(phi, pose)
    assert near.numel() == 0
    assert far.numel() == math.ceil(n * (n - 1) // 2 / 2)


BIG_STEPS = {"config": {"forward_step_m": 0.2, "turn_step_deg": 30.0}}


def test_labelled_pairs_route_odometry_and_pose() -> None:
    action = torch.tensor([[0, 0, 0, 0, 0, 0, 1, 1, 1, 1]])
    phi = torch.randn(1, 11, 8, generator=torch.Generator().manual_seed(1))
    pose = torch.zeros(1, 11, 3)  # every frame at one pose: all pose pairs are near
    for env, steps, deg in ((None, (0.1, 15.0), 45.0), (BIG_STEPS, (0.2, 30.0), 20.0)):
        got = threshold.labelled_pairs("odometry", phi, pose, action, env, 0.5, deg)
        want = threshold.odometry_pairs(phi, window_odometry(action, *steps), 0.5, deg)
        assert got[1].numel() > 0
        for g, w in zip(got, want, strict=True):
            assert torch.equal(g, w)
    near, far = threshold.labelled_pairs("pose", phi, pose, action, None, 0.5, 45.0)
    assert (near.numel(), far.numel()) == (55, 0)


def test_gather_1d_pads_and_cuts_every_rank() -> None:
    other = torch.tensor([7.0, 8.0, 9.0], dtype=torch.float64)

    def all_gather(x: torch.Tensor) -> torch.Tensor:
        if x.dtype == torch.int64:  # the counts
            return torch.stack([x, torch.tensor([3])])
        return torch.stack([x, other.to(x.dtype)])  # all_gather keeps the dtype

    got = threshold.gather_1d([torch.tensor([1.0], dtype=torch.float64)], all_gather, 2)
    assert got.dtype == torch.float64 and got.tolist() == [1.0, 7.0, 8.0, 9.0]

    def never(x: torch.Tensor) -> torch.Tensor:
        raise AssertionError("one rank gathers nothing")

    assert threshold.gather_1d([torch.tensor([1.0, 2.0])], never, 1).tolist() == [1.0, 2.0]
    assert threshold.gather_1d([], never, 1).shape == (0,)

    def no_frames(x: torch.Tensor) -> torch.Tensor:
        if x.dtype == torch.int64:
            return torch.stack([x, x])
        raise AssertionError("nothing to gather")

    assert threshold.gather_1d([], no_frames, 2).shape == (0,)


def test_thresholds_at_the_ends_of_the_sorted_distances() -> None:
    # the best cut is after the last distance: just over it
    near, far = (
        torch.tensor([0.1, 0.2], dtype=torch.float64),
        torch.tensor([0.9], dtype=torch.float64),
    )
    last = threshold.far_rate_threshold(near, far, 1.0)
    assert last is not None and last.threshold == pytest.approx(0.9 + 5e-7, abs=1e-9)
    # the best cut is after the second last: midway to the last
    second = threshold.youden_threshold(torch.tensor([0.1, 0.2]), torch.tensor([0.9]))
    assert second is not None and second.threshold == pytest.approx(0.55)
    one = threshold.youden_threshold(torch.tensor([0.1]), torch.tensor([0.5]))
    assert one is not None and one.threshold == pytest.approx(0.3)
    # a far pair closest of all: half the smallest distance, nothing under it
    never = threshold.far_rate_threshold(torch.tensor([0.5]), torch.tensor([0.1, 0.9]), 0.0)
    assert never is not None and never.threshold == pytest.approx(0.05)
    assert (never.near_under, never.far_under) == (0.0, 0.0)
    assert isinstance(never.far_under, float)


def test_far_rate_default_is_one_percent() -> None:
    near = torch.tensor([0.1, 0.3])
    far = torch.tensor([0.2] + [1.0] * 99)  # 1 % of the far pairs at 0.2
    found = threshold.far_rate_threshold(near, far)
    assert found is not None and found.threshold == pytest.approx(0.65)


# navigate/episodes.py


def test_an_unknown_episodes_file_lists_the_known_ones(tmp_path: Path) -> None:
    with pytest.raises(
        EpisodeError,
        match=r"'nope' not found \(known: default, dev, dev-walls, .*near, or a \.yaml path\)",
    ):
        resolve_episodes("nope")
    yml = tmp_path / "mine.yml"
    yml.write_text("episodes: []\n")
    assert resolve_episodes(str(yml)) == yml


def test_a_files_check_block_overrides_the_config(tmp_path: Path) -> None:
    path = tmp_path / "e.yaml"
    one = "episodes:\n  - {start: [0, 0, 0], goal: [1, 1, 0]}\n"
    path.write_text("check: {min_path: 5, max_path: '15', overlap: allow}\n" + one)
    cfg = file_checks(dataclasses.replace(CFG, episodes=str(path)))
    assert (cfg.min_path, cfg.max_path, cfg.overlap, cfg.episodes) == (5, 15, "allow", str(path))
    path.write_text("check: {min_path: 5}\n" + one)  # overlap stays the config's
    cfg = file_checks(dataclasses.replace(CFG, episodes=str(path)))
    assert (cfg.min_path, cfg.max_path, cfg.overlap) == (5, CFG.max_path, "forbid")
    path.write_text("check: {min_path: five}\n" + one)
    with pytest.raises(EpisodeError, match=r"bad 'check' values \{'min_path': 'five'\}"):
        file_checks(dataclasses.replace(CFG, episodes=str(path)))


def test_load_episodes_reads_names_poses_and_room(tmp_path: Path) -> None:
    path = tmp_path / "e.yaml"
    path.write_text(
        "room: lab\nepisodes:\n"
        "  - {name: a, start: [1, 2, 90], goal: [0, -1, -45]}\n"
        "  - {start: [0, 0, 0], goal: [1, 1, 180]}\n"
    )
    room, eps = load_episodes(str(path))
    assert room == "lab"
    assert eps[0] == Episode("a", (1.0, 2.0, math.pi / 2), (0.0, -1.0, -math.pi / 4))
    assert eps[1] == Episode("1", (0.0, 0.0, 0.0), (1.0, 1.0, math.pi))
    path.write_text("episodes:\n  - {start: [0, 0, 0], goal: [1, 1, 0]}\n")
    assert load_episodes(str(path))[0] == "default"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("episodes: []", "needs a non-empty list under 'episodes'"),
        ("episodes: {a: 1}", "needs a non-empty list under 'episodes'"),
        ("episodes:\n  - {start: [0, 0, 0]}", "episode 0 needs 'start' and 'goal'"),
        (
            "episodes:\n  - {name: a, start: [1, 2], goal: [0, 0, 0]}",
            r"episode a start: a pose is \[x, y, yaw_degrees\], got \[1, 2\]",
        ),
        (
            "episodes:\n  - {name: b, start: [0, 0, 0], goal: [0, .nan, 0]}",
            r"episode b goal: pose \[0, nan, 0\] is not finite",
        ),
    ],
)
def test_bad_episodes_files_say_what_is_wrong(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "e.yaml"
    path.write_text(text + "\n")
    with pytest.raises(EpisodeError, match=message):
        load_episodes(str(path))


def test_visible_landmarks_count_pixels_from_min_pixels() -> None:
    seg = np.array([[0, 1, 1], [2, 2, 2]])  # 1 pixel of floor, 2 of the sofa, 3 of a wall

    def render(x: float, y: float, yaw: float, segmentation: bool) -> tuple[None, np.ndarray]:
        return None, seg

    world = SimpleNamespace(
        camera=SimpleNamespace(render=render), room=SimpleNamespace(landmarks={1: "sofa", 2: "w"})
    )
    assert visible_landmarks(world, (0.0, 0.0, 0.0), 2) == {"sofa", "w"}  # type: ignore[arg-type]
    assert visible_landmarks(world, (0.0, 0.0, 0.0), 3) == {"w"}  # type: ignore[arg-type]


def test_check_episode_names_what_is_wrong(world: World) -> None:
    ep = load_episodes("default")[1][0]
    ok = check_episode(world, ep, CFG)
    assert (ok.name, ok.start, ok.goal) == (ep.name, ep.start, ep.goal)
    assert CFG.min_path <= ok.path <= CFG.max_path
    pillar = (-1.0, 0.2, 0.0)
    with pytest.raises(EpisodeError, match=r": start \(-1\.00, 0\.20\) is inside an obstacle or"):
        check_episode(world, Episode("s", pillar, ep.goal), CFG)
    with pytest.raises(EpisodeError, match=r": goal \(-1\.00, 0\.20\) is inside an obstacle or"):
        check_episode(world, Episode("g", ep.start, pillar), CFG)
    with pytest.raises(EpisodeError, match=r"unknown overlap 'x' \(valid: forbid, allow\)"):
        check_episode(world, ep, dataclasses.replace(CFG, overlap="x"))
    with pytest.raises(EpisodeError, match="overlap") as caught:
        check_episode(world, Episode("v", ep.start, ep.start), EvalConfig(min_path=0))
    names = re.search(r"\((.*) visible in both\)", str(caught.value))
    assert names is not None
    assert set(names[1].split(", ")) <= set(world.room.landmarks.values())


# navigate/nav/posegraph.py


def test_solve_joins_two_turned_segments_and_drops_a_closure_a_metre_off() -> None:
    # Segment 0 walks along x; segment 1 truly starts at (1, -1) facing +y, so in its own frame
    # the places (1, 0) and (2, 0) of segment 0, heading 0, are (1, 0) and (1, -1) at -90°.
    r = math.radians(-90.0)
    local = np.array(
        [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [0, 0, 0], [1, 0, r], [1, -1, r], [1, -2, r]],
        dtype=float,
    )
    segment = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    world_xy = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [1, -1], [1, 0], [2, 0], [3, 0]], float)
    pairs = np.array([(1, 5), (2, 6), (3, 7), (0, 5)])  # the last: (0, 0) vs (1, 0), a metre off
    pose, part, kept = solve(local, segment, pairs)
    assert kept.tolist() == [True, True, True, False]
    assert len(set(part.tolist())) == 1
    d = np.hypot(*(pose[:, None, :2] - pose[None, :, :2]).transpose(2, 0, 1))
    true = np.hypot(*(world_xy[:, None] - world_xy[None]).transpose(2, 0, 1))
    assert np.abs(d - true).max() < 1e-6
    turn = pose[5:, 2] - pose[1:4, 2]
    assert np.abs((turn + np.pi) % (2 * np.pi) - np.pi).max() < 1e-6
    # with a looser cut the metre-off closure stays
    assert solve(local, segment, pairs, cut_m=1.5)[2].tolist() == [True] * 4


# data/checks.py

CAMERA = {"config": {"camera": {"height": 2, "width": 2}}}


def _shard(path: Path, **change: object) -> ShardInfo:
    """A hand-made 4-frame shard of 2 segments (actions 0, 1, -1 | -1) at ``path``; ``change``
    replaces a dataset's array (or drops it: None). Returns its ShardInfo."""
    arrays: dict[str, object] = {
        "rgb": np.zeros((4, 2, 2, 3), np.uint8),
        "pose": np.zeros((4, 3), np.float32),
        "action": np.array([0, 1, -1, -1], np.int8),
        "segment": np.array([0, 0, 0, 1], np.int32),
        "collided": np.zeros(4, bool),
    } | change
    with h5py.File(path, "w") as f:
        for name, value in arrays.items():
            if value is not None:
                f[name] = value
    return ShardInfo(path, 0, "id", 0, 2, CAMERA, {}, {})


def test_read_checked_returns_the_small_arrays(tmp_path: Path) -> None:
    info = _shard(tmp_path / "s.h5")
    arrays = checks.read_checked(tmp_path / "s.h5", info)
    assert sorted(arrays) == ["action", "collided", "pose", "segment"]
    assert arrays["action"].tolist() == [0, 1, -1, -1]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"rgb": None}, "dataset 'rgb' is missing"),
        (
            {"pose": np.zeros((4, 2), np.float32)},
            r"'pose' is float32\[4, 2\], expected float32\[N, 3\]",
        ),
        (
            {"rgb": np.zeros((4, 2, 3, 3), np.uint8)},
            r"'rgb' is uint8\[4, 2, 3, 3\], expected uint8\[N, 2, 2, 3\]",
        ),
        ({"collided": np.zeros(3, bool)}, "datasets have different numbers of frames"),
        (
            {
                "rgb": np.zeros((0, 2, 2, 3), np.uint8),
                "pose": np.zeros((0, 3), np.float32),
                "action": np.zeros(0, np.int8),
                "segment": np.zeros(0, np.int32),
                "collided": np.zeros(0, bool),
            },
            "no frames",
        ),
        ({"action": np.array([0, 7, -1, -1], np.int8)}, r"actions out of range: \[7\]$"),
        ({"action": np.array([0, 7, 9, -1], np.int8)}, r"actions out of range: \[7, 9\]$"),
        (
            {"pose": np.array([[0, 0, 0], [np.nan, 0, np.inf]] * 2, np.float32)},
            r"non-finite poses \(2 frames\)$",
        ),
        ({"action": np.array([0, 1, 2, -1], np.int8)}, "3 transitions, attribute says 2$"),
        ({"segment": np.array([1, 1, 1, 2], np.int32)}, "segments are not contiguous ids from 0$"),
        ({"segment": np.array([0, 0, 0, 2], np.int32)}, "segments are not contiguous ids from 0$"),
        (
            {"action": np.array([0, -1, 1, -1], np.int8)},
            "a segment does not end exactly at its one action -1$",
        ),
    ],
)
def test_read_checked_names_the_first_problem(
    tmp_path: Path, change: dict[str, object], message: str
) -> None:
    info = _shard(tmp_path / "s.h5", **change)
    with pytest.raises(ShardError, match="^s.h5: " + message):
        checks.read_checked(tmp_path / "s.h5", info)


def test_read_checked_refuses_a_group_and_a_bad_env(tmp_path: Path) -> None:
    info = _shard(tmp_path / "s.h5", segment=None)
    with h5py.File(tmp_path / "s.h5", "a") as f:
        f.create_group("segment")
    with pytest.raises(ShardError, match="^s.h5: 'segment' is not a dataset$"):
        checks.read_checked(tmp_path / "s.h5", info)
    info = _shard(tmp_path / "s.h5")
    for env in ({}, {"config": {"camera": {"height": "x", "width": 2}}}, {"config": None}):
        bad = dataclasses.replace(info, env=env)
        with pytest.raises(
            ShardError, match=r"^s.h5: malformed 'env' attribute \(no camera size\)$"
        ):
            checks.read_checked(tmp_path / "s.h5", bad)


def test_read_checked_reports_an_unreadable_shard_on_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    info = _shard(tmp_path / "s.h5")

    def broken(a: dict, info: ShardInfo) -> str | None:
        raise OSError("can't read\n  chunk 3")

    monkeypatch.setattr(checks, "_values", broken)
    with pytest.raises(ShardError, match=r"^s.h5: unreadable data \(can't read chunk 3\)$"):
        checks.read_checked(tmp_path / "s.h5", info)
    assert checks.one_line(ValueError(" a\n\tb  c ")) == "a b c"


def test_checksum_cache_keeps_only_well_formed_entries(tmp_path: Path) -> None:
    (tmp_path / ".cache").mkdir()
    digest = "0" * 64
    shards = {
        "good": [1, 2, digest],
        "short": [1, 2],
        "long": [1, 2, digest, 4],
        "not a list": "1 2",
        "float size": [1.0, 2, digest],
        "float time": [1, 2.0, digest],
        "digest not text": [1, 2, 3],
        "digest too short": [1, 2, "0" * 63],
    }
    path = tmp_path / checks.CHECKSUMS
    path.write_text(json.dumps({"format": checks.CHECKSUMS_FORMAT, "shards": shards}))
    assert checks.ChecksumCache(tmp_path).entries == {"good": (1, 2, digest)}
    assert checks.ChecksumCache(tmp_path, use=False).entries == {}
    path.write_text(json.dumps({"format": "other", "shards": shards}))
    assert checks.ChecksumCache(tmp_path).entries == {}
    for text in (
        "[1, 2]",
        '{"format": "vaimitate-checksums"}',
        '{"format": "vaimitate-checksums", "shards": 3}',
    ):
        path.write_text(text)
        assert checks.ChecksumCache(tmp_path).entries == {}


def test_checksum_cache_hits_misses_and_saves_only_changes(tmp_path: Path) -> None:
    shard = tmp_path / "a.h5"
    shard.write_bytes(b"abc")
    true = hashlib.sha256(b"abc").hexdigest()
    cache = checks.ChecksumCache(tmp_path)
    assert (cache.entries, cache.changed, cache.path) == ({}, False, tmp_path / checks.CHECKSUMS)
    assert cache.sha256(shard) == true and cache.changed
    st = shard.stat()
    assert cache.entries == {"a.h5": (st.st_size, st.st_mtime_ns, true)}
    cache.save(["a.h5", "b.h5"])
    saved = json.loads(cache.path.read_text())
    assert saved == {
        "format": checks.CHECKSUMS_FORMAT,
        "shards": {"a.h5": [3, st.st_mtime_ns, true]},
    }
    # a hit comes from the cache: a remembered digest for the same size and mtime wins
    fake = "f" * 64
    cache.path.write_text(
        json.dumps(
            {"format": checks.CHECKSUMS_FORMAT, "shards": {"a.h5": [3, st.st_mtime_ns, fake]}}
        )
    )
    again = checks.ChecksumCache(tmp_path)
    assert again.sha256(shard) == fake and not again.changed
    # nothing changed, every entry kept: the file is not written again
    cache.path.unlink()
    again.save(["a.h5"])
    assert not cache.path.exists()
    # a shard gone: its entry is dropped from the file
    again.save([])
    assert json.loads(cache.path.read_text())["shards"] == {}
    # a changed shard (another size) is hashed again
    shard.write_bytes(b"abcd")
    assert again.sha256(shard) == hashlib.sha256(b"abcd").hexdigest()
