"""Building the `nav` agent from a checkpoint: its settings checked, its nodes' features
(cached beside the data), its graph, and the agent class its settings name.

``make_nav_agent`` is the one way in (``vaimitate evaluate --agent nav``); the classes are
NavAgent (nav_agent.py: tracking, execute replay | closed | edge), MacroNavAgent
(macro_agent.py: execute=macro) and FilterNavAgent (filter_agent.py: localiser=filter).
"""

from __future__ import annotations

import functools
import hashlib
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from vaimitate.config import ConfigError, NavConfig
from vaimitate.data.frames import Catalog, MemoryFrames, load_catalog
from vaimitate.data.validate import DatasetError
from vaimitate.learn import odometry
from vaimitate.learn.checkpoint import FitError
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach import encode_frames
from vaimitate.learn.reach_stage import embed, reads_rgb, stage_frames
from vaimitate.learn.system import VARSystem
from vaimitate.navigate import posegraph
from vaimitate.navigate.filter_agent import FilterNavAgent
from vaimitate.navigate.graph import graph_closures, graph_on
from vaimitate.navigate.macro_agent import MacroNavAgent
from vaimitate.navigate.map_agent import MapNavAgent
from vaimitate.navigate.map_home import PLACE_RULES
from vaimitate.navigate.memory import save_atomic, touch
from vaimitate.navigate.nav_agent import NavAgent
from vaimitate.navigate.scores import SCORES
from vaimitate.navigate.stopping import STOP_SCORES

EXECUTE = ("closed", "edge", "replay", "macro", "map")
LOCALISERS = ("track", "filter")
STOP_AGAINST = ("goal", "nodes")
STOP_WHERE = ("node", "view")
CLOSURES = ("verified", "mutual")
CONTROLLERS = ("head", "inverse")


