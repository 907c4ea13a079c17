"""Procedural greyscale textures for walls, floor and furniture.

The model sees 42x42 greyscale frames, so textures differ by brightness and by the scale of their
pattern, never by hue alone. Each pattern is a pure function of (grey, period, rng) and is written
once per process as a PNG that pybullet's ``loadTexture`` can read.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

RENDER_VERSION = 2
"""bump whenever textures or rendering change: it is part of every dataset's identity, because
the same layout then gives different frames (v2: 4x finer texel grain)"""
SIZE = 64
"""pattern side in texels (periods are in these units)"""
UPSAMPLE = 4
"""texels per pattern cell in the written texture: the grain lives at this finer scale, so even
a close-up of a box face (whose UVs show only a quarter of the texture) covers several texels"""


def _grid(period: int) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    return yy // max(period, 1), xx // max(period, 1)


def _solid(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    # a faint grain so that a flat panel still gives the network some texture to lock on
    return np.full((SIZE, SIZE), grey)


def _vstripes(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    _, gx = _grid(period)
    return np.where(gx % 2 == 0, grey, 1.0 - grey)


def _hstripes(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    gy, _ = _grid(period)
    return np.where(gy % 2 == 0, grey, 1.0 - grey)


def _checker(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    gy, gx = _grid(period)
    return np.where((gx + gy) % 2 == 0, grey, 1.0 - grey)


def _gradient(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    ramp = np.linspace(grey, 1.0 - grey, SIZE)
    return np.tile(ramp, (SIZE, 1))


def _diagonal(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    return np.where(((xx + yy) // max(period, 1)) % 2 == 0, grey, 1.0 - grey)


def _dots(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    p = max(period, 2)
    d = np.hypot(xx % p - p / 2, yy % p - p / 2)
    return np.where(d < p / 3, 1.0 - grey, grey)


def _blocks(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    gy, gx = _grid(SIZE // max(period, 1))
    levels = rng.uniform(0.0, 1.0, (gy.max() + 1, gx.max() + 1))
    return 0.5 * grey + 0.5 * levels[gy, gx]


def _tiles(grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    img = np.full((SIZE, SIZE), grey)
    img[::16, :] = grey * 0.4  # grout lines give the floor visible motion parallax
    img[:, ::16] = grey * 0.4
    return img


PATTERNS: dict[str, Callable[[float, int, np.random.Generator], np.ndarray]] = {
    "solid": _solid,
    "vstripes": _vstripes,
    "hstripes": _hstripes,
    "checker": _checker,
    "gradient": _gradient,
    "diagonal": _diagonal,
    "dots": _dots,
    "blocks": _blocks,
    "tiles": _tiles,
}


def make_texture(pattern: str, grey: float, period: int, rng: np.random.Generator) -> np.ndarray:
    """A (SIZE * UPSAMPLE, SIZE * UPSAMPLE, 3) uint8 greyscale texture for ``pattern``."""
    if pattern not in PATTERNS:
        raise ValueError(f"unknown texture pattern '{pattern}' (valid: {', '.join(PATTERNS)})")
    img = np.kron(PATTERNS[pattern](float(grey), int(period), rng), np.ones((UPSAMPLE,) * 2))
    # texel grain on every pattern: even a close-up of one stripe is never a flat, blank frame
    img = img + rng.normal(0.0, 0.008, img.shape)
    grey8 = (np.clip(img, 0.0, 1.0) * 255).round().astype(np.uint8)
    return np.repeat(grey8[..., None], 3, axis=2)


def write_texture(img: np.ndarray, folder: Path, name: str) -> Path:
    """Write a texture as PNG (lossless, so every process loads identical texels)."""
    path = Path(folder) / f"{name}.png"
    cv2.imwrite(str(path), img[..., ::-1])
    return path
