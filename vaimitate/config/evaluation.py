"""`evaluate`'s configs: the trials and the `nav` agent (re-exported by ``vaimitate.config``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from vaimitate.config.nav import NavConfig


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
