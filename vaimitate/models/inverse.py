"""The inverse model g(φ(s_t), φ(s_{t+1})) -> ā_t (eq. 8, Table II)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from vaimitate.models.state_net import N_ACTIONS


class InverseModel(nn.Module):
    """concat(φ_t, φ_t1) -> FC* 2D -> D + ELU -> FC* D -> 4 logits (its own FCs, footnote 2)."""

    def __init__(self, dim: int = 256) -> None:
        super().__init__()
        self.fc1 = nn.Linear(2 * dim, dim)
        self.fc2 = nn.Linear(dim, N_ACTIONS)

    def forward(self, phi_t: Tensor, phi_t1: Tensor) -> Tensor:
        """phi_t, phi_t1: (..., D) -> logits (..., 4) over the actions in paper order."""
        x = torch.cat([phi_t, phi_t1], dim=-1)  # (..., 2D)
        return self.fc2(F.elu(self.fc1(x)))
