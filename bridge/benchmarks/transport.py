"""``apprentice bench transport``: 640x480 RGB-D frames between two processes over Zenoh on loopback.

A subprocess (this module run with ``--publish``) plays the camera node: it publishes frames on
``camera/rgbd`` (congestion control DROP) at a target rate, each stamped just before ``put``, and
after every frame one reliable control message on ``vision/progress`` with a sequence number.
This process receives through bridge.node's drop-oldest subscriber (``latest_only=True``), the
path every real consumer uses. Figures: latency (receipt in the handler minus the stamp), the
rate frames reach the handler, control messages lost (must be 0), and the cost of each copy.

Payload variants: ``bytes`` (the camera hands Zenoh a bytes object), ``bytearray`` (a reusable
buffer), ``shm`` (the frame is written into a Zenoh shared-memory buffer, so the subscriber on
the same machine maps it instead of receiving it over TCP), ``express`` (bytes, with Zenoh's
``express`` flag: sent at once instead of waiting to be batched). ``learn_episode_s`` is the time
from the user's "Yes." to "I finished learning ..." for 30 views with the real nodes (a live camera
at 15 Hz on the synthetic scene, vision, the shipped backbone, memory, builtin NLU), over
``--episodes`` showings; ``--episodes 0`` skips it.

``view_overhead`` (``--view-runs``, default on): the paced run again with a view node (bridge.view)
in the receiving process, drawing into a served Rerun viewer as ``--view`` does, against the same
run without: the frames' latency and rate, and the CPU seconds per second the receiving process
and the viewer server spend. The synthetic frames are noise with no vision reports, so the view
draws colour (JPEG-compressed) and depth only, at its bounded rate.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vision.frame import CameraIntrinsics, RGBDFrame, decode_frame, encode_frame

NAME = "transport"
HELP = "RGB-D frame latency/throughput and control-message loss between two processes (Zenoh loopback)"
ROBOT = "bench"
VARIANTS = ("bytes", "bytearray", "shm", "express")
_HEADER = struct.Struct("<I")
log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=4.0, help="duration of each run")
    parser.add_argument("--rate", type=float, default=30.0, help="target frame rate of the paced runs (Hz)")
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of {VARIANTS}")
    parser.add_argument("--no-max-rate", action="store_true", help="skip the as-fast-as-possible run")
    parser.add_argument("--episodes", type=int, default=3, help="learning episodes timed for learn_episode_s")
    parser.add_argument("--no-view-runs", action="store_true", help="skip the with/without viewer runs")
    parser.add_argument("--publish", help=argparse.SUPPRESS)  # internal: run as the publisher subprocess
    parser.add_argument("--variant", default="bytes", help=argparse.SUPPRESS)
    parser.add_argument("--shm-transport", action="store_true", help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> dict[str, Any]:
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        raise SystemExit(f"unknown variant(s) {sorted(unknown)}; known: {VARIANTS}")
    runs: dict[str, Any] = {}
    for variant in variants:
        runs[f"{variant}@{args.rate:g}Hz"] = measure(variant, args.rate, args.seconds).to_json()
    if not args.no_max_rate:
        for variant in variants:
            runs[f"{variant}@max"] = measure(variant, 0.0, args.seconds).to_json()
        runs["bytes@max,shm-off"] = measure("bytes", 0.0, args.seconds, shm_transport=False).to_json()
    main = runs[f"{variants[0]}@{args.rate:g}Hz"]
    overhead = None if args.no_view_runs else view_overhead(args.rate, args.seconds)
    return {
        "frame_latency_ms_p50": main["latency_ms_p50"],
        "frame_latency_ms_p95": main["latency_ms_p95"],
        "frame_rate_hz": main["delivered_hz"],
        "control_lost": sum(r["control_lost"] for r in runs.values()),
        **learn_episodes(args.episodes),
        "view_overhead": overhead,
        "frame_bytes": main["frame_bytes"],
        "copy_costs_ms": copy_costs(),
        "runs": runs,
    }


def view_overhead(rate: float, seconds: float) -> dict[str, Any]:
    """The paced ``bytes`` run without and with a view node drawing into a served viewer."""
    without = measure("bytes", rate, seconds)
    with_view = measure("bytes", rate, seconds, view=True)
    keys = ("delivered_hz", "latency_ms_p50", "latency_ms_p95")
    return {
        "draw_ms": draw_costs(),
        "without": {**{k: without.to_json()[k] for k in keys}, "cpu_s_per_s": without.cpu_s_per_s},
        "with": {
            **{k: with_view.to_json()[k] for k in keys},
            "cpu_s_per_s": with_view.cpu_s_per_s,
            "viewer_server_cpu_s_per_s": with_view.server_cpu_s_per_s,
            "frames_drawn": with_view.frames_drawn,
        },
    }


def draw_costs(frames: int = 20) -> dict[str, float | None]:
    """Milliseconds the view spends per drawn frame (colour, depth, boxes, 3-D points, mask) on the
    synthetic mug at 640x480 with vision's real reports, into an .rrd file; and per frame it skips."""
    import tempfile
    from pathlib import Path

    import rerun as rr

    from bridge import protocol
    from bridge.view.scene import SceneLogger, ViewConfig
    from vision.pipeline import VisionPipeline
    from vision.synthetic import render_showing

    shown = render_showing("mug", 1, 1, n_frames=frames)
    pipeline = VisionPipeline()
    for i, frame in enumerate(shown):
        frame.stamp = 1000.0 + i  # a second apart: every frame is due
    reports = [protocol.VisionObjects.from_result(pipeline.process(f), f.frame_id) for f in shown]
    payloads = [encode_frame(f) for f in shown]
    drawn: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        stream = rr.RecordingStream("apprentice-bench")
        stream.set_sinks(rr.FileSink(str(Path(tmp) / "bench.rrd")))
        scene = SceneLogger(stream, ViewConfig(depth_hz=1.0))
        for payload, report in zip(payloads, reports, strict=True):
            started = time.perf_counter()
            scene.frame(payload)
            scene.objects(report)
            drawn.append(1000.0 * (time.perf_counter() - started))
        skipped = _time_ms(lambda: scene.frame(payloads[-1]))  # not due again: kept, not drawn
        stream.flush()
        stream.disconnect()
    return {"drawn_p50": _percentile(sorted(drawn[1:]), 50), "skipped": skipped}


