"""The demo's report: the summary PNG and the closing lines of the transcript."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from bridge.demo import DemoReport, Recognised, format_transcript, write_summary


def _strip(shade: int) -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.full((64, 512, 3), shade, np.uint8)).save(out, format="PNG")
    return out.getvalue()


def _report() -> DemoReport:
    report = DemoReport(duration_s=40.0, wall_s=65.5)
    report.previews = {"mug": [_strip(200)], "laundry detergent": [_strip(60), _strip(90)]}
    report.knowledge = [
        {"label": "mug", "aliases": ["cup"], "views": 30},
        {"label": "laundry detergent", "aliases": [], "views": 55},
    ]
    report.recognitions = [
        Recognised("synthetic:mug/1@1", "mug", None, known=False),
        Recognised("synthetic:mug/2@3", "mug", "mug", known=True),
        Recognised("synthetic:laundry_detergent/1@1", "laundry detergent", "mug", known=False),
    ]
    return report


def test_the_summary_is_a_readable_page(tmp_path: Path) -> None:
    path = tmp_path / "summary.png"
    write_summary(_report(), path)
    with Image.open(path) as image:
        width, height = image.size
        pixels = np.asarray(image.convert("RGB"))
    assert width >= 1000 and height >= 600  # rendered text at screen size, not a bitmap strip
    greens = np.all(pixels == (200, 235, 200), axis=-1).sum()  # the verdict cells are coloured
    reds = np.all(pixels == (245, 194, 194), axis=-1).sum()
    assert greens > 0 and reds > 0


def test_the_transcript_gives_the_wall_time_with_start_up() -> None:
    text = format_transcript(_report())
    assert "demo took 65.5 s: 25.5 s starting the robot, 40.0 s of conversation" in text
