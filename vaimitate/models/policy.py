"""The goal-conditioned policy π(s_t, s_goal) (Fig. 1a, §III-D; ZSI's skill policy).

Two networks, named in ``POLICIES`` (FitConfig.policy_net): ``lstm``, the paper's, and ``mlp``, a
memoryless one (not in the paper). An LSTM fed consecutive views can read a_{t−1} off them (the
inverse model's job), so it can copy the previous action even when that input is withheld; a
memoryless policy sees one view and the goal and cannot.

An LSTM with D units reads [φ(s_t), φ(goal), one-hot(a_{t-1})] and an FC maps its output to four
action logits. It is fed the previous action, never the current one (that would leak the label);
where there is no previous action (-1, a segment's first frame) the one-hot is all zeros. The LSTM
state is carried across a training window and across a whole evaluation trial.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from vaimitate.models.state_net import N_ACTIONS

LSTMState = tuple[Tensor, Tensor]
"""(h, c), each (1, B, D)."""


def prev_action_one_hot(prev_action: Tensor) -> Tensor:
    """prev_action: (...) int64 with -1 = none -> (..., 4) float, zeros where there is none."""
    known = prev_action >= 0
    codes = F.one_hot(prev_action.clamp(min=0), N_ACTIONS).float()
    return codes * known[..., None]


def carried_state(last: LSTMState | None, cont: Tensor | None) -> LSTMState | None:
    """policy_state=carry (data/lanes.py): the last batch's final state ``last``, zeroed in the
    lanes whose window starts a segment (``cont`` (B,) bool False), or None (zeros) when no
    lane continues or the batch size differs (nothing lines up)."""
    if last is None or cont is None or not bool(cont.any()):
        return None
    h, c = last
    if h.shape[1] != len(cont):
        return None
    keep = cont.to(h.device, h.dtype)[None, :, None]  # (1, B, 1)
    return h * keep, c * keep


class _Stepping(nn.Module):
    """``step``: one evaluation step of a sequence policy's ``forward``."""

    def step(
        self,
        phi: Tensor,
        phi_goal: Tensor,
        prev_action: Tensor,
        state: LSTMState | None = None,
    ) -> tuple[Tensor, LSTMState | None]:
        """phi, phi_goal: (B, D), prev_action: (B,) -> logits (B, 4), the state (None: mlp)."""
        logits, state = self(phi[:, None], phi_goal, prev_action[:, None], state)
        return logits[:, 0], state


class Policy(_Stepping):
    """LSTM(D) over [φ(s_t), φ(goal), one-hot(a_{t-1})] -> FC -> 4 logits."""

    def __init__(self, dim: int = 256) -> None:
        super().__init__()
        self.lstm = nn.LSTM(2 * dim + N_ACTIONS, dim, batch_first=True)
        self.out = nn.Linear(dim, N_ACTIONS)

    def forward(
        self,
        phi: Tensor,
        phi_goal: Tensor,
        prev_action: Tensor,
        state: LSTMState | None = None,
    ) -> tuple[Tensor, LSTMState]:
        """Run over a sequence.

        phi: (B, T, D), phi_goal: (B, D) (one goal per window) or (B, T, D),
        prev_action: (B, T) int64 (-1 = none), state: (h, c) or None for zeros
        -> logits (B, T, 4), the final state.
        """
        if phi_goal.dim() == 2:
            phi_goal = phi_goal[:, None].expand(-1, phi.shape[1], -1)  # (B, T, D)
        x = torch.cat([phi, phi_goal, prev_action_one_hot(prev_action)], dim=-1)  # (B, T, 2D+4)
        out, state = self.lstm(x, state)  # (B, T, D)
        return self.out(out), state


class MLPPolicy(_Stepping):
    """Memoryless: ELU(FC([φ, φ_goal, φ_goal − φ, one-hot(a_{t-1})])) -> FC -> 4 logits.

    The same interface as ``Policy``; its "state" is always None.
    """

    def __init__(self, dim: int = 256) -> None:
        super().__init__()
        self.hidden = nn.Linear(3 * dim + N_ACTIONS, dim)
        self.out = nn.Linear(dim, N_ACTIONS)

    def forward(
        self,
        phi: Tensor,
        phi_goal: Tensor,
        prev_action: Tensor,
        state: LSTMState | None = None,
    ) -> tuple[Tensor, None]:
        """phi: (B, T, D), phi_goal: (B, D) or (B, T, D), prev_action: (B, T) -> (B, T, 4), None."""
        if phi_goal.dim() == 2:
            phi_goal = phi_goal[:, None].expand(-1, phi.shape[1], -1)  # (B, T, D)
        x = torch.cat([phi, phi_goal, phi_goal - phi, prev_action_one_hot(prev_action)], dim=-1)
        return self.out(F.elu(self.hidden(x))), None


POLICIES: dict[str, type[nn.Module]] = {"lstm": Policy, "mlp": MLPPolicy}
"""FitConfig.policy_net -> the policy network"""