def learn_episodes(count: int) -> dict[str, Any]:
    """Median and each time from "Yes." to "I finished learning ..." over ``count`` taught objects."""
    if count <= 0:
        return {"learn_episode_s": None}
    import tempfile
    from pathlib import Path

    from bridge.demo import Step, run_demo
    from bridge.service import ServiceConfig
    from bridge.world import RobotService
    from nlu import NLUConfig
    from vision.sources.spec import SyntheticSpec

    categories = ["mug", "banana", "shampoo", "bowl", "apple", "sponge"][:count]
    plan = [Step(SyntheticSpec(c), f"This is a {c.replace('_', ' ')}.") for c in categories]
    with tempfile.TemporaryDirectory() as tmp:
        config = ServiceConfig(memory=Path(tmp) / "memory.sqlite", nlu=NLUConfig(backend="builtin"))
        service = RobotService(config, paced=False)  # a live camera at 15 Hz, as on the robot
        try:
            episodes = run_demo(service, None, plan).learn_episodes
        finally:
            service.close()
    times = [round(seconds, 2) for _, seconds in episodes]
    return {"learn_episode_s": statistics.median(times) if times else None, "learn_episodes_s": times}


# --- the receiving side (this process) -----------------------------------------------------------


@dataclass
class RunResult:
    variant: str
    target_hz: float
    frame_bytes: int = 0
    sent: int = 0
    latencies_ms: list[float] = field(default_factory=list)
    decode_ms: list[float] = field(default_factory=list)
    control_received: int = 0
    control_sent: int = 0
    duration_s: float = 0.0
    probed: int = 0
    probed_shm: int = 0
    cpu_s_per_s: float | None = None  # CPU time of the receiving process per second of the run
    server_cpu_s_per_s: float | None = None  # and of the Rerun viewer server, with a view
    frames_drawn: int = 0

    def to_json(self) -> dict[str, Any]:
        lat = sorted(self.latencies_ms)
        return {
            "variant": self.variant,
            "target_hz": self.target_hz or "max",
            "frame_bytes": self.frame_bytes,
            "sent": self.sent,
            "delivered": len(lat),
            "delivered_hz": round(len(lat) / self.duration_s, 1) if self.duration_s else 0.0,
            "latency_ms_p50": _percentile(lat, 50),
            "latency_ms_p95": _percentile(lat, 95),
            "decode_ms_p50": _percentile(sorted(self.decode_ms), 50),
            "control_sent": self.control_sent,
            "control_lost": self.control_sent - self.control_received,
            "received_as_shm_fraction": round(self.probed_shm / self.probed, 3) if self.probed else None,
        }


