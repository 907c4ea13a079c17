"""The `nav` agent from a checkpoint: its settings checked, the frames' features, the loop
closures, the metric map and the checked graph, then the agent (``make_nav_agent``).

Features, closures and the map are cached beside the dataset's shards (cache.py), keyed by
everything they depend on: every agent built on the same checkpoint, data and settings reads
them, and a change of any one builds anew.
"""

from __future__ import annotations

import functools
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import yaml

from vaimitate.config import ConfigError, NavConfig
from vaimitate.data.frames import Catalog, MemoryFrames, load_catalog
from vaimitate.data.validate import DatasetError
from vaimitate.learn import odometry
from vaimitate.learn.checkpoint import FitError
from vaimitate.learn.odometry import catalog_odometry, env_steps
from vaimitate.learn.reach import encode_frames
from vaimitate.learn.reach_stage import embed, reads_rgb, stage_frames
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import method_name
from vaimitate.navigate.nav import posegraph
from vaimitate.navigate.nav.agent import NavAgent
from vaimitate.navigate.nav.cache import Cache, key
from vaimitate.navigate.nav.closures import CLOSURES, closures
from vaimitate.navigate.nav.scores import SCORES, HeadScore
from vaimitate.navigate.nav.topo import TopoMemory
from vaimitate.truth import sealed

EXECUTE = ("map", "macro", "replay")
"""nav.execute"""
BUILD_CODE = ("closures.py", "neighbours.py", "scores.py", "topo.py")
"""the modules whose code decides the closures: their source is in the closures' cache key (a
version bumped by hand once let a stale cache stand in for the committed code's closures)"""


def build_code() -> bytes:
    """The source of ``BUILD_CODE`` and the torch version (its kernels round the scores)."""
    here = Path(__file__).parent
    return b"".join((here / name).read_bytes() for name in BUILD_CODE) + torch.__version__.encode()


def check_nav_config(cfg: NavConfig) -> None:
    """A one-line ConfigError for a setting the agent cannot work with."""
    for name, value, valid in (
        ("score", cfg.score, tuple(SCORES)),
        ("closures", cfg.closures, CLOSURES),
        ("execute", cfg.execute, EXECUTE),
    ):
        if value not in valid:
            raise ConfigError(f"unknown nav.{name} '{value}' (valid: {', '.join(valid)})")
    g, loc, d, s = cfg.graph, cfg.localise, cfg.drive, cfg.stop
    at_least_1 = {
        "graph.candidates": g.candidates,
        "graph.max_closures": g.max_closures,
        "goal.nodes": cfg.goal.nodes,
        "localise.nearest": loc.nearest,
        "localise.track": loc.track,
        "drive.chunk": d.chunk,
        "drive.window": d.window,
        "stop.views": s.views,
    }
    probability = {"same_p": cfg.same_p, "localise.margin": loc.margin, "stop.p": s.p}
    probability["stop.arrive_goal_p"] = s.arrive_goal_p
    # `not v >= 0` also catches NaN, which `v < 0` lets through as a silent 'off'
    non_negative = {
        "graph.window": g.window,
        "graph.closures_per_frame": g.closures_per_frame,
        "drive.yield_views": d.yield_views,
        "drive.goal_deg": d.goal_deg,
        "stop.hops": s.hops,
        "stop.veto_m": s.veto_m,
        "stop.home_max": s.home_max,
        "stop.home_min": s.home_min,
        "stop.arrive_m": s.arrive_m,
    }
    positive = {"graph.closure_cost": g.closure_cost, "drive.goal_m": d.goal_m}
    positive["stop.home_tol"] = s.home_tol
    for rule, keys, ok in (
        ("at least 1", at_least_1, lambda v: v >= 1),
        ("a probability in [0, 1]", probability, lambda v: 0 <= v <= 1),
        (">= 0", non_negative, lambda v: v >= 0),
        ("positive", positive, lambda v: v > 0),
    ):
        for name, value in keys.items():
            if not ok(value):
                raise ConfigError(f"nav.{name} must be {rule}, got {value}")
    if 0 < s.home_max <= s.home_min:
        raise ConfigError(
            f"nav.stop.home_max ({s.home_max}) must be above nav.stop.home_min ({s.home_min}), "
            "or 0 (no homing)"
        )


def data_folder(checkpoint: Path, cfg: NavConfig) -> Path:
    """``cfg.data``, or the dataset the checkpoint was fit on (its run's config.yaml)."""
    if cfg.data:
        return Path(cfg.data)
    run_config = checkpoint.resolve().parent.parent / "config.yaml"
    if run_config.is_file():
        data = (yaml.safe_load(run_config.read_text()) or {}).get("data")
        if data:
            return Path(data)
    raise DatasetError(
        f"the nav agent needs exploration data: {checkpoint} has no run "
        "config.yaml naming its dataset; pass --set nav.data=DIR"
    )


