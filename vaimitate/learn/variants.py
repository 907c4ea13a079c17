"""The named model variants (``FitConfig.model``) and the checks of a fit config's named
choices, each a one-line ValueError that names the valid values (cli turns it into exit 2)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from torch import nn

from vaimitate.config import FitConfig
from vaimitate.data.lanes import POLICY_STATES
from vaimitate.learn import losses
from vaimitate.learn.homing import POLICY_TARGETS
from vaimitate.learn.objective import FORWARD_LOSSES
from vaimitate.learn.threshold import PAIR_LABELS, STOP_RULES
from vaimitate.models import (
    FUSIONS,
    POLICIES,
    ConventionalEncoder,
    ConventionalForward,
    ViewActionNet,
)


class Variant(NamedTuple):
    build: Callable[[FitConfig], nn.Module]
    """the state model: its trunk, φ and (if any) forward predictions"""
    has_policy: bool
    """learns a forward model and the policy (forward, consistency and action terms)"""


MODELS: dict[str, Variant] = {
    "ours": Variant(lambda cfg: ViewActionNet(cfg.fusion, cfg.dim), True),
    "zsi": Variant(lambda cfg: ConventionalForward(cfg.dim), True),
    "inverse": Variant(lambda cfg: ConventionalEncoder(cfg.dim), False),
}


PREV_ACTION = {"keep", "dropout", "none"}
"""the policy's previous-action input (FitConfig.prev_action)"""


def _check_key(what: str, key: str, valid: dict[str, Any] | set[str]) -> None:
    if key not in valid:
        raise ValueError(f"unknown {what} '{key}' (valid: {', '.join(sorted(valid))})")


def check_fit_config(cfg: FitConfig) -> None:
    """Raise a one-line ValueError for the first unknown or inconsistent named choice."""
    _check_key("model", cfg.model, MODELS)
    _check_key("fusion", cfg.fusion, FUSIONS)
    _check_key("loss", cfg.loss, FORWARD_LOSSES)
    _check_key("stop rule", cfg.stop_rule, STOP_RULES)
    _check_key("stop pairs", cfg.stop_pairs, PAIR_LABELS)
    _check_key("prev_action", cfg.prev_action, PREV_ACTION)
    _check_key("policy_net", cfg.policy_net, POLICIES)
    _check_key("consistency_units", cfg.consistency_units, losses.DISTANCE_UNITS)
    _check_key("policy_state", cfg.policy_state, set(POLICY_STATES))
    if cfg.policy_state == "carry" and cfg.policy_net != "lstm":
        raise ValueError("policy_state=carry needs policy_net=lstm (the mlp has no state)")
    _check_key("policy_target", cfg.policy_target, set(POLICY_TARGETS))
    if cfg.policy_target == "odometry" and cfg.goal_horizon:
        raise ValueError(
            "policy_target=odometry needs goal_horizon=0 (the window's actions reach s_T only)"
        )
    if not 0.0 <= cfg.next_goal_weight < float("inf"):  # also rejects NaN
        raise ValueError(f"next_goal_weight must be >= 0 and finite, got {cfg.next_goal_weight}")
    if not 0.0 <= cfg.horizon_power < float("inf"):
        raise ValueError(f"horizon_power must be >= 0 and finite, got {cfg.horizon_power}")
    if cfg.horizon_power and cfg.goal_horizon:
        raise ValueError("horizon_power needs goal_horizon=0 (the window's last frame as goal)")
    if not 0.0 <= cfg.prev_dropout <= 1.0:
        raise ValueError(f"prev_dropout must be in [0, 1], got {cfg.prev_dropout}")
