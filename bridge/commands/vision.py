"""``apprentice vision segment|track|show FILE...``: the segment-track-mask pipeline on files.

FILE is a plain ``.pcd`` path or any source spec of ``vision.sources.open_source`` (a recording, a
synthetic showing, ...). ``segment`` treats every frame on its own; ``track`` runs the tracker over all
frames in order; ``show`` draws the last frame's plane, masks, bboxes and track ids with the 224x224
crops of the focus object beside it.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    from vision.frame import RGBDFrame
    from vision.pipeline import FrameResult

log = logging.getLogger(__name__)


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("vision", help="segment, track and preprocess objects in RGB-D files")
    sub = parser.add_subparsers(dest="vision_command", metavar="COMMAND", required=True)
    seg = sub.add_parser("segment", help="plane and object candidates of each frame")
    seg.add_argument("files", nargs="+", metavar="FILE", help=".pcd path or source spec")
    seg.add_argument("--json", action="store_true", help="print one JSON object")
    seg.add_argument(
        "--masks",
        type=Path,
        default=None,
        metavar="DIR",
        help="write one label PNG per frame into DIR (0 = background, k = object k of the JSON)",
    )
    seg.set_defaults(func=_segment)
    track = sub.add_parser("track", help="track objects over the frames, in order")
    track.add_argument("files", nargs="+", metavar="FILE", help=".pcd path or source spec")
    track.add_argument("--json", action="store_true", help="print one JSON object")
    track.set_defaults(func=_track)
    show = sub.add_parser("show", help="draw plane, masks, bboxes, track ids and crops into a PNG")
    show.add_argument("files", nargs="+", metavar="FILE", help=".pcd path or source spec (last frame drawn)")
    show.add_argument("--out", type=Path, default=Path("vision-show.png"), help="PNG to write")
    show.set_defaults(func=_show)


def iter_frames(spec: str) -> Iterator[RGBDFrame]:
    """Frames of a ``vision.sources.open_source`` spec; a plain path ending in .pcd means ``pcd:PATH``."""
    from vision.sources import open_source
    from vision.sources.spec import SCHEME_NAMES

    if spec.lower().endswith(".pcd") and spec.split(":", 1)[0] not in SCHEME_NAMES:
        spec = f"pcd:{spec}"
    with open_source(spec) as source:
        yield from source.frames()


def _frames(specs: list[str]) -> Iterator[tuple[str, RGBDFrame | None, str]]:
    """(spec, frame, error): a bad file becomes an error entry, never a traceback."""
    for spec in specs:
        try:
            for frame in iter_frames(spec):
                yield spec, frame, ""
        except (OSError, ValueError, ImportError, KeyError) as exc:
            yield spec, None, f"{type(exc).__name__}: {exc}"


def _segment(args: argparse.Namespace) -> int:
    from vision.segment import segment

    entries: list[dict[str, Any]] = []
    for index, (spec, frame, error) in enumerate(_frames(args.files)):
        if frame is None:
            entries.append({"file": spec, "status": "error", "message": error})
            continue
        result = segment(frame)
        virtual = bool(frame.metadata.get("virtual_pixels"))
        plane = None
        if result.plane is not None:
            plane = {
                "coefficients": [round(c, 5) for c in result.plane.coefficients],
                "inliers": result.plane.inliers,
            }
        objects = [
            {
                "bbox": None if virtual else list(c.bbox),
                "centroid": [round(v, 4) for v in c.centroid],
                "point_count": c.point_count,
                "flags": sorted(f.value for f in c.flags),
            }
            for c in result.candidates
            if c.usable
        ]
        small = sum(1 for c in result.candidates if not c.usable)
        notes = [str(n) for n in frame.metadata.get("notes", [])] + result.notes  # type: ignore[attr-defined]
        if virtual:
            notes.append("no camera intrinsics for an unorganised cloud: bbox is null")
        entry: dict[str, Any] = {
            "file": spec,
            "frame_id": frame.frame_id,
            "status": result.status.value,
            "message": result.message,
            "notes": notes,
            "plane": plane,
            "objects": objects,
            "rejected_small_or_large": small,
        }
        if args.masks is not None:
            entry["masks"] = str(_write_masks(args.masks, index, frame, result))
        entries.append(entry)
    return _report(entries, args.json)


def _write_masks(folder: Path, index: int, frame: RGBDFrame, result: Any) -> Path:
    """A label PNG (uint8, or 16-bit past 255 objects) of the frame: k = the k-th reported object."""
    import numpy as np
    from PIL import Image

    from vision.scoring import label_image

    labels = label_image([c.mask for c in result.candidates if c.usable], frame.shape)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{index:04d}-{frame.frame_id}.png"
    dtype = np.uint8 if labels.max() < 256 else np.uint16
    Image.fromarray(labels.astype(dtype)).save(path)
    return path


def _report(entries: list[dict[str, Any]], as_json: bool) -> int:
    """Print per-frame entries (JSON or tables); exit status 1 when a file could not be read."""
    from bridge.console import print_json, print_table

    if as_json:
        print_json({"frames": entries})
    else:
        for entry in entries:
            print_table(str(entry["file"]), {k: v for k, v in entry.items() if k != "file"})
    return 0 if all(e["status"] != "error" for e in entries) else 1


def _track(args: argparse.Namespace) -> int:
    from vision.pipeline import VisionPipeline

    pipeline = VisionPipeline()
    entries: list[dict[str, Any]] = []
    for spec, frame, error in _frames(args.files):
        if frame is None:
            entries.append({"file": spec, "status": "error", "message": error})
            continue
        entries.append({"file": spec, **_tracked(pipeline.process(frame), frame.frame_id)})
    return _report(entries, args.json)


def _tracked(result: FrameResult, frame_id: str) -> dict[str, Any]:
    """A processed frame as the bus's vision/objects message (masks left out: ``vision show`` draws them),
    plus what only the CLI prints: the message, notes, the focus view's verdict and the hands seen."""
    import dataclasses

    from bridge.protocol import VisionObjects

    message = VisionObjects.from_result(result, frame_id)
    message = dataclasses.replace(
        message, objects=tuple(dataclasses.replace(o, mask=None) for o in message.objects)
    )
    view = result.view
    verdict = (
        None
        if view is None
        else {"track_id": view.track_id, "accepted": view.accepted, "reason": view.reason}
    )
    return {
        **message.to_json(),
        "message": result.message,
        "notes": result.notes,
        "view": verdict,
        "hands": len(result.hands),
    }


