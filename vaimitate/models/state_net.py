"""The view-action state-transition network (Table I, Fig. 2b) and its action-representation module.

The network f(s, a) predicts the feature of the next state from a frame and an action. The action
enters after conv2, so the network splits into

- a **trunk** (conv1, conv2) that depends on the frame only: ``(N, 1, 42, 42) -> (N, 32, 11, 11)``,
- a **head** (fusion, conv3, conv4, FC1, FC2) that takes the trunk map and an action vector.

The trunk is computed once per frame and the head is run for every action needed: the four
one-hot predictions, the no-op encoding φ(s) = f(s, no-op) (eq. 4) and the policy's soft action
for the consistency loss. Recomputing the trunk per action cost 2.3x (docs/design.md, training
cost).

Every conv is 3x3, stride 2, pad 1 with an ELU: 42 -> 21 -> 11 -> 6 -> 3, so FC1 sees
32 * 3 * 3 = 288 (Table I prints stride 1, which cannot give 288).

Frames arrive here centred, ``(pixel / 255 − 0.5) / 0.25``; ``frames_to_float`` is the one place
that converts the stored uint8 pixels (the LightningModule calls it before ``trunk``). With
``init_weights`` (He-normal weights, zero biases) this is what lets the siamese inverse model leave
the class prior within ~100 steps rather than ~950 (measured on the Inverse baseline; our reading:
the default init shrinks the signal layer by layer, so the head sees almost no difference
between consecutive frames).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from vaimitate.config import ACTION_NAMES, NOOP

N_ACTIONS = len(ACTION_NAMES)
TRUNK_CHANNELS = 32
TRUNK_SIZE = 11


PIXEL_MEAN = 0.5
PIXEL_STD = 0.25


def frames_to_float(frames: Tensor) -> Tensor:
    """Stored pixels to network input: ``(..., 1, 42, 42) uint8 -> float, 0..255 to -2..2``."""
    if frames.dtype != torch.uint8:
        raise TypeError(f"frames must be uint8 pixels, got {frames.dtype}")
    return frames.float().div_(255.0).sub_(PIXEL_MEAN).div_(PIXEL_STD)


def init_weights(module: nn.Module) -> None:
    """He-normal weights (fan-in, ReLU gain, close to ELU's) and zero biases for every conv,
    transposed conv and linear layer under ``module``; LSTMs keep PyTorch's init."""
    for layer in module.modules():
        if isinstance(layer, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear)):
            nn.init.kaiming_normal_(layer.weight, nonlinearity="relu")
            if layer.bias is not None:
                nn.init.zeros_(layer.bias)


def conv_elu(in_ch: int, out_ch: int) -> nn.Sequential:
    """Conv 3x3, stride 2, pad 1, then ELU: halves the side (rounding up)."""
    return nn.Sequential(nn.Conv2d(in_ch, out_ch, 3, stride=2, padding=1), nn.ELU())


class ActionModule(nn.Module):
    """Decodes an action vector into an 11x11 map: three ConvTranspose2d 3x3 stride 2 + ELU.

    (padding, output_padding) = (0, 0), (1, 1), (1, 0) give sides 1 -> 3 -> 6 -> 11, conv2's size.
    ``channels`` lists the four depths, e.g. (4, 4, 8, 8) for concat or (4, 8, 16, 32) for gated.
    """

    def __init__(self, channels: tuple[int, int, int, int]) -> None:
        super().__init__()
        pads = ((0, 0), (1, 1), (1, 0))
        layers: list[nn.Module] = []
        for c_in, c_out, (pad, out_pad) in zip(channels[:-1], channels[1:], pads, strict=True):
            layers += [
                nn.ConvTranspose2d(c_in, c_out, 3, stride=2, padding=pad, output_padding=out_pad),
                nn.ELU(),
            ]
        self.net = nn.Sequential(*layers)
        self.out_channels = channels[-1]

    def forward(self, action_vec: Tensor) -> Tensor:
        """action_vec: (N, 4) float (one-hot or probabilities) -> (N, C, 11, 11)."""
        return self.net(action_vec[:, :, None, None])  # (N, 4, 1, 1) in


class ConcatFusion(nn.Module):
    """Stacks the action map under the state map: 32 + 8 = 40 channels into conv3 (Forward-C)."""

    action_channels = (N_ACTIONS, 4, 8, 8)
    out_channels = TRUNK_CHANNELS + 8

    def forward(self, state_map: Tensor, action_map: Tensor) -> Tensor:
        """state_map: (N, 32, 11, 11), action_map: (N, 8, 11, 11) -> (N, 40, 11, 11)."""
        return torch.cat([state_map, action_map], dim=1)


