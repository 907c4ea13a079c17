"""The `nav` agent's settings, one group per stage of its loop (navigate/nav/agent.py).

Every field says what it does and its unit. Why a default is what it is, and what the other
values scored, is in docs/nav-study.md; the variants that lost are deleted, not kept here.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class GraphConfig:
    """Build: loop closures, the metric map's check of them, the planner's graph."""

    candidates: int = 5
    """closure candidates are mutual k nearest neighbours in feature space, this k ..."""
    closure_dist: float = 0.5
    """... closer than this unit feature distance"""
    window: int = 2
    """the aligned-neighbour check (closures and goal nodes): the median score over the frames
    -window..window around a frame, inside its segment (frames)"""
    max_closures: int = 50000
    """keep at most the best this many closures"""
    closures_per_frame: int = 3
    """at most this many closures at one frame, best first (0: no limit)"""
    closure_cost: float = 20.0
    """path cost of a loop closure (a recorded action costs 1)"""
    map_check: bool = True
    """drop from the graph the closures the metric map leaves over 0.5 m or 45 degrees apart
    (false: plan on every closure; the ablation)"""


@dataclass(frozen=True)
class GoalConfig:
    """Goal: the frames the goal view is attached to, and so its place on the map."""

    nodes: int = 5
    """attach the goal to up to this many frames, best first (1: the best frame alone)"""


@dataclass(frozen=True)
class LocaliseConfig:
    """Localise: the view's node on the graph along the committed plan."""

    nearest: int = 32
    """frames nearest the view in feature space that the head scores"""
    track: int = 12
    """nodes of the committed plan (from the expected one on) tried first"""
    margin: float = 0.2
    """stay on the plan unless a node elsewhere scores P(same place) this much higher"""


@dataclass(frozen=True)
class DriveConfig:
    """Act: the lattice drive on the metric map, and the graph's plan where it cannot say."""

    chunk: int = 5
    """the graph's plan runs in chunks of its recorded actions up to this many forward moves
    (execute=macro; execute=replay replays this many actions) before localising again"""
    window: int = 20
    """the map pose is the vote of the fixes of the last this many views (views)"""
    yield_views: int = 10
    """after a bump while driving, the graph's plan acts for this many views (0: never)"""
    goal_m: float = 0.1
    """the drive heads for the free cells within this of the goal's place (m) ..."""
    goal_deg: float = 30.0
    """... facing within this of the goal's heading (degrees)"""


@dataclass(frozen=True)
class StopConfig:
    """Stop: the head's stop rule, the map's veto, arrival and homing."""

    p: float = 0.4
    """the stop rule fires when the head's P(same place) of the view and the goal view is at
    least this ..."""
    views: int = 1
    """... on this many consecutive views ..."""
    hops: float = 10.0
    """... and a frame the head takes for the view's place is within this path cost of a goal
    node"""
    veto_m: float = 1.0
    """do not stop where the map puts the view's place farther than this from the goal's (m;
    0: no veto)"""
    home_max: float = 1.0
    """where the stop fires, first drive on the map to the goal's place when it is nearer
    than this (m; 0: stop at once) ..."""
    home_min: float = 0.35
    """... and farther than this (m)"""
    home_tol: float = 0.05
    """homing (after the stop or on arrival) drives to within this of the goal's place (m)"""
    arrive_m: float = 0.5
    """home and stop where the map puts the view's place within this of the goal's, though the
    stop rule has not fired (m; 0: off) ..."""
    arrive_goal_p: float = 0.1
    """... and the head's P(same place) of the view and the goal view is at least this"""


@dataclass(frozen=True)
class NavConfig:
    """The `nav` agent (navigate/nav/): a graph of the exploration, a metric map, one loop."""

    data: str = ""
    """exploration dataset it plans on ("" = the one the checkpoint was fit on)"""
    score: str = "head"
    """what scores a pair of views: head (the reach stage's head) or feature (unit feature
    distance against the checkpoint's stop threshold; the ablation)"""
    closures: str = "verified"
    """loop closures: verified (scored by the head, checked over aligned neighbours) or mutual
    (the mutual nearest neighbours alone; the ablation)"""
    execute: str = "map"
    """how the agent acts: map (the lattice drive on the metric map, the graph's plan where
    the map cannot say), macro (the graph's plan alone, in chunks) or replay (the plan's
    recorded actions, a few at a time, localising at every view)"""
    same_p: float = 0.5
    """P(same place) at which the head's match of two views is trusted: a closure, a fix of the
    map pose, a frame near the goal, a bumped frame's edges"""
    graph: GraphConfig = field(default_factory=GraphConfig)
    """build: closures, map check, graph"""
    goal: GoalConfig = field(default_factory=GoalConfig)
    """the goal's nodes"""
    localise: LocaliseConfig = field(default_factory=LocaliseConfig)
    """the view's node"""
    drive: DriveConfig = field(default_factory=DriveConfig)
    """acting"""
    stop: StopConfig = field(default_factory=StopConfig)
    """stopping and homing"""
