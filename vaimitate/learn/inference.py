"""What an agent asks of a fitted system: φ of a view, the stop test and the policy's action.

``Inference`` is a mixin of ``VARSystem`` (learn/system.py), kept apart from the training step so
each reads on its own; it uses the system's ``state_model``, ``inverse``, ``policy``, ``cfg`` and
``stop_threshold`` buffer and nothing of Lightning but ``device``.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from vaimitate.config import FitConfig
from vaimitate.learn.threshold import unit_distance
from vaimitate.models import LSTMState, frames_to_float


class Inference:
    """encode, goal_distance, at_goal, policy_step and act (see each docstring)."""

    cfg: FitConfig
    state_model: nn.Module
    inverse: nn.Module
    policy: nn.Module | None
    stop_threshold: Tensor
    device: torch.device

    def _trunk(self, frames: Tensor) -> Tensor:
        """frames: (N, 1, 42, 42) uint8 -> the state model's trunk (pixels become floats here)."""
        return self.state_model.trunk(frames_to_float(frames))

    @torch.no_grad()
    def encode(self, obs: Tensor) -> Tensor:
        """obs: (B, 1, 42, 42) uint8 -> φ (B, D)."""
        return self.state_model.phi(self._trunk(obs.to(self.device)))

    def goal_distance(self, phi: Tensor, phi_goal: Tensor) -> Tensor:
        """phi, phi_goal: (B, D) -> (B,) the unit-feature distance the threshold applies to."""
        return unit_distance(phi, phi_goal)

    def at_goal(self, phi: Tensor, phi_goal: Tensor) -> Tensor:
        """phi, phi_goal: (B, D) -> (B,) bool: stop here. Needs a calibrated threshold."""
        if not torch.isfinite(self.stop_threshold):
            raise RuntimeError("stop_threshold is not calibrated: run a validation epoch first")
        return self.goal_distance(phi, phi_goal) < self.stop_threshold

    @torch.no_grad()
    def policy_step(
        self, phi: Tensor, phi_goal: Tensor, prev_action: Tensor, state: LSTMState | None = None
    ) -> tuple[Tensor, LSTMState | None]:
        """phi, phi_goal: (B, D), prev_action: (B,) int64 (-1 = none) -> (logits (B, 4), state).

        The Inverse baseline has no policy: its logits are g(φ, φ_goal), the action that the
        inverse model thinks leads toward the goal, and the state stays None.
        """
        if self.policy is None:
            return self.inverse(phi, phi_goal), state
        if self.cfg.prev_action == "none":  # trained without it: feed what it was trained on
            prev_action = torch.full_like(prev_action, -1)
        return self.policy.step(phi, phi_goal, prev_action, state)

    @torch.no_grad()
    def act(
        self,
        phi: Tensor,
        phi_goal: Tensor,
        prev_action: Tensor,
        state: LSTMState | None = None,
        greedy: bool = False,
        generator: torch.Generator | None = None,
    ) -> tuple[Tensor, LSTMState | None]:
        """One action per trial: (B,) int64, argmax if ``greedy`` else sampled; and the state."""
        logits, state = self.policy_step(phi, phi_goal, prev_action, state)
        if greedy:
            return logits.argmax(-1), state
        probs = logits.float().softmax(-1)
        return torch.multinomial(probs, 1, generator=generator)[:, 0], state