def measure(
    variant: str, rate: float, seconds: float, *, shm_transport: bool = True, view: bool = False
) -> RunResult:
    """One run: a publisher subprocess, this process subscribing through bridge.node (``view``: with
    a view node drawing into a served Rerun viewer beside it)."""
    import zenoh

    from bridge import protocol
    from bridge.config import ZenohSettings
    from bridge.node import Node

    result = RunResult(variant=variant, target_hz=rate)
    done = threading.Event()
    lock = threading.Lock()

    class Receiver(Node):
        component = "bench"

        def setup(self) -> None:
            self.subscribe(protocol.CAMERA_RGBD, self._on_frame, latest_only=True)
            self.subscribe(protocol.VISION_PROGRESS, self._on_control)

        def _on_frame(self, payload: bytes) -> None:
            received = time.time()
            started = time.perf_counter()
            frame = decode_frame(payload)
            with lock:
                result.latencies_ms.append(1000.0 * (received - frame.stamp))
                result.decode_ms.append(1000.0 * (time.perf_counter() - started))
                result.frame_bytes = len(payload)

        def _on_control(self, payload: bytes) -> None:
            message = json.loads(payload)
            with lock:
                if message.get("done"):
                    result.sent, result.control_sent = message["frames"], message["control"]
                    result.duration_s = message["duration_s"]
                    done.set()
                else:
                    result.control_received += 1

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    settings = ZenohSettings(listen=[endpoint], robot=ROBOT)
    config = settings.to_zenoh()
    config.insert_json5("transport/shared_memory/enabled", json.dumps(shm_transport))
    with zenoh.open(config) as session:
        shm_probe = session.declare_subscriber(
            protocol.key(ROBOT, protocol.CAMERA_RGBD), lambda s: _note_shm(result, s)
        )
        with Receiver(session, ROBOT), _view_attached(session, view) as viewer:
            command = [
                sys.executable,
                "-m",
                __name__,
                "--publish",
                endpoint,
                "--variant",
                variant,
                "--rate",
                str(rate),
                "--seconds",
                str(seconds),
            ]
            if shm_transport:
                command.append("--shm-transport")
            proc = subprocess.Popen(command)
            cpu = _CpuClock(viewer.server_pid if viewer is not None else None)
            try:
                finished = done.wait(timeout=seconds + 30)
            finally:
                proc.wait(timeout=30)
            result.cpu_s_per_s, result.server_cpu_s_per_s = cpu.per_second()
            result.frames_drawn = viewer.scene.frames_drawn if viewer is not None else 0
            if not finished:
                raise RuntimeError(
                    f"the publisher of run {variant}@{rate} never finished (rc {proc.returncode})"
                )
            time.sleep(0.2)  # let the last frames drain
        shm_probe.undeclare()
    return result


@dataclass
class _Viewer:
    scene: Any
    server_pid: int


@contextlib.contextmanager
def _view_attached(session: Any, view: bool) -> Iterator[_Viewer | None]:
    """A view node on ``session`` drawing into a served Rerun viewer (no browser attached)."""
    if not view:
        yield None
        return
    from bridge.view.node import ViewNode
    from bridge.view.scene import SceneLogger
    from bridge.view.server import ViewerServer, open_stream

    server = ViewerServer()
    stream = open_stream(server, None)
    scene = SceneLogger(stream)
    try:
        with ViewNode(session, ROBOT, scene=scene):
            yield _Viewer(scene, server.pid)
    finally:
        stream.disconnect()
        server.close()


class _CpuClock:
    """CPU seconds per wall second of this process (all its threads) and of another process."""

    def __init__(self, other_pid: int | None) -> None:
        import psutil

        self._other = psutil.Process(other_pid) if other_pid is not None else None
        self._started = time.perf_counter()
        self._cpu = time.process_time()
        self._other_cpu = self._other_time()

    def _other_time(self) -> float:
        if self._other is None:
            return 0.0
        times = self._other.cpu_times()
        return float(times.user + times.system)

    def per_second(self) -> tuple[float, float | None]:
        wall = time.perf_counter() - self._started
        mine = round((time.process_time() - self._cpu) / wall, 3)
        other = round((self._other_time() - self._other_cpu) / wall, 3) if self._other is not None else None
        return mine, other


def _note_shm(result: RunResult, sample: Any) -> None:
    """Count the frames that arrive as shared memory (an extra plain subscriber, not the node's)."""
    result.probed += 1
    result.probed_shm += sample.payload.as_shm() is not None


def copy_costs() -> dict[str, float]:
    """Milliseconds per 640x480 frame for each copy on the path (this machine, one core)."""
    import zenoh

    frame = _synthetic_frame(0.0)
    payload = encode_frame(frame)
    buffer = bytearray(payload)
    sample = zenoh.ZBytes(payload)
    timings = {
        "encode_frame": lambda: encode_frame(frame),
        "decode_frame": lambda: decode_frame(payload),
        "zbytes_from_bytes": lambda: zenoh.ZBytes(payload),
        "zbytes_from_bytearray": lambda: zenoh.ZBytes(buffer),
        "zbytes_to_bytes": sample.to_bytes,
        "memcpy_1_5_MB": lambda: bytes(buffer),
    }
    return {name: _time_ms(fn) for name, fn in timings.items()}