def _show(args: argparse.Namespace) -> int:
    from PIL import Image

    from bridge.console import console
    from vision.pipeline import VisionPipeline

    pipeline = VisionPipeline()
    last: tuple[RGBDFrame, FrameResult] | None = None
    for spec, frame, error in _frames(args.files):
        if frame is None:
            console.print(f"[red]{spec}: {error}[/red]")
            return 1
        last = frame, pipeline.process(frame)
    if last is None:
        console.print("[red]no frames[/red]")
        return 1
    Image.fromarray(draw(*last)).save(args.out)
    console.print(f"wrote {args.out} ({last[1].status.value}, {len(last[1].objects)} objects)")
    return 0


def draw(frame: RGBDFrame, result: FrameResult) -> npt.NDArray[np.uint8]:
    """The colour image with plane (blue tint), masks, bboxes and ids, and the focus crops beside it."""
    import numpy as np
    from PIL import Image, ImageDraw

    image = frame.color.astype(np.float32)
    if result.plane is not None:
        a, b, c, d = result.plane.coefficients
        height = frame.points() @ np.array([a, b, c], np.float32) + np.float32(d)
        with np.errstate(invalid="ignore"):
            on_plane = np.abs(height) < 0.012
        image[on_plane] = 0.6 * image[on_plane] + 0.4 * np.array([40, 80, 255])
    palette = [(255, 60, 60), (60, 220, 60), (255, 200, 0), (200, 60, 255), (0, 220, 220), (255, 130, 0)]
    for i, obj in enumerate(result.objects):
        tint = np.array(palette[(obj.track_id or i) % len(palette)] if obj.track_id else (160, 160, 160))
        image[obj.mask] = 0.45 * image[obj.mask] + 0.55 * tint
    canvas = Image.fromarray(np.clip(image, 0, 255).astype(np.uint8))
    pen = ImageDraw.Draw(canvas)
    for i, obj in enumerate(result.objects):
        color = palette[(obj.track_id or i) % len(palette)] if obj.track_id else (160, 160, 160)
        x0, y0, x1, y1 = obj.bbox
        if x1 <= x0 or y1 <= y0:  # a track with no points in this frame has an empty box
            continue
        width = 3 if obj.track_id is not None and obj.track_id == result.focus_id else 1
        pen.rectangle([x0, y0, x1 - 1, y1 - 1], outline=color, width=width)
        label = f"#{obj.track_id}" if obj.track_id is not None else "untracked"
        if obj.flags:
            label += " " + ",".join(obj.flags)
        pen.text((x0 + 2, max(0, y0 - 12)), label, fill=color)
    pen.text((4, 4), f"{result.status.value} {result.message}", fill=(255, 255, 255))
    h = frame.shape[0]
    side = min(224, h // 2)
    panel = Image.new("RGB", (side, h), (124, 116, 104))
    if result.view is not None:
        panel.paste(Image.fromarray(result.view.color).resize((side, side)), (0, 0))
        panel.paste(Image.fromarray(result.view.normals).resize((side, side)), (0, side))
        verdict = "accepted" if result.view.accepted else "rejected"
        ImageDraw.Draw(panel).text(
            (2, 2 * side + 4), f"{verdict}: {result.view.reason}"[:40], fill=(255, 255, 255)
        )
    out = Image.new("RGB", (canvas.width + side, h))
    out.paste(canvas, (0, 0))
    out.paste(panel, (canvas.width, 0))
    return np.asarray(out)
