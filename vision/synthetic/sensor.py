"""Depth- and colour-camera imperfections of a structured-light RGB-D sensor (Kinect / Asus Xtion).

The model, with the figures docs/CORPUS.md states and the tests check:

* **Axial depth noise** Gaussian with standard deviation growing quadratically with distance,
  ``sigma(z) = a + b (z - z0)^2`` (Nguyen, Izadi and Lovell 2012, measured on a Kinect):
  a = 1.2 mm, b = 1.9 mm/m², z0 = 0.4 m, i.e. 1.9 mm at 1 m and 3.9 mm at 1.6 m.
* **Quantisation** to whole millimetres (what a 16UC1 depth image carries).
* **Missing depth** (NaN):
  - projector shadows: background pixels the infrared projector (``baseline`` to the right of the
    depth camera) cannot see past a nearer edge, a band on one side of each object;
  - depth discontinuities: a pixel more than ``edge_jump`` behind a neighbour is lost with
    probability ``edge_dropout`` (mixed pixels are discarded by the sensor);
  - grazing surfaces (|cos| between normal and ray below ``grazing_cos``);
  - dark surfaces (albedo luminance below ``dark_luminance``; the pattern is absorbed) with
    probability ``dark_dropout``; shiny and transparent materials by their ``Material`` terms;
  - out of range (nearer than ``min_range`` or beyond ``max_range``) and sparse random speckle.
* **Colour**: a slight [1 2 1] / 4 optics blur (``optics_blur``), Gaussian read noise of ``color_sigma``
  grey levels plus shot noise proportional to the square root of the intensity, and a per-frame
  exposure jitter of ``exposure_jitter``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vision.depth_noise import KINECT, DepthNoise

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class SensorConfig:
    """Parameters of the sensor model; ``SensorConfig.ideal()`` switches every effect off."""

    sigma_a: float = KINECT.a  # the depth-noise model of vision.depth_noise
    sigma_b: float = KINECT.b
    sigma_z0: float = KINECT.z0
    quantum: float = 0.001
    baseline: float = 0.075
    edge_jump: float = 0.02
    edge_dropout: float = 0.5
    grazing_cos: float = 0.12
    dark_luminance: float = 0.02
    dark_dropout: float = 0.6
    speckle: float = 0.002
    min_range: float = 0.45
    max_range: float = 4.0
    color_sigma: float = 2.0
    shot_noise: float = 0.6
    exposure_jitter: float = 0.03
    optics_blur: bool = True
    enabled: bool = True

    @classmethod
    def ideal(cls) -> SensorConfig:
        return cls(enabled=False)

    def sigma(self, z: F32 | F64 | float) -> F64:
        """Standard deviation (m) of the axial depth noise at distance ``z`` (m)."""
        return DepthNoise(self.sigma_a, self.sigma_b, self.sigma_z0).sigma(z)


@dataclass
class SurfaceInfo:
    """Per-pixel facts about what each ray hit, which the depth model needs."""

    depth: F32  # true depth (m), NaN where nothing was hit
    cos_incidence: F32  # |cos| between the surface normal and the ray
    luminance: F32  # albedo luminance in [0, 1]
    dropout: F32  # material-specific probability of losing the pixel (glare, transparency)


def noisy_depth(
    info: SurfaceInfo, fx: float, cfg: SensorConfig, rng: np.random.Generator, shadow: Bool | None = None
) -> F32:
    """The depth image the sensor reports for the true surface ``info``.

    ``shadow`` is the projector-shadow mask when the caller has it (see :class:`ShadowCache`).
    """
    if not cfg.enabled:
        return info.depth.copy()
    z = info.depth.astype(np.float32, copy=False)
    missing = ~np.isfinite(z)
    z_filled = np.where(missing, np.float32(np.inf), z)
    if shadow is None:
        shadow = projector_shadow(z_filled, fx, cfg.baseline)
    lost = missing | shadow
    lost |= _behind_edge(z_filled, cfg.edge_jump) & (rng.random(z.shape, dtype=np.float32) < cfg.edge_dropout)
    lost |= info.cos_incidence < cfg.grazing_cos
    u = rng.random(z.shape, dtype=np.float32)  # one uniform per pixel drives every random dropout
    lost |= (info.luminance < cfg.dark_luminance) & (u < cfg.dark_dropout)
    lost |= (u < info.dropout) | (u > 1.0 - cfg.speckle)
    sigma = cfg.sigma(np.where(missing, np.float32(1.0), z)).astype(np.float32)
    noisy = z + rng.standard_normal(z.shape, dtype=np.float32) * sigma
    if cfg.quantum > 0:
        # whole quanta in float32, as a 16UC1 decoder computes mm / 1000: replays are bit-exact
        per_mm = np.float32(cfg.quantum * 1000.0)
        noisy = np.rint(noisy * np.float32(1.0 / cfg.quantum)) * per_mm / np.float32(1000.0)
    lost |= (noisy < cfg.min_range) | (noisy > cfg.max_range)
    return np.where(lost, np.float32(np.nan), noisy).astype(np.float32, copy=False)


def projector_shadow(z: F32 | F64, fx: float, baseline: float, max_shift: int = 64) -> Bool:
    """Pixels the projector, ``baseline`` metres to the right (+u), cannot illuminate.

    A nearer surface at column u + k hides a farther pixel at u from the projector when the disparity
    difference ``fx * baseline * (1/z_near - 1/z_far)`` exceeds k pixels.
    """
    inv = np.where(np.isfinite(z), 1.0 / z, 0.0)
    shadow = np.zeros(z.shape, dtype=bool)
    if inv.size == 0:
        return shadow
    widest = int(np.ceil(fx * baseline * (inv.max() - inv[inv > 0].min(initial=inv.max()))))
    for k in range(1, min(max_shift, widest, z.shape[1] - 1) + 1):
        nearer = inv[:, k:] - inv[:, :-k]
        shadow[:, :-k] |= fx * baseline * nearer > k
    return shadow


class ShadowCache:
    """Projector shadows of a fixed background, updated only where moving surfaces changed depth."""

    def __init__(self, background_depth: F32, fx: float, cfg: SensorConfig) -> None:
        self.fx, self.cfg = fx, cfg
        z = np.where(np.isfinite(background_depth), background_depth, np.inf).astype(np.float64)
        self.static = projector_shadow(z, fx, cfg.baseline)

    def shadow(self, depth: F32, roi: tuple[int, int, int, int]) -> Bool:
        r0, r1, c0, c1 = roi
        out = self.static.copy()
        if r1 <= r0 or c1 <= c0:
            return out
        c_lo = max(c0 - 64, 0)
        crop = depth[r0:r1, c_lo:c1].astype(np.float64)
        out[r0:r1, c_lo:c1] = projector_shadow(
            np.where(np.isfinite(crop), crop, np.inf), self.fx, self.cfg.baseline
        )
        return out


def _behind_edge(z: F32 | F64, jump: float) -> Bool:
    """Pixels more than ``jump`` farther than one of their 4-neighbours."""
    out = np.zeros(z.shape, dtype=bool)
    finite = np.where(np.isfinite(z), z, 1e6)
    out[1:, :] |= finite[1:, :] - finite[:-1, :] > jump
    out[:-1, :] |= finite[:-1, :] - finite[1:, :] > jump
    out[:, 1:] |= finite[:, 1:] - finite[:, :-1] > jump
    out[:, :-1] |= finite[:, :-1] - finite[:, 1:] > jump
    return out


def _blur(image: F32) -> F32:
    """The lens and demosaicing softness of a webcam-class sensor: a separable [1 2 1] / 4 kernel."""
    out = image * np.float32(0.5)
    out[1:-1] += (image[:-2] + image[2:]) * np.float32(0.25)
    out[0] += image[0] * np.float32(0.25) + image[1] * np.float32(0.25)
    out[-1] += image[-1] * np.float32(0.25) + image[-2] * np.float32(0.25)
    res = out * np.float32(0.5)
    res[:, 1:-1] += (out[:, :-2] + out[:, 2:]) * np.float32(0.25)
    res[:, 0] += (out[:, 0] + out[:, 1]) * np.float32(0.25)
    res[:, -1] += (out[:, -1] + out[:, -2]) * np.float32(0.25)
    return res


_GAMMA_LEVELS = 16384
_GAMMA = (np.linspace(0.0, 1.0, _GAMMA_LEVELS) ** (1.0 / 2.2) * 255.0).astype(np.float32)


def noisy_color(linear_rgb: F64 | F32, cfg: SensorConfig, rng: np.random.Generator) -> npt.NDArray[np.uint8]:
    """Expose, gamma-encode and add sensor noise to a linear-light image (H, W, 3) -> uint8 sRGB.

    The gamma curve is a 16384-entry table, far cheaper than a power: its error is below 0.1 grey level
    above level 30 and below 0.5 above level 10, well under the sensor noise added next.
    """
    exposure = 1.0 + (rng.normal(0.0, cfg.exposure_jitter) if cfg.enabled else 0.0)
    scale = np.float32(exposure * (_GAMMA_LEVELS - 1))
    image = linear_rgb.astype(np.float32, copy=False)
    if cfg.enabled and cfg.optics_blur:
        image = _blur(image)
    level = np.clip(image * scale, 0, _GAMMA_LEVELS - 1.5)
    srgb = _GAMMA[(level + np.float32(0.5)).astype(np.int32)]
    if cfg.enabled:
        sigma = np.sqrt(np.float32(cfg.color_sigma**2) + np.float32(cfg.shot_noise**2) * srgb)
        srgb += rng.standard_normal(srgb.shape, dtype=np.float32) * sigma
    return np.clip(np.rint(srgb), 0, 255).astype(np.uint8)
