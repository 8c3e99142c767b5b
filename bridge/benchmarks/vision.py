"""``apprentice bench vision``: per-stage speed of segment + track + mask + crops on 640x480 frames.

Frames: a synthetic showing (hand included) or, with ``--pcd``, the real PCL captures repeated; the
real-capture rows (mOSD multi-object scenes, the PCL captures) compare with the pipeline without the
split and, with ``--segment-baseline FILE``, with an older segmenter, alternating frame by frame; with
``--baseline-tree DIR`` (a checkout of an older commit) the whole current pipeline against that tree's,
each in its own process, alternating frame by frame. The
process is pinned to ``--cores`` CPUs (default 1: the issue's one-core target of 33 ms per frame), and
CPU time is reported next to wall clock: on a shared machine the CPU time is what a dedicated core
would take, and the target is judged on it. The
same frames are run once more without downsampling (pixel stride 1, 1 mm voxels, RANSAC on all points)
to report the speed-up that the voxel grid and the organised subsampling buy.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from bridge.console import CLIError

NAME = "vision"
HELP = "segment/track/mask/crop stage timings per 640x480 frame (median, p95, points/s)"
TARGET_MS = 33.0
ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / ".." / "shared" / "data"
# Real multi-object frames: stacked boxes, occluded objects, cylinders side by side (3-8 objects each).
MOSD_SCENES = ("learn21", "learn22", "learn24", "learn28", "learn33", "learn34", "learn36", "learn39")
PCL_CAPTURES = ("table_scene_mug_stereo_textured", "milk_cartoon_all_small_clorox")
# Run in a child process as `python -c WORKER TREE PCD...`: times TREE's own VisionPipeline (read_pcd
# included) on the frames, one frame per index read from stdin, each on a reset tracker. Only what every
# tree of this project has is used, so an old checkout runs it unchanged.
WORKER = """
import sys, time
tree, paths = sys.argv[1], sys.argv[2:]
sys.path.insert(0, tree)
import vision
from vision.pipeline import VisionPipeline
from vision.sources.pcd import read_pcd
frames = [read_pcd(p) for p in paths]
pipeline = VisionPipeline()
pipeline.process(frames[0])
print(vision.__file__, flush=True)
for line in sys.stdin:
    pipeline.reset()
    frame = frames[int(line)]
    cpu = time.process_time()
    pipeline.process(frame)
    print((time.process_time() - cpu) * 1000.0, flush=True)
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--frames", type=int, default=30, help="frames of the synthetic showing (default 30)")
    parser.add_argument("--category", default="mug", help="synthetic category shown (default mug)")
    parser.add_argument("--pcd", type=Path, nargs="*", default=None, help="time these PCD files instead")
    parser.add_argument("--cores", type=int, default=1, help="CPUs the process may use (default 1)")
    parser.add_argument("--baseline-frames", type=int, default=3, help="frames for the no-downsampling run")
    parser.add_argument(
        "--real-data",
        type=Path,
        default=DATA,
        help="folder with pcl/ and mosd/ real captures for the real-capture rows (default ../shared/data)",
    )
    parser.add_argument("--no-real", action="store_true", help="skip the real-capture rows")
    parser.add_argument(
        "--segment-baseline",
        type=Path,
        default=None,
        help="an older vision/segment.py (e.g. `git show REV:vision/segment.py > FILE`): the real-capture "
        "rows also time the pipeline with it, frame by frame alternating with the current one",
    )
    parser.add_argument(
        "--baseline-tree",
        type=Path,
        default=None,
        help="a checkout of an older commit (e.g. `git worktree add DIR REV`): the real-capture rows also "
        "time that tree's whole pipeline against this one's, each in its own process, alternating",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    if args.no_real and (args.segment_baseline or args.baseline_tree):
        raise CLIError("--segment-baseline and --baseline-tree time the real-capture rows: drop --no-real")
    pinned = hasattr(os, "sched_setaffinity") and args.cores > 0
    before = os.sched_getaffinity(0) if pinned else set()
    if pinned:
        os.sched_setaffinity(0, set(sorted(before)[: args.cores]))
    try:
        return _measure(args)
    finally:  # `apprentice bench all` runs other benchmarks in this process afterwards
        if pinned:
            os.sched_setaffinity(0, before)


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from vision.pipeline import PipelineConfig, VisionPipeline
    from vision.segment import SegmentConfig

    frames, source = _frames(args)
    timings, counts = _time(VisionPipeline(), frames)
    full = SegmentConfig(stride=1, voxel_size=0.001, ransac_points=10**9, hull_points=10**9)
    base_frames = frames[: max(1, args.baseline_frames)]
    base, _ = _time(VisionPipeline(PipelineConfig(segment=full)), base_frames)
    fast_same, _ = _time(VisionPipeline(), base_frames)
    stages = {}
    for stage in (s for s in timings if not s.endswith("_cpu") and s not in ("total", "cpu")):
        ms, cpu_ms = np.asarray(timings[stage]), np.asarray(timings[f"{stage}_cpu"])
        entry = {
            "median_ms": round(float(np.median(ms)), 2),
            "p95_ms": round(float(np.percentile(ms, 95)), 2),
            "cpu_median_ms": round(float(np.median(cpu_ms)), 2),
            "cpu_p95_ms": round(float(np.percentile(cpu_ms, 95)), 2),
        }
        if stage in counts:
            per_s = np.asarray(counts[stage]) / np.maximum(cpu_ms, 1e-3) * 1000.0
            entry["points_per_s"] = round(float(np.median(per_s)))
        stages[stage] = entry
    total = np.asarray(timings["total"])
    base_total = float(np.median(base["cpu"]))
    same_total = float(np.median(fast_same["cpu"]))
    return {
        "source": source,
        "frames": len(frames),
        "resolution": f"{frames[0].intrinsics.width}x{frames[0].intrinsics.height}",
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "total_ms_median": round(float(np.median(total)), 2),
        "total_ms_p95": round(float(np.percentile(total, 95)), 2),
        # CPU time of the pinned process: what one dedicated core would take on a machine shared with others
        "total_cpu_ms_median": round(float(np.median(timings["cpu"])), 2),
        "total_cpu_ms_p95": round(float(np.percentile(timings["cpu"], 95)), 2),
        "load_average": round(os.getloadavg()[0], 2),
        "target_ms": TARGET_MS,
        "meets_target": bool(np.median(timings["cpu"]) <= TARGET_MS),
        "stages": stages,
        "no_downsampling_total_cpu_ms_median": round(base_total, 1),
        "speedup_vs_no_downsampling": round(base_total / max(same_total, 1e-6), 1),
        "real_captures": []
        if args.no_real
        else _real_rows(args.real_data, args.segment_baseline, args.baseline_tree),
    }


def _real_rows(data: Path, baseline: Path | None = None, tree: Path | None = None) -> list[dict[str, Any]]:
    """Per real frame set: CPU median of the pipeline, and of it without the touching-object split
    (the pipeline before issue 13) on the same frames, each frame on a fresh tracker; with ``baseline``
    (an older segment.py) also the pipeline with that segmenter, alternating frame by frame; with
    ``tree`` (an older checkout) that tree's whole pipeline against this one's (:func:`_cpu_trees`)."""
    import numpy as np

    from vision.pipeline import PipelineConfig, VisionPipeline
    from vision.segment import SegmentConfig
    from vision.sources.pcd import read_pcd

    rows: list[dict[str, Any]] = []
    for name, folder, stems in (("mosd", data / "mosd", MOSD_SCENES), ("pcl", data / "pcl", PCL_CAPTURES)):
        paths = [folder / f"{stem}.pcd" for stem in stems if (folder / f"{stem}.pcd").exists()]
        if not paths:
            rows.append({"set": name, "note": f"no captures found in {folder}"})
            continue
        frames = [read_pcd(p) for p in paths]
        now = _cpu_each(VisionPipeline(), frames)
        before = _cpu_each(VisionPipeline(PipelineConfig(segment=SegmentConfig(split=False))), frames)
        extra: dict[str, Any] = {}
        if baseline is not None:
            alternating, old = _cpu_against(baseline, frames)
            extra = {
                "baseline": str(baseline),
                "baseline_cpu_ms_median": round(float(np.median(old)), 2),
                "alternating_cpu_ms_median": round(float(np.median(alternating)), 2),
                "ratio_to_baseline": round(float(np.median(alternating) / max(np.median(old), 1e-6)), 2),
            }
        if tree is not None:
            current, older = _cpu_trees(tree, paths)
            extra |= {
                "baseline_tree": str(tree),
                "tree_baseline_cpu_ms_median": round(float(np.median(older)), 2),
                "tree_current_cpu_ms_median": round(float(np.median(current)), 2),
                "ratio_to_tree_baseline": round(float(np.median(current) / max(np.median(older), 1e-6)), 2),
            }
        rows.append(
            extra
            | {
                "set": name,
                "frames": len(frames),
                "resolution": f"{frames[0].intrinsics.width}x{frames[0].intrinsics.height}",
                "cpu_ms_median": round(float(np.median(now)), 2),
                "cpu_ms_p95": round(float(np.percentile(now, 95)), 2),
                "no_split_cpu_ms_median": round(float(np.median(before)), 2),
                "ratio_to_no_split": round(float(np.median(now) / max(np.median(before), 1e-6)), 2),
                "meets_target": bool(np.median(now) <= TARGET_MS),
            }
        )
    return rows


def _cpu_against(baseline: Path, frames: list[Any], repeats: int = 3) -> tuple[list[float], list[float]]:
    """CPU ms per frame of the pipeline with the current segmenter and with ``baseline``'s, alternating
    on every frame so that both see the same load."""
    import importlib.util
    import statistics
    import sys

    import vision.pipeline
    import vision.segment

    spec = importlib.util.spec_from_file_location("segment_baseline", baseline)
    if spec is None or spec.loader is None:
        raise ValueError(f"cannot load {baseline}")
    old = importlib.util.module_from_spec(spec)
    sys.modules["segment_baseline"] = old
    spec.loader.exec_module(old)
    for name in ("Flag", "SegmentStatus", "Candidate", "SegmentResult", "Plane", "StageTimer"):
        setattr(old, name, getattr(vision.segment, name))  # the pipeline and tracker test these types
    current = vision.pipeline.segment
    pipeline = vision.pipeline.VisionPipeline()
    times: dict[str, list[float]] = {"now": [], "old": []}
    try:
        for frame in frames:
            runs: dict[str, list[float]] = {"now": [], "old": []}
            for _ in range(repeats):
                for key, fn in (("now", current), ("old", old.segment)):
                    vision.pipeline.segment = fn
                    pipeline.reset()
                    cpu = time.process_time()
                    pipeline.process(frame)
                    runs[key].append((time.process_time() - cpu) * 1000.0)
            for key in times:
                times[key].append(statistics.median(runs[key]))
    finally:
        vision.pipeline.segment = current
    return times["now"], times["old"]


def _cpu_trees(tree: Path, paths: list[Path], repeats: int = 3) -> tuple[list[float], list[float]]:
    """CPU ms per frame of this tree's pipeline and of ``tree``'s, each in a child process of its own (the
    same start-up for both, no module of one seen by the other), asked for the same frame in turn (the
    order swapped every repeat) so that both see the same load; per frame the median of ``repeats``."""
    import statistics

    if not (tree / "vision" / "pipeline.py").is_file():
        raise ValueError(f"{tree} is not a checkout of this project (no vision/pipeline.py)")
    workers = [_start_worker(ROOT, paths), _start_worker(tree.resolve(), paths)]
    times: tuple[list[float], list[float]] = ([], [])
    try:
        for i in range(len(paths)):
            runs: tuple[list[float], list[float]] = ([], [])
            for r in range(repeats):
                for k in (0, 1) if r % 2 == 0 else (1, 0):
                    runs[k].append(_ask(workers[k], i))
            for k in (0, 1):
                times[k].append(statistics.median(runs[k]))
    finally:
        for worker in workers:
            if worker.stdin is not None:
                worker.stdin.close()
            worker.wait(timeout=30)
    return times


def _start_worker(tree: Path, paths: list[Path]) -> subprocess.Popen[str]:
    """A :data:`WORKER` process on ``tree``, once it has loaded the frames and warmed up; it must have
    imported ``tree``'s own vision package (not this checkout's, which the virtual env puts on the path)."""
    worker = subprocess.Popen(
        [sys.executable, "-c", WORKER, str(tree), *map(str, paths)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=tree,
    )
    assert worker.stdout is not None
    loaded = worker.stdout.readline().strip()  # empty when the worker died
    if not loaded or not Path(loaded).is_relative_to(tree):
        worker.kill()
        worker.wait()
        raise ValueError(f"the pipeline of {tree} did not start (vision imported from {loaded or 'nowhere'})")
    return worker


def _ask(worker: subprocess.Popen[str], index: int) -> float:
    """CPU ms the worker took for frame ``index``."""
    assert worker.stdin is not None and worker.stdout is not None
    worker.stdin.write(f"{index}\n")
    worker.stdin.flush()
    return float(worker.stdout.readline())


def _cpu_each(pipeline: Any, frames: list[Any], repeats: int = 3) -> list[float]:
    """CPU ms of each frame processed on its own (tracker reset), the median of ``repeats`` runs."""
    import statistics

    pipeline.process(frames[0])  # warm-up
    out = []
    for frame in frames:
        runs = []
        for _ in range(repeats):
            pipeline.reset()
            cpu = time.process_time()
            pipeline.process(frame)
            runs.append((time.process_time() - cpu) * 1000.0)
        out.append(statistics.median(runs))
    return out


def _frames(args: argparse.Namespace) -> tuple[list[Any], str]:
    if args.pcd:
        from vision.sources.pcd import read_pcd

        loaded = [read_pcd(p) for p in args.pcd]
        return [loaded[i % len(loaded)] for i in range(max(args.frames, len(loaded)))], "pcd"
    from vision.synthetic.showing import render_showing

    return render_showing(args.category, 1, 1, n_frames=args.frames, seed=0), f"synthetic:{args.category}"


def _time(pipeline: Any, frames: list[Any]) -> tuple[dict[str, list[float]], dict[str, list[int]]]:
    pipeline.process(frames[0])  # warm-up: imports, Open3D and scipy first calls
    pipeline.reset()
    timings: dict[str, list[float]] = {}
    counts: dict[str, list[int]] = {}
    for frame in frames:
        start, cpu = time.perf_counter(), time.process_time()
        result = pipeline.process(frame)
        wall = (time.perf_counter() - start) * 1000.0
        timings.setdefault("cpu", []).append((time.process_time() - cpu) * 1000.0)
        for stage, ms in result.timings_ms.items():
            timings.setdefault(stage, []).append(ms)
        for stage, ms in result.cpu_ms.items():
            timings.setdefault(f"{stage}_cpu", []).append(ms)
        timings["total"][-1] = wall  # the wall clock, including the glue between stages
        for stage, n in result.counts.items():
            counts.setdefault(stage, []).append(n)
    return timings, counts