class GatedFusion(nn.Module):
    """Multiplies the state map element-wise by a 32-channel action map (Forward-G)."""

    action_channels = (N_ACTIONS, 8, 16, 32)
    out_channels = TRUNK_CHANNELS

    def forward(self, state_map: Tensor, action_map: Tensor) -> Tensor:
        """state_map: (N, 32, 11, 11), action_map: (N, 32, 11, 11) -> (N, 32, 11, 11)."""
        return state_map * action_map


FUSIONS: dict[str, type[ConcatFusion] | type[GatedFusion]] = {
    "concat": ConcatFusion,
    "gated": GatedFusion,
}


def make_fusion(name: str) -> ConcatFusion | GatedFusion:
    """The fusion module called ``name``; an unknown name lists the valid ones."""
    if name not in FUSIONS:
        raise ValueError(f"unknown fusion '{name}' (valid: {', '.join(sorted(FUSIONS))})")
    return FUSIONS[name]()


class ViewActionNet(nn.Module):
    """f(s, a; θ_A, θ_S): the proposed forward model; φ(s) = f(s, no-op)."""

    def __init__(self, fusion: str = "concat", dim: int = 256) -> None:
        super().__init__()
        self.dim = dim
        self.conv1 = conv_elu(1, TRUNK_CHANNELS)
        self.conv2 = conv_elu(TRUNK_CHANNELS, TRUNK_CHANNELS)
        self.fusion = make_fusion(fusion)
        self.action_module = ActionModule(self.fusion.action_channels)
        self.conv3 = conv_elu(self.fusion.out_channels, self.fusion.out_channels)
        self.conv4 = conv_elu(self.fusion.out_channels, TRUNK_CHANNELS)
        self.fc1 = nn.Linear(TRUNK_CHANNELS * 3 * 3, 256)
        self.fc2 = nn.Linear(256, dim)
        # The four one-hot codes in paper order; a buffer so it follows the module's device.
        self.register_buffer("one_hots", torch.eye(N_ACTIONS), persistent=False)

    def trunk(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> (N, 32, 11, 11), shared by every action."""
        return self.conv2(self.conv1(obs))

    def _head_maps(self, state_map: Tensor, action_map: Tensor) -> Tensor:
        """state_map: (N, 32, 11, 11), action_map: (N, C, 11, 11) -> (N, D)."""
        x = self.conv4(self.conv3(self.fusion(state_map, action_map)))  # (N, 32, 3, 3)
        x = F.elu(self.fc1(x.flatten(1)))  # (N, 288) -> (N, 256)
        return self.fc2(x)  # no activation on FC2

    def head(self, trunk: Tensor, action_vec: Tensor) -> Tensor:
        """trunk: (N, 32, 11, 11), action_vec: (N, 4) float -> φ̄ (N, D)."""
        return self._head_maps(trunk, self.action_module(action_vec))

    def predict_all(self, trunk: Tensor) -> Tensor:
        """trunk: (N, 32, 11, 11) -> (N, 4, D): f(s, e_i) for the four actions; [:, 3] is φ(s).

        The action module runs on the four one-hots once, then every frame is paired with each.
        """
        n = trunk.shape[0]
        action_maps = self.action_module(self.one_hots)  # (4, C, 11, 11)
        state = trunk[:, None].expand(-1, N_ACTIONS, -1, -1, -1).flatten(0, 1)  # (N*4, 32, 11, 11)
        action = action_maps[None].expand(n, -1, -1, -1, -1).flatten(0, 1)  # (N*4, C, 11, 11)
        return self._head_maps(state, action).view(n, N_ACTIONS, self.dim)  # (N, 4, D)

    def phi(self, trunk: Tensor) -> Tensor:
        """trunk: (N, 32, 11, 11) -> φ(s) = f(s, no-op) (N, D) (eq. 4)."""
        return self.head(trunk, self.one_hots[NOOP].expand(trunk.shape[0], -1))

    def features(self, trunk: Tensor) -> tuple[Tensor, Tensor]:
        """trunk: (N, 32, 11, 11) -> (φ (N, D), predictions (N, 4, D)) from one batched head."""
        preds = self.predict_all(trunk)
        return preds[:, NOOP], preds

    def encode(self, obs: Tensor) -> Tensor:
        """obs: (N, 1, 42, 42) float in [0, 1] -> φ(s) (N, D)."""
        return self.phi(self.trunk(obs))
