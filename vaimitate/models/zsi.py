"""The conventional forward model (ZSI / ICM baseline, Fig. 2a).

An encoder without action input gives φ(s); the one-hot action is concatenated to that FC response
and a small MLP predicts φ̄(s_{t+1}). Because the action enters after the whole encoder, the
action-independent part (the "trunk" in the shared interface of ``ViewActionNet``) is φ itself,
so ``trunk(obs)`` returns φ and ``head(trunk, action_vec)`` is the forward MLP.

The forward MLP follows ICM's (``pathak22/noreward-rl``): concat(φ, a) -> FC 256 + ELU -> FC D.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from vaimitate.models.state_net import N_ACTIONS, TRUNK_CHANNELS, conv_elu

FORWARD_HIDDEN = 256


class ConventionalEncoder(nn.Module):
    """φ(s): the state-transition network of Table I with no action input (4 convs, FC1, FC2).

    Used on its own by the Inverse baseline and inside ``ConventionalForward`` by ZSI.
    """

    def __init__(self, dim: int = 256) -> None:
        super().__init__()
        self.dim = dim
        self.convs = nn.Sequential(
            conv_elu(1, TRUNK_CHANNELS),  # 42 -> 21
            conv_elu(TRUNK_CHANNELS, TRUNK_CHANNELS),  # 21 -> 11
            conv_elu(TRUNK_CHANNELS, TRUNK_CHANNELS),  # 11 -> 6
            conv_elu(TRUNK_CHANNELS, TRUNK_CHANNELS),  # 6 -> 3
        )
        self.fc1 = nn.Linear(TRUNK_CHANNELS * 3 * 3, 256)
        self.fc2 = nn.Linear(256, dim)

    def trunk(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> φ(s) (N, D); nothing here depends on an action."""
        x = self.convs(obs).flatten(1)  # (N, 288)
        return self.fc2(F.elu(self.fc1(x)))

    def phi(self, trunk: Tensor) -> Tensor:
        """trunk: (N, D) -> φ (N, D): the trunk already is the feature."""
        return trunk

    def features(self, trunk: Tensor) -> tuple[Tensor, Tensor | None]:
        """trunk: (N, D) -> (φ (N, D), None): an encoder alone makes no predictions."""
        return trunk, None

    def encode(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> φ(s) (N, D)."""
        return self.trunk(obs)


class ConventionalForward(nn.Module):
    """ZSI's forward model: φ̄(s_{t+1}) = MLP(concat(φ(s_t), a_t)), with φ from its own encoder."""

    def __init__(self, dim: int = 256) -> None:
        super().__init__()
        self.dim = dim
        self.encoder = ConventionalEncoder(dim)
        self.fc1 = nn.Linear(dim + N_ACTIONS, FORWARD_HIDDEN)
        self.fc2 = nn.Linear(FORWARD_HIDDEN, dim)
        self.register_buffer("one_hots", torch.eye(N_ACTIONS), persistent=False)

    def trunk(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> φ(s) (N, D)."""
        return self.encoder.trunk(obs)

    def head(self, trunk: Tensor, action_vec: Tensor) -> Tensor:
        """trunk = φ(s): (N, D), action_vec: (N, 4) float -> φ̄ (N, D)."""
        x = torch.cat([trunk, action_vec], dim=-1)  # (N, D + 4)
        return self.fc2(F.elu(self.fc1(x)))

    def predict_all(self, trunk: Tensor) -> Tensor:
        """trunk = φ(s): (N, D) -> (N, 4, D), the prediction for each one-hot action."""
        n = trunk.shape[0]
        phi = trunk[:, None].expand(-1, N_ACTIONS, -1)  # (N, 4, D)
        codes = self.one_hots[None].expand(n, -1, -1)  # (N, 4, 4)
        return self.head(phi.flatten(0, 1), codes.flatten(0, 1)).view(n, N_ACTIONS, self.dim)

    def phi(self, trunk: Tensor) -> Tensor:
        """trunk: (N, D) -> φ (N, D)."""
        return trunk

    def features(self, trunk: Tensor) -> tuple[Tensor, Tensor]:
        """trunk: (N, D) -> (φ (N, D), predictions (N, 4, D))."""
        return trunk, self.predict_all(trunk)

    def encode(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> φ(s) (N, D)."""
        return self.trunk(obs)
