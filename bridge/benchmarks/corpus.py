"""``apprentice bench corpus``: synthetic frames rendered per second, and MCAP write/read throughput."""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

NAME = "corpus"
HELP = "frames generated per second (synthetic corpus) and MB/s of MCAP session write and read"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--category", default="mug")
    parser.add_argument("--frames", type=int, default=30, help="frames per showing (default 30)")
    parser.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    parser.add_argument("--repeat", type=int, default=4, help="times the frames are written (default 4)")


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.protocol import CAMERA_RGBD
    from vision.recording import Channels, SessionReader, SessionWriter
    from vision.synthetic import render_showing

    start = time.perf_counter()
    render_showing(args.category, 1, 1, n_frames=1, seed=12345)  # background and caches of a new head pose
    setup = time.perf_counter() - start
    start, cpu = time.perf_counter(), time.process_time()
    frames = render_showing(args.category, 1, 1, n_frames=args.frames, seed=12345)
    showing, showing_cpu = time.perf_counter() - start, time.process_time() - cpu
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        start = time.perf_counter()
        with SessionWriter(path, compression=args.compression, channels=Channels(CAMERA_RGBD)) as writer:
            for r in range(args.repeat):
                for i, frame in enumerate(frames):
                    writer.write_frame(frame, stamp=(r * len(frames) + i) / 15.0)
        write_s = time.perf_counter() - start
        size = path.stat().st_size
        raw = sum(len(record.payload) for record in SessionReader(path))
        start = time.perf_counter()
        count = sum(1 for _ in SessionReader(path).frames())
        read_s = time.perf_counter() - start
    mb = raw / 1e6
    return {
        "category": args.category,
        "showing_frames": args.frames,
        "showing_seconds": round(showing, 3),
        "frames_per_second": round(args.frames / showing, 2),
        # CPU time of all threads: what the showing costs regardless of other processes' load
        "showing_cpu_seconds": round(showing_cpu, 3),
        "load_average_1min": round(os.getloadavg()[0], 1),
        "first_frame_of_new_session_seconds": round(setup, 3),
        "mcap_compression": args.compression,
        "mcap_frames": count,
        "mcap_payload_mb": round(mb, 1),
        "mcap_file_mb": round(size / 1e6, 1),
        "mcap_write_mb_per_s": round(mb / write_s, 1),
        "mcap_read_decode_mb_per_s": round(mb / read_s, 1),
    }
