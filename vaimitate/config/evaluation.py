"""`evaluate`'s configs: the trials and the `nav` agent (re-exported by ``vaimitate.config``)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class NavConfig:
    """The `nav` agent (navigate/nav_agent.py, navigate/graph.py; issue 9). Tuned on dev.yaml."""

    data: str = ""
    """exploration dataset it plans on ("" = the one the checkpoint was fit on)"""
    score: str = "head"
    """what scores pairs of views: head (the checkpoint's reachability head) or feature (unit
    feature distance against the stop threshold: the ablation without the head)"""
    closures: str = "verified"
    """loop closures: verified (scored, checked over aligned neighbours) or mutual (mutual
    nearest neighbours in feature space alone: the ablation)"""
    execute: str = "map"
    """map, the default since round 18 (down the lattice of the exploration's free cells on the
    metric map, from the views' fixes; macro where it cannot say; navigate/map_agent.py). Its
    registered test, every tuning trial but dev seed 0 (460), paired with round 16's default:
    374 -> 398 successes (49 saved, 25 spoiled), mean steps of successes 61.7 -> 48.5
    (docs/nav-study.md). macro (the plan's recorded actions in chunks up to `replay` forward
    moves, turns that cancel removed, re-localising between chunks only;
    navigate/macro_agent.py), the default before it; replay (the
    plan's recorded actions, `replay` at a time, re-localising at every view), closed (the
    local controller toward a waypoint, every view) or edge (the located node's next recorded
    action, every view). Chosen on dev.yaml (50 trials, seed 0): macro 15/50, replay 6/50
    (README, the nav results)"""
    controller: str = "head"
    """the local controller: head (the reach stage's, toward the path's nodes up to the
    waypoint) or inverse (the checkpoint's inverse model toward the next node)"""
    candidates: int = 5
    """closure candidates are mutual k nearest neighbours in feature space ..."""
    closure_dist: float = 0.5
    """... closer than this unit distance"""
    min_gap: int = 10
    """frames of one segment closer than this in time are never closure candidates"""
    window: int = 2
    """closure check: the median over aligned frames -window..window around both"""
    closure_p: float = 0.5
    """a closure needs P(reachable) of its aligned pairs (median) and P(same place) of the
    pair itself at least this"""
    max_closures: int = 50000
    """keep at most the best this many closures. On dev (pixel encoder, seed 0, 50 trials)
    25,000, 50,000, 75,000 and 100,000 got 25, 37, 33 and 31 successes at precision 0.995,
    0.990, 0.984 and 0.978: fewer closures cut the room apart, more join look-alikes. Round
    15, with ``map_check``: 75,000 keep precision 0.9926-0.9935, and went 280 -> 285 of 345 on
    dev + dev2 (seeds 0-2; its registered bar, met exactly) but 129 -> 126 of 165 on dev3, the
    re-test registered after it; so 50,000 stays (docs/nav-study.md)"""
    closures_per_frame: int = 3
    """at most this many closures at one frame, best first, before the cap (0: no limit).
    The best-scored closures crowd into distinctive places; spread, the same 50,000 join
    more of the room. On dev (pixel encoder, 50 trials a seed) 3 got 43, 34, 34 successes
    for seeds 0, 1, 2 against 37, 36, 29 with no limit (seed 0: 2 got 38, 5 got 37)"""
    map_check: bool = True
    """drop from the planner's graph the loop closures the metric map rejects (posegraph.py:
    left more than 0.5 m or 45° apart by its robust solution; closures within one segment,
    which the map cannot test, stay; false: plan on all of them, as before round 15). Of the
    50,000 closures it drops 404-654 a seed, 82-83 % of them wrong: precision 0.982-0.989 ->
    0.992-0.995 (scripts/probes/map_closures.py). Round 15's registered test: dev + dev2,
    seeds 0-2, 268 -> 280 of 345 (19 saved, 7 spoiled); on the reported files afterwards
    206 -> 216 of 300 (docs/nav-study.md)"""
    closure_cost: float = 20.0
    """path cost of a loop closure (an action costs 1): at 2, 9 of 10 dev trials followed a
    wrong closure (about 7 % of them are wrong)"""
    goal_nodes: int = 5
    """the goal is attached to up to this many nodes (1 = the single best frame: the ablation)"""
    goal_vote: float = 0.0
    """> 0: the goal's nodes are one place, the one its best ``goal_vote_k`` candidates agree on
    within this path cost of each other (navigate/goal.py); 0: the best ``goal_nodes``"""
    goal_vote_k: int = 10
    """candidates that vote when ``goal_vote`` > 0"""
    goal_place_m: float = 0.0
    """the goal's place on the metric map (the drive's goal, homing, arrival, the veto): 0, the
    median position of all its nodes; > 0, of those the map puts within this many metres of
    the best one (round 20: look-alike nodes 0.5-0.8 m beside the goal pull the median off;
    it failed its test on the tuning files, docs/nav-study.md)"""
    goal_place: str = "median"
    """... and how those nodes' positions give it: median, or centre (the centre of the box
    around them: round 21's hedge between look-alike places, docs/nav-study.md)"""
    goal_candidates: int = 64
    """nearest frames in feature space that are scored as goal nodes"""
    localise: int = 32
    """nearest frames scored when the agent re-localises globally"""
    track: int = 12
    """nodes of the current path (and the current node) tried first when re-localising"""
    local_margin: float = 0.2
    """the location stays on the path unless a node elsewhere has P(same place) this much
    higher"""
    waypoint: int = 6
    """the waypoint is the farthest of the path's next this many nodes ..."""
    waypoint_p: float = 0.6
    """... that the head marks reachable with at least this P"""
    stop_p: float = 0.4
    """stop when the head's score of the view and the goal is at least this ..."""
    stop_score: str = "near"
    """... the score the stop reads: near (P(same place), gap <= reach.near actions) or reach
    (P(reachable), gap <= reach.reach actions: the success region is 0.5 m, 5 moves)"""
    stop_against: str = "goal"
    """... scored against: goal (the goal view) or nodes (the best of the goal view and the
    frames it is attached to, which were recorded around it)"""
    stop_where: str = "view"
    """... and where the agent must be: node (its located node at most ``stop_hops`` from a
    goal node) or view (any frame the head takes for the view's place that close)"""
    stop_steps: int = 1
    """... on this many consecutive views ..."""
    stop_hops: float = 10.0
    """... and the located node is at most this path cost from a goal node"""
    stop_nodes: int = 0
    """... one of the best this many goal nodes (0: any of the ``goal_nodes``; plans still go
    to all of them). Round 7: with a single goal node the dev runs stopped early 10 times
    against 26; with the stop alone near the best node (1) they passed the goal 27 times
    against 5, and got 93/150 against 111 (docs/nav-study.md)"""
    stop_offset_m: float = 0.0
    """... and (> 0) the goal node's offset from the located node, composed from the recorded
    motions along the plan to it (a loop closure moves nothing), is at most this many metres
    (0: no such test; navigate/memory.py ``TopoMemory.offset``)"""
    map_home_max: float = 1.0
    """where the stop fires, home on the exploration's metric map (navigate/map_home.py) when
    it puts the goal closer than this many metres (0: stop at once, as before round 8) ...
    Chosen in round 8: dev 111 -> 119 of 150 (in-sample), then dev2 101 -> 112 of 156
    (pre-registered, out of sample; scripts/probes/map_home.py, docs/nav-study.md)"""
    map_home_min: float = 0.35
    """... and farther than this (nearer, the robot is probably inside the region already) ..."""
    map_home_tol: float = 0.05
    """... driving to within this of the goal's map position (under half a forward step: to
    the nearest point the steps reach), then turning to its heading. Round 22: 0.2 before; at
    0.2 the robot ended short of the goal's place, and 0.05 with ``arrive_tol`` 0.05 passed its
    registered test on the 660 tuning trials, 578 -> 585 (13 saved, 6 spoiled; +10 on
    dev-walls, -3 on dev + dev2 + dev3; docs/nav-study.md)"""
    map_home_turn: bool = False
    """... and, nearer than ``map_home_min``, turn to the goal's heading before stopping"""
    map_veto_m: float = 1.0
    """> 0: where the stop rule passes but the map puts the view's best node (P(same place) at
    least ``arrive_p``, on the goal's part of the map) farther than this many metres from the
    goal's place, the agent does not stop: the view is a look-alike, and it drives on (round
    16; the map's verdict on a stop, as ``map_check`` is its verdict on a closure). 0: off, as
    before. One value registered (``map_home_max``), dev + dev2 + dev3, seeds 0-2: 409 -> 415
    of 510, 6 saved and 0 spoiled (docs/nav-study.md)"""
    arrive_m: float = 0.5
    """> 0: also home where the stop has not fired, once the view's best node is within this
    many metres of the goal's place on the metric map (navigate/map_home.py ``plan_home``;
    round 9). 0: off, as round 8. Chosen on dev's exact probe (seeds 0-1: 78 -> 85 of 100,
    in-sample), then dev2 76 -> 83 of 104 (registered, out of sample; 9 saved, 2 spoiled;
    scripts/probes/map_arrive.py, docs/nav-study.md) ..."""
    arrive_p: float = 0.5
    """... when the head's P(same place) of the view and that node is at least this ..."""
    arrive_goal_p: float = 0.1
    """... and its P(same place) of the view and the goal view at least this"""
    arrive_stuck: int = 0
    """> 0: after this many views in a row without a forward move that went through (turns,
    blocked moves), arrival no longer asks for ``arrive_goal_p``: the map alone may say the goal
    is here (round 23: the robot turned left and right at the goal's place until the trial
    ended, its views 25-40 degrees off the goal's heading scoring P(same) under 0.1). 0: off,
    the default: 24 was registered and failed on the 660 tuning trials, 593 -> 593 with 2 saved
    and 2 spoiled (spins 0.5-1.3 m from the goal then ended there; docs/nav-study.md)"""
    arrive_goal_k: int = 0
    """> 0: arrival takes the goal's place from its best this many nodes (their median
    position), both where it fires and where it homes; 0: all the goal's nodes, as round 9"""
    arrive_tol: float = 0.05
    """arrival's homing drives to within this of the goal's place (``map_home_tol`` is the
    stop's; 0.05 since round 22, 0.2 as round 9 before)"""
    arrive_confirm: int = 0
    """> 0: arrival also asks for a confirming fix among the last this many views: one whose
    best node (P >= ``arrive_p``, the same part of the map), carried forward by the agent's own
    moves since (its dead reckoning), lands within ``arrive_confirm_m`` of the view's best node
    on the map (round 10; navigate/stopping.py, scripts/probes/map_confirm.py). 0: off ..."""
    arrive_confirm_m: float = 0.3
    """... the confirming fix's tolerance in metres"""
    arrive_fuse: bool = False
    """with ``arrive_confirm``: home from the mean pose of the view's best node and its
    confirming fixes, carried forward (round 11), not from the node alone (no effect without
    ``arrive_confirm``: there are no fixes)"""
    drive_p: float = 0.5
    """execute=map (navigate/map_drive.py; round 18): a view whose best node has P(same place)
    at least this is a fix of the robot's map pose ..."""
    drive_window: int = 20
    """... and the fixes of the last this many views, carried forward by dead reckoning, vote"""
    drive_free_m: float = 0.1
    """... the free space is the cells within this of a frame's map position ..."""
    drive_home: bool = True
    """... homing, where the stop fires and on arrival, starts from the drive's map pose (and
    its distance tests use it), not from the view's best node (round 19; false: the node's, as
    round 18). Registered test, all 510 tuning trials against round 18's default: 446 -> 454
    (13 saved, 5 spoiled; docs/nav-study.md) ..."""
    drive_yield: int = 10
    """... after a bump the graph's plan (macro) acts for this many views (0: never) ..."""
    drive_clear_m: float = 0.15
    """... a step nearer than this to its edge costs up to one action more (0: no margin) ...
    """
    drive_goal_m: float = 0.1
    """... the drive heads for the free cells within this of the goal's place ..."""
    drive_goal_deg: float = 30.0
    """... facing within this of its heading (the best goal node's)"""
    replay: int = 5
    """execute=replay: recorded actions replayed before localising again; execute=macro:
    forward moves in a chunk"""
    home: float = 0.0
    """execute=macro: within this path cost of a goal node, act with the local controller
    toward the goal view and its nodes, view by view (0: never)"""
    localiser: str = "track"
    """track (one node per view: along the committed plan, else globally) or filter (a belief
    over the nodes carried by the actions, actions by the believed nodes' vote;
    navigate/filter_agent.py)"""
    filter_spread: float = 0.3
    """localiser=filter: share of a node's belief moved to its loop closures before a move"""
    filter_stay: float = 0.2
    """... share it keeps when the graph has no edge from it for the action taken"""
    filter_floor: float = 0.02
    """... the view's likelihood at a node away from its nearest (P(same place) is added
    there)"""
    filter_reseed: float = 0.05
    """... share of the belief taken from the view alone at every step (recovery)"""
    filter_top: int = 64
    """... the view's nearest nodes scored by the head"""
    vote: int = 32
    """... the most believed nodes that vote for the next action"""


@dataclass(frozen=True)
class EvalConfig:
    episodes: str = "default"
    """episodes file: a name under configs/evaluate/episodes/ or a path to a YAML file"""
    trials: int = 5
    """trials per spawn point"""
    max_steps: int = 150
    """a trial that has not stopped after this many actions fails"""
    success_m: float = 0.5
    """a stop within this distance of the goal position ..."""
    success_deg: float = 45.0
    """... and this heading error succeeds"""
    min_path: int = 20
    """fewest actions from an episode's start into its goal region (episode check)"""
    max_path: int = 40
    """most actions from an episode's start into its goal region (episode check)"""
    min_landmark_pixels: int = 150
    """a landmark counts as visible in a view from this many pixels (overlap check)"""
    overlap: str = "forbid"
    """episode check: forbid a landmark in both the start and the goal view, or allow it"""
    jitter_m: float = 0.05
    """standard deviation of the start position jitter of a trial"""
    jitter_deg: float = 5.0
    """half-width of the uniform start heading jitter of a trial"""
    policy: str = "sample"
    """sample actions from the policy's softmax, or take the greedy argmax"""
    lstm_reset: int = 0
    """policy agents: a fresh LSTM state every this many steps (0 = never; training windows
    start from a zero state every `window` steps)"""
    after_bump: str = "keep"
    """policy agents after a blocked move: keep, forget-prev (previous action = none) or reset
    (also a fresh LSTM state)"""
    stop_threshold: float | None = None
    """stop threshold for every agent (a unit distance in (0, 2]); None keeps each checkpoint's
    calibrated one (for threshold sweeps: ``--set stop_threshold=0.7``)"""
    motion: str = ""
    """the test world's motion: "" (the checkpoint's: kinematic, each move exact) or one of
    ``sim.robot.MOTIONS``; ``dynamic`` drives the wheels at 240 Hz, so a forward step comes out
    about 2.7 % long and a 15-degree turn 13.7 (std 1.0) while the exploration's data and the
    agents' dead reckoning assume the nominal moves (a robustness test: unmodelled motion
    error)"""
    seed: int = 0
    """base seed; trial k of episode e uses (seed, e, k)"""
    nav: NavConfig = field(default_factory=NavConfig)
    """the `nav` agent"""