def node_features(system: VARSystem, checkpoint: Path, cache: Cache, cat: Catalog) -> np.ndarray:
    """(F, D) the unit features the heads read for every frame: the reach stage's pixel
    embeddings, or φ/‖φ‖ on a checkpoint whose reach stage read φ."""
    tag, n = key(Path(checkpoint).read_bytes(), cat.fingerprint), len(cat.action)
    encoder = system.reach_heads.encoder
    frames = functools.cache(lambda: MemoryFrames(cat, cache.folder).array)  # read once, if at all
    ok: Callable = lambda a: a.shape[0] == n and a.dtype == np.float32  # noqa: E731
    if encoder is not None:
        rgb = reads_rgb(system.reach_heads)
        seen = (lambda: stage_frames(cat, cache.folder, "rgb")) if rgb else frames
        return cache.get(cache.path("emb", tag), lambda: embed(encoder, seen()), ok)
    phi = cache.get(cache.path("phi", tag), lambda: encode_frames(system, frames()), ok)
    unit = phi / np.maximum(np.linalg.norm(phi, axis=1, keepdims=True), 1e-12)
    return unit.astype(np.float32)


def graph_closures(
    scorer: HeadScore, u: np.ndarray, cat: Catalog, cache: Cache, cfg: NavConfig
) -> np.ndarray:
    """(C, 2) the loop closures over the frames u (F, D), cached by features, heads, every
    closure setting and the build's code and torch version (its kernels round the scores)."""
    heads = io.BytesIO()
    torch.save(scorer.heads.state_dict(), heads)
    g = cfg.graph
    settings = (cfg.score, cfg.closures, cfg.same_p, g.candidates, g.closure_dist, g.window)
    settings += (g.max_closures, g.closures_per_frame)
    path = cache.path("closures", key(u.tobytes(), heads.getvalue(), repr(settings), build_code()))

    def ok(pairs: np.ndarray) -> bool:
        return pairs.ndim == 2 and pairs.shape[1] == 2 and np.issubdtype(pairs.dtype, np.integer)

    return cache.get(path, lambda: closures(scorer, u, cat.segment, cfg), ok)


def metric_map(cat: Catalog, pairs: np.ndarray, cache: Cache) -> dict[str, np.ndarray]:
    """``posegraph.solve`` on the recorded actions and these (C, 2) closures: ``pose`` (F, 3)
    map poses, ``part`` (F,) connected sets, ``keep`` (C,) the closures kept; cached by the
    closures, the data and the solver's code (about 3 s on 70K frames)."""
    code = b"".join(Path(m.__file__).read_bytes() for m in (posegraph, odometry))
    k = key(np.ascontiguousarray(pairs).tobytes(), cat.fingerprint, code)
    path = cache.path("map", k, ".npz")

    def ok(z: dict[str, np.ndarray]) -> bool:
        return z["pose"].shape == (len(cat.action), 3) and z["keep"].shape == (len(pairs),)

    def solve() -> dict[str, np.ndarray]:
        pose, part, keep = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
        return {"pose": pose, "part": part, "keep": keep}

    return cache.get(path, solve, ok)


def view_embedding(system: VARSystem) -> Callable[[np.ndarray], np.ndarray]:
    """A view ((42, 42) uint8, or (84, 84, 3) for an rgb encoder) -> (D,) its unit features,
    as the frames' (``node_features``)."""
    pixels = system.reach_heads.encoder
    if pixels is not None:
        return lambda view: embed(pixels, view[None])[0]

    def unit_phi(view: np.ndarray) -> np.ndarray:
        phi = system.encode(torch.from_numpy(np.ascontiguousarray(view))[None, None]).float()
        return F.normalize(phi, dim=-1)[0].cpu().numpy()  # (D,)

    return unit_phi


def make_nav_agent(system: VARSystem, checkpoint: Path, cfg: NavConfig) -> NavAgent:
    """The agent for one checkpoint: its heads, its dataset's graph and map (built or cached).
    The build is sealed from ground truth (vaimitate/truth.py): it reads the exploration's
    frames, actions and segments, never its recorded poses."""
    with sealed("nav (its build)"):
        return _make(system, checkpoint, cfg)


def _make(system: VARSystem, checkpoint: Path, cfg: NavConfig) -> NavAgent:
    check_nav_config(cfg)
    heads = getattr(system, "reach_heads", None)
    if heads is None:
        raise FitError(
            f"checkpoint {checkpoint} has no reach heads (fit before the reach stage): run "
            f"`vaimitate fit --stage reach --resume {checkpoint}`"
        )
    folder = data_folder(checkpoint, cfg)
    cat = load_catalog(folder)
    if system.data_fingerprint and cat.fingerprint != system.data_fingerprint:
        raise DatasetError(f"{folder} is not the dataset checkpoint {checkpoint} was fit on")
    cache = Cache(folder)
    u = node_features(system, checkpoint, cache, cat)
    scorer = SCORES[cfg.score](system, heads)
    pairs = graph_closures(scorer, u, cat, cache, cfg)
    m = metric_map(cat, pairs, cache)
    if cfg.graph.map_check:
        # the closures the map rejects are mostly wrong: plan without them (the map's last
        # solve used the kept closures alone, so it is the same map either way)
        pairs = pairs[posegraph.checked(cat.segment, pairs, m["keep"])]
    memory = TopoMemory.build(u, cat.action, cat.segment, pairs, cfg.graph.closure_cost, folder)
    rgb = reads_rgb(heads)
    tag = "(rgb)" if rgb else "(pixels)" if heads.encoder is not None else ""
    return NavAgent(
        f"{method_name(system)}+nav{tag}",
        view_embedding(system),
        scorer,
        memory,
        cfg,
        env_steps(system.env),
        (m["pose"], m["part"]),
        rgb,
    )