def check_nav_config(cfg: NavConfig) -> None:
    """A ConfigError for a setting the agent cannot work with."""
    for key, valid in (
        ("score", tuple(SCORES)),
        ("closures", CLOSURES),
        ("execute", EXECUTE),
        ("controller", CONTROLLERS),
        ("localiser", LOCALISERS),
        ("stop_score", STOP_SCORES),
        ("stop_against", STOP_AGAINST),
        ("stop_where", STOP_WHERE),
    ):
        if getattr(cfg, key) not in valid:
            raise ConfigError(
                f"unknown nav.{key} '{getattr(cfg, key)}' (valid: {', '.join(valid)})"
            )
    for key in (
        "candidates",
        "goal_nodes",
        "goal_candidates",
        "localise",
        "track",
        "waypoint",
        "stop_steps",
        "replay",
        "max_closures",
        "filter_top",
        "vote",
        "goal_vote_k",
        "drive_window",
    ):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"nav.{key} must be at least 1, got {getattr(cfg, key)}")
    for key in (
        "closure_p",
        "local_margin",
        "waypoint_p",
        "stop_p",
        "filter_spread",
        "filter_stay",
        "filter_floor",
        "filter_reseed",
        "arrive_p",
        "arrive_goal_p",
        "drive_p",
    ):
        if not 0 <= getattr(cfg, key) <= 1:
            raise ConfigError(f"nav.{key} must be a probability in [0, 1], got {getattr(cfg, key)}")
    nonneg = (
        "window",
        "min_gap",
        "stop_hops",
        "home",
        "closures_per_frame",
        "stop_nodes",
        "goal_vote",
        "goal_place_m",
        "stop_offset_m",
        "map_home_max",
        "map_home_min",
        "map_home_tol",
        "arrive_m",
        "map_veto_m",
        "arrive_confirm",
        "arrive_confirm_m",
        "arrive_goal_k",
        "arrive_stuck",
        "drive_goal_deg",
        "drive_clear_m",
        "drive_yield",
    )
    # `not v >= 0` also catches NaN, which `v < 0` lets through as a silent 'off'
    bad = [k for k in nonneg if not getattr(cfg, k) >= 0]
    if bad:
        raise ConfigError(f"nav.{bad[0]} must be >= 0, got {getattr(cfg, bad[0])}")
    if cfg.goal_place not in PLACE_RULES:
        raise ConfigError(
            f"unknown nav.goal_place '{cfg.goal_place}' (valid: {', '.join(PLACE_RULES)})"
        )
    if not cfg.closure_cost > 0:
        raise ConfigError(f"nav.closure_cost must be positive, got {cfg.closure_cost}")
    for key in ("drive_free_m", "drive_goal_m"):
        if not getattr(cfg, key) > 0:
            raise ConfigError(f"nav.{key} must be positive (metres), got {getattr(cfg, key)}")
    if cfg.arrive_tol <= 0:
        raise ConfigError(f"nav.arrive_tol must be positive (metres), got {cfg.arrive_tol}")
    if 0 < cfg.map_home_max <= cfg.map_home_min:
        raise ConfigError(
            f"nav.map_home_max ({cfg.map_home_max}) must be above nav.map_home_min "
            f"({cfg.map_home_min}), or 0 (no homing)"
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


def _cached(cache: Path, rows: int, compute: Callable[[], np.ndarray]) -> np.ndarray:
    """A (rows, D) float32 array from ``cache``, or computed and saved there atomically."""
    try:
        out = np.load(cache)
        if out.shape[0] == rows and out.dtype == np.float32:
            touch(cache)
            return out
    except (OSError, ValueError, EOFError):
        pass
    out = compute()
    save_atomic(cache, out)
    return out


def node_features(
    system: VARSystem, checkpoint: Path, folder: Path, cat: Catalog, need_phi: bool = False
) -> tuple[np.ndarray | None, np.ndarray]:
    """(F, D) φ of every frame (None unless ``need_phi`` or the heads read φ) and (F, D) the
    unit features the heads read (φ/‖φ‖, or the reach stage's pixel embeddings), cached beside
    the shards by checkpoint and data (the inverse controller reads φ, everything else the unit
    features)."""
    key = hashlib.sha256(Path(checkpoint).read_bytes())
    key.update(cat.fingerprint.encode())
    cache, n, tag = folder / ".cache", len(cat.action), key.hexdigest()[:16]
    encoder = system.reach_heads.encoder
    rgb = reads_rgb(system.reach_heads)
    frames = functools.cache(lambda: MemoryFrames(cat, cache).array)  # read once, if at all
    seen = functools.cache(lambda: stage_frames(cat, cache, "rgb") if rgb else frames())
    phi = None
    if need_phi or encoder is None:
        phi = _cached(cache / f"nav-phi-{tag}.npy", n, lambda: encode_frames(system, frames()))
    if encoder is not None:
        return phi, _cached(cache / f"nav-emb-{tag}.npy", n, lambda: embed(encoder, seen()))
    unit = phi / np.maximum(np.linalg.norm(phi, axis=1, keepdims=True), 1e-12)
    return phi, unit.astype(np.float32)


def metric_map(
    cat: Catalog, pairs: np.ndarray, folder: Path
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``posegraph.solve`` on ``cat``'s recorded actions and these (E, 2) closures: (F, 3) map
    poses, (F,) connected sets, (E,) bool closures kept. Cached in ``folder/.cache`` by the
    closures, the data and the solver's code: the solve takes about 3 s on 70K frames, and
    every agent built on the same graph solves the same map."""
    key = hashlib.sha256(np.ascontiguousarray(pairs).tobytes())
    key.update(cat.fingerprint.encode())
    for module in (posegraph, odometry):
        key.update(Path(module.__file__).read_bytes())
    cache = folder / ".cache" / f"nav-map-{key.hexdigest()[:16]}.npz"
    try:
        with np.load(cache) as z:
            pose, part, keep = z["pose"], z["part"], z["keep"]
        if pose.shape == (len(cat.action), 3) and keep.shape == (len(pairs),):
            touch(cache)
            return pose, part, keep
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):  # solve again
        pass
    pose, part, keep = posegraph.solve(catalog_odometry(cat), cat.segment, pairs)
    save_atomic(cache, {"pose": pose, "part": part, "keep": keep})
    return pose, part, keep


def make_nav_agent(system: VARSystem, checkpoint: Path, cfg: NavConfig) -> NavAgent:
    """The agent for one checkpoint: its heads, its dataset's graph (built or cached)."""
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
    phi, u = node_features(system, checkpoint, folder, cat, cfg.controller == "inverse")
    scorer = SCORES[cfg.score](system, heads)
    pairs = graph_closures(scorer, u, cat, folder, cfg)
    reads_map = (
        cfg.map_home_max > 0 or cfg.arrive_m > 0 or cfg.map_veto_m > 0 or cfg.execute == "map"
    )
    if reads_map or cfg.map_check:  # the metric map, from the recorded actions and the closures
        pose, part, keep = metric_map(cat, pairs, folder)
        if cfg.map_check:
            # the closures the map rejects are mostly wrong: plan without them (the map's
            # last solve used the kept closures alone, so it is the same map either way)
            pairs = pairs[posegraph.checked(cat.segment, pairs, keep)]
    graph = graph_on(u, cat, pairs, folder, cfg)
    if cfg.localiser == "filter":
        agent = FilterNavAgent(system, scorer, graph, cfg, phi)
    else:
        kinds = {"macro": MacroNavAgent, "map": MapNavAgent}
        kind = kinds.get(cfg.execute, NavAgent)
        agent = kind(system, scorer, graph, cfg, phi)
    if reads_map:  # homing, arrival and the veto read it
        agent.map_pose, agent.map_part = pose, part
    return agent