def _time_ms(fn: Any, repeat: int = 20) -> float:
    fn()
    started = time.perf_counter()
    for _ in range(repeat):
        fn()
    return round(1000.0 * (time.perf_counter() - started) / repeat, 3)


def _percentile(sorted_values: list[float], q: float) -> float | None:
    if not sorted_values:
        return None
    if len(sorted_values) == 1:
        return round(sorted_values[0], 3)
    return round(statistics.quantiles(sorted_values, n=100, method="inclusive")[int(q) - 1], 3)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


# --- the publishing side (the subprocess) --------------------------------------------------------


def _synthetic_frame(stamp: float) -> RGBDFrame:
    rng = np.random.default_rng(0)
    intrinsics = CameraIntrinsics.default()
    color = rng.integers(0, 256, (intrinsics.height, intrinsics.width, 3), dtype=np.uint8)
    depth = rng.uniform(0.4, 2.0, (intrinsics.height, intrinsics.width)).astype(np.float32)
    return RGBDFrame(color=color, depth=depth, intrinsics=intrinsics, stamp=stamp)


class _Restamper:
    """Re-stamps an encoded frame without re-encoding the pixels: only the JSON header changes."""

    def __init__(self, encoded: bytes) -> None:
        (length,) = _HEADER.unpack_from(encoded, 8)
        self._magic = encoded[:8]
        self._header = json.loads(encoded[12 : 12 + length])
        self.pixels = encoded[12 + length :]

    def head(self, stamp: float) -> bytes:
        header = json.dumps({**self._header, "stamp": stamp}).encode()
        return self._magic + _HEADER.pack(len(header)) + header


def publish(endpoint: str, variant: str, rate: float, seconds: float, shm_transport: bool) -> None:
    import zenoh

    from bridge import protocol
    from bridge.config import ZenohSettings
    from bridge.node import wait_alive

    frames = _Restamper(encode_frame(_synthetic_frame(0.0)))
    config = ZenohSettings(listen=[], connect=[endpoint], robot=ROBOT).to_zenoh()
    config.insert_json5("transport/shared_memory/enabled", json.dumps(shm_transport))
    with zenoh.open(config) as session:
        if not wait_alive(session, ROBOT, "bench", timeout=20):
            raise SystemExit("the receiver never came up")
        camera = session.declare_publisher(
            protocol.key(ROBOT, protocol.CAMERA_RGBD),
            congestion_control=zenoh.CongestionControl.DROP,
            express=variant == "express",
        )
        control = session.declare_publisher(
            protocol.key(ROBOT, protocol.VISION_PROGRESS), congestion_control=zenoh.CongestionControl.BLOCK
        )
        time.sleep(0.5)  # subscriptions propagate
        put = _putter(variant, frames)
        sent = 0
        started = time.perf_counter()
        while (elapsed := time.perf_counter() - started) < seconds:
            camera.put(put(time.time()))
            sent += 1
            control.put(protocol.dumps({"seq": sent}))
            if rate > 0:
                time.sleep(max(0.0, sent / rate - (time.perf_counter() - started)))
        control.put(protocol.dumps({"done": True, "frames": sent, "control": sent, "duration_s": elapsed}))
        time.sleep(0.5)


def _putter(variant: str, frames: _Restamper) -> Any:
    """A function stamp -> payload for ``put`` in the given variant."""
    import zenoh

    if variant in ("bytes", "express"):
        return lambda stamp: frames.head(stamp) + frames.pixels
    if variant == "bytearray":
        buffer = bytearray()

        def fill(stamp: float) -> bytearray:
            nonlocal buffer
            head = frames.head(stamp)
            if len(buffer) != len(head) + len(frames.pixels):  # the stamp's digits vary now and then
                buffer = bytearray(len(head) + len(frames.pixels))
            buffer[: len(head)] = head
            buffer[len(head) :] = frames.pixels
            return buffer

        return fill
    from zenoh import shm

    size = len(frames.head(0.0)) + len(frames.pixels) + 64
    provider = shm.ShmProvider.default_backend(size * 8)

    def into_shm(stamp: float) -> zenoh.ZBytes:
        head = frames.head(stamp)
        buffer = provider.alloc(len(head) + len(frames.pixels), shm.BlockOn(shm.GarbageCollect()))
        buffer[: len(head)] = head
        buffer[len(head) :] = frames.pixels
        return zenoh.ZBytes(buffer)

    return into_shm


def _main() -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args()
    publish(args.publish, args.variant, args.rate, args.seconds, args.shm_transport)


if __name__ == "__main__":
    _main()
