"""Procedural table textures, so the background varies per scene (thesis 4.6.1).

Only the table is textured; objects keep one colour per class (instances look alike, 4.2).
pybullet's ``plane100.obj`` maps one texture tile to 2 m of table and repeats it, so every
pattern here is periodic over the tile (integer cycles, FFT-filtered noise): no seams.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import fft

TEXTURE_KINDS = ("plain", "wood", "checker", "noise")
TILE_M = 2.0  # table length one tile covers (plane100.obj: 200 m, 100 repeats)
TILE_PX = 1024  # texels per tile: ~1.1 image pixels per texel with the camera 0.9 m above


@dataclass(frozen=True)
class TableTexture:
    """One table look: a ``kind`` of pattern mixing ``base_rgb`` and ``accent_rgb`` (in 0-1).

    ``frequency`` is cycles (stripes, checker cells) per tile, ``seed`` fixes the noise of
    ``wood`` and ``noise``; ``plain`` is ``base_rgb`` alone. The fields are what the dataset
    records per image, and ``TableTexture(**record)`` redraws the same texture.
    """

    kind: str
    base_rgb: tuple[float, float, float]
    accent_rgb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in TEXTURE_KINDS:
            raise ValueError(f"texture kind {self.kind!r} not in {TEXTURE_KINDS}")

    def record(self) -> dict[str, Any]:
        """JSON-ready fields, for the image entry of the dataset."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def image(self) -> np.ndarray:
        """The ``(TILE_PX, TILE_PX, 3)`` uint8 tile.

        Every texel is ``round(255 (base + mix (accent - base)))`` in float32 for a pattern
        ``mix`` in 0-1; ``plain`` and ``checker`` take only the values 0 and 1, so their two
        colours are worked out once and indexed (the same float32 arithmetic per texel).
        """
        t = np.arange(TILE_PX, dtype=np.float32) / TILE_PX  # position in the tile, 0..1
        rng = np.random.default_rng(self.seed)
        if self.kind == "plain":  # one row, repeated (whole rows copy fast)
            row = np.repeat(self._colours(np.zeros(1, np.float32)), TILE_PX, axis=0)
            return np.repeat(row[None], TILE_PX, axis=0)
        if self.kind == "checker":  # (row cell + column cell) % 2: two kinds of row
            cells = np.floor(t * self.frequency).astype(int)
            colours = self._colours(np.array([0.0, 1.0], np.float32))
            return colours[(cells[None, :] + [[0], [1]]) % 2][cells % 2]
        if self.kind == "wood":  # warped stripes along the tile's rows, plus fine grain
            phase = self.frequency * t[:, None] + 1.5 * _periodic_noise(rng, 0.15)
            mix = (0.5 + 0.5 * np.sin(2 * np.pi * phase)) ** 3
            mix = np.clip(mix + 0.15 * _periodic_noise(rng, 0.004), 0.0, 1.0)
        else:  # "noise": mottled, like linoleum or stone
            mix = np.clip(0.5 + 0.5 * _periodic_noise(rng, 0.025), 0.0, 1.0)
        return self._colours(mix)

    def _colours(self, mix: np.ndarray) -> np.ndarray:
        """uint8 RGB of float32 pattern values ``mix`` (any shape ``S`` -> ``S + (3,)``),
        one contiguous channel at a time (a trailing axis of 3 makes numpy's loops slow)."""
        base = np.asarray(self.base_rgb, np.float32)
        span = np.asarray(self.accent_rgb, np.float32) - base
        out = np.empty((*mix.shape, 3), np.uint8)
        channel = np.empty(mix.shape, np.float32)
        for k in range(3):
            np.multiply(mix, span[k], out=channel)
            channel += base[k]
            channel *= np.float32(255)
            out[..., k] = np.round(channel, out=channel)
        return out


def random_table_texture(rng: np.random.Generator) -> TableTexture:
    """A random kind, background colour and pattern; the accent is a lighter or darker shade
    of the base (by 0.2-0.35, towards the side with more room), so the pattern shows."""
    kind = str(rng.choice(TEXTURE_KINDS))
    base = rng.uniform(0.15, 0.85, 3)  # background colour varies (4.6.1)
    shade = rng.uniform(0.2, 0.35) * (-1.0 if base.mean() > 0.5 else 1.0)
    accent = np.clip(base + shade + rng.normal(0.0, 0.05, 3), 0.0, 1.0)
    frequency = {"plain": 1, "wood": int(rng.integers(40, 100)),  # grain 2-5 cm apart
                 "checker": 2 * int(rng.integers(4, 17)),  # 6-25 cm cells; even: seamless
                 "noise": 1}[kind]
    return TableTexture(kind, tuple(base.tolist()), tuple(accent.tolist()), frequency,
                        int(rng.integers(2**31)))


def _periodic_noise(rng: np.random.Generator, sigma_m: float) -> np.ndarray:
    """Tileable white noise smoothed by a Gaussian of ``sigma_m`` metres (smoothing in the
    Fourier domain is circular), scaled to unit standard deviation."""
    white = rng.standard_normal((TILE_PX, TILE_PX), dtype=np.float32)
    field = fft.irfft2(fft.rfft2(white) * _lowpass(sigma_m), s=white.shape)
    return field / field.std()


@functools.lru_cache(maxsize=4)
def _lowpass(sigma_m: float) -> np.ndarray:
    """The Gaussian's ``(TILE_PX, TILE_PX // 2 + 1)`` float32 transfer function on the rfft
    grid; cached, since a few widths serve every texture (read-only)."""
    sigma_px = sigma_m * TILE_PX / TILE_M
    f, f_half = np.fft.fftfreq(TILE_PX), np.fft.rfftfreq(TILE_PX)
    lowpass = np.exp(-2 * (np.pi * sigma_px) ** 2 * (f[:, None] ** 2 + f_half[None, :] ** 2),
                     dtype=np.float32)
    lowpass.flags.writeable = False
    return lowpass
