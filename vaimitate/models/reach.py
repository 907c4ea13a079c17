"""Heads on pairs of frozen unit features (issue 9): reachability and a local controller.

Both read a pair (u_i, u_j) of unit features φ/‖φ‖ of two views, i before j:

- ``ReachHead`` says how many actions apart they are, as logits over gap bins
  (``gap_bins``): [0, near], (near, reach], (reach, max_gap], and "far" (other segments, or
  the same segment much later). P(gap <= reach) is "j is reachable from i"; P(gap <= near) is
  "the same place" (localisation, loop closures, the stop).
- ``LocalController`` gives the first movement action from view i toward view j for pairs at
  most a few actions apart: a memoryless short-horizon policy (SPTM's locomotion network,
  ViNG's and GNM's local controller), trained on nothing else.

With ``reach.encoder=pixels`` (or ``rgb``) the heads read the embeddings of their own
``PixelEncoder``, a CNN trained on the frames for the gap bins (learn/reach_stage.py), instead
of φ.

Plain modules: learn/reach.py trains them, navigate/nav_agent.py uses them.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from vaimitate.models.state_net import N_ACTIONS, PIXEL_MEAN, PIXEL_STD

PIXEL_ENCODERS = ("pixels", "rgb", "trunk")
"""reach.encoder values whose heads read a ``PixelEncoder`` of their own (not φ); trunk is
pixels with its first two convs started from the state network's (``start_from_trunk``)"""

N_BINS = 4
"""gap bins: near, reachable, a few more steps, far"""


def gap_bins(gap: Tensor, near: int, reach: int, max_gap: int) -> Tensor:
    """gap: (N,) int64 actions from i to j (-1 = far: another segment or much later) ->
    (N,) int64 bin 0..3."""
    out = torch.full_like(gap, 3)
    out[(gap >= 0) & (gap <= max_gap)] = 2
    out[(gap >= 0) & (gap <= reach)] = 1
    out[(gap >= 0) & (gap <= near)] = 0
    return out


def pair_input(u_i: Tensor, u_j: Tensor) -> Tensor:
    """u_i, u_j: (N, D) -> (N, 4D): both, their product and their absolute difference (the
    symmetric parts make "the same place" easy to read; the pair itself keeps the order)."""
    return torch.cat([u_i, u_j, u_i * u_j, (u_i - u_j).abs()], dim=-1)


class PairMLP(nn.Module):
    """(u_i, u_j) -> 4D -> hidden -> hidden -> out logits, ELU in between."""

    def __init__(self, dim: int, out: int, hidden: int = 256) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(4 * dim, hidden),
            nn.ELU(),
            nn.Linear(hidden, hidden),
            nn.ELU(),
            nn.Linear(hidden, out),
        )

    def forward(self, u_i: Tensor, u_j: Tensor) -> Tensor:
        """u_i, u_j: (N, D) unit features -> (N, out) logits."""
        return self.net(pair_input(u_i, u_j))


class ReachHead(PairMLP):
    """Gap-bin logits of a pair (bins: ``gap_bins``)."""

    def __init__(self, dim: int, hidden: int = 256) -> None:
        super().__init__(dim, N_BINS, hidden)

    @torch.no_grad()
    def within(self, u_i: Tensor, u_j: Tensor, upto_bin: int) -> Tensor:
        """(N,) P(gap bin <= upto_bin): 0 = the same place, 1 = reachable."""
        return self(u_i, u_j).float().softmax(-1)[:, : upto_bin + 1].sum(-1)


class LocalController(PairMLP):
    """First-action logits (N, 4) from view i toward a view j a few actions ahead."""

    def __init__(self, dim: int, hidden: int = 256) -> None:
        super().__init__(dim, N_ACTIONS, hidden)


class PixelEncoder(nn.Module):
    """(N, 42, 42) uint8 model views -> (N, D): the state-transition network's trunk without the
    action input (4 × [conv 3×3 stride 2 + ELU], 32 channels, 42 -> 21 -> 11 -> 6 -> 3), FC
    288 -> 256 + ELU, FC 256 -> D.

    ``rgb``: (N, 84, 84, 3) uint8 camera frames instead (``reach.encoder=rgb``), with one more
    conv 3×3 stride 2 of 16 channels in front (84 -> 42). Why: the early stops are views 0.5 m
    beside the goal, and a 42×42 grey view keeps little of the parallax and none of the colour
    that tell them apart; the stem costs about 1.5× the trunk's multiply-adds."""

    def __init__(self, dim: int, rgb: bool = False) -> None:
        super().__init__()
        self.rgb = rgb
        stem: list[nn.Module] = [nn.Conv2d(3, 16, 3, 2, 1), nn.ELU()] if rgb else []
        layers: list[nn.Module] = []
        for c_in in (16 if rgb else 1, 32, 32, 32):
            layers += [nn.Conv2d(c_in, 32, 3, 2, 1), nn.ELU()]
        self.net = nn.Sequential(
            *stem, *layers, nn.Flatten(), nn.Linear(288, 256), nn.ELU(), nn.Linear(256, dim)
        )

    def forward(self, frames: Tensor) -> Tensor:
        """frames: (N, 42, 42) or, ``rgb``, (N, 84, 84, 3) uint8 -> (N, D)."""
        x = frames.permute(0, 3, 1, 2) if self.rgb else frames[:, None]
        return self.net(x.float() / 127.5 - 1.0)


@torch.no_grad()
def start_from_trunk(encoder: PixelEncoder, state_model: nn.Module) -> None:
    """Copy the state network's trunk (its first two convs: 1 -> 32 -> 32 channels, 42 -> 21 ->
    11) into a grey ``encoder``'s first two, conv1 rescaled from the state network's input
    ((p/255 - PIXEL_MEAN) / PIXEL_STD) to the encoder's (p/127.5 - 1): the same maps (with
    PIXEL_MEAN = 0.5 at the border too: both pad with mid-grey). A ValueError if the model has
    no such convs."""
    theirs = [m for m in state_model.modules() if isinstance(m, nn.Conv2d)][:2]
    ours = [m for m in encoder.net if isinstance(m, nn.Conv2d)][:2]
    if encoder.rgb or [m.weight.shape for m in theirs] != [m.weight.shape for m in ours]:
        raise ValueError("the state network has no trunk of the pixel encoder's shape")
    # x_state = x_ours / (2 std) + (0.5 - mean) / std, so W x_state + b = W' x_ours + b'
    w = theirs[0].weight  # (32, 1, 3, 3)
    ours[0].weight.copy_(w / (2 * PIXEL_STD))
    ours[0].bias.copy_(theirs[0].bias + w.sum((1, 2, 3)) * (0.5 - PIXEL_MEAN) / PIXEL_STD)
    ours[1].weight.copy_(theirs[1].weight)
    ours[1].bias.copy_(theirs[1].bias)


class PairHeads(nn.Module):
    """Both heads (and their pixel encoder, if any), one module saved under the checkpoint's
    ``reach`` key."""

    def __init__(self, dim: int, hidden: int = 256, encoder: str = "features") -> None:
        """encoder: features (no encoder: the heads read φ), pixels, rgb or trunk
        (PixelEncoder)."""
        super().__init__()
        self.reach = ReachHead(dim, hidden)
        self.controller = LocalController(dim, hidden)
        pixels = encoder in PIXEL_ENCODERS
        self.encoder = PixelEncoder(dim, rgb=encoder == "rgb") if pixels else None
