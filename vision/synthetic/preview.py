"""Contact sheets: a person checks renders by eye (colour, depth, masks and the ground truth as text)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw

from vision.frame import RGBDFrame

U8 = npt.NDArray[np.uint8]
TILE = (320, 240)


def depth_image(depth: npt.NDArray[np.float32], near: float = 0.4, far: float = 2.5) -> U8:
    """Depth as a colour map (near = yellow, far = blue); missing depth black."""
    from matplotlib import colormaps

    scaled = np.clip((np.nan_to_num(depth, nan=far) - near) / (far - near), 0.0, 1.0)
    rgb = (colormaps["viridis_r"](scaled)[..., :3] * 255).astype(np.uint8)
    rgb[~np.isfinite(depth)] = 0
    return rgb


def mask_overlay(frame: RGBDFrame) -> U8:
    """The colour image dimmed, with the object mask in green and the hand mask in red."""
    out = (frame.color.astype(np.float32) * 0.35).astype(np.uint8)
    for key, colour in (("mask", (60, 230, 60)), ("hand_mask", (230, 50, 50))):
        mask = frame.metadata.get(key)
        if isinstance(mask, np.ndarray):
            out[mask] = colour
    return out


def truth_panel(frame: RGBDFrame) -> U8:
    """The frame's ground truth as text."""
    meta = frame.metadata
    pose = np.asarray(meta.get("pose", np.eye(4)))
    mask = meta.get("mask")
    pixels = int(mask.sum()) if isinstance(mask, np.ndarray) else 0
    lines = [
        f"{meta.get('category')} #{meta.get('instance')}  session {meta.get('session')}",
        f"{meta.get('location')} / {meta.get('lighting')}",
        f"frame {meta.get('frame_index')}  t={frame.stamp:.2f}s  hand={meta.get('hand')}",
        f"object at ({pose[0, 3]:+.2f}, {pose[1, 3]:+.2f}, {pose[2, 3]:.2f}) m",
        f"mask {pixels} px",
        f"depth missing {np.isnan(frame.depth).mean():.1%}",
    ]
    image = Image.new("RGB", TILE, (245, 245, 245))
    draw = ImageDraw.Draw(image)
    for i, line in enumerate(lines):
        draw.text((8, 8 + 18 * i), line, fill=(20, 20, 20))
    return np.asarray(image)


def contact_sheet(frames: Sequence[RGBDFrame]) -> U8:
    """One row per frame: colour | depth | masks | ground truth."""
    if not frames:
        raise ValueError("a contact sheet needs at least one frame")
    rows = []
    for frame in frames:
        tiles = [frame.color, depth_image(frame.depth), mask_overlay(frame)]
        resized = [np.asarray(Image.fromarray(t).resize(TILE, Image.Resampling.BILINEAR)) for t in tiles]
        rows.append(np.concatenate([*resized, truth_panel(frame)], axis=1))
    return np.concatenate(rows, axis=0)
