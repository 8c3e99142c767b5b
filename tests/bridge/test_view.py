"""The Rerun view: what the scene logger draws, read back from the .rrd it saves with the SDK."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import psutil
import pytest
import rerun as rr
import zenoh
from rerun.chunk import RrdReader

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import wait_alive
from bridge.nodes.camera import CameraNode
from bridge.nodes.vision import VisionNode
from bridge.recording import open_writer
from bridge.view.node import ViewNode
from bridge.view.scene import SceneLogger, ViewConfig, track_color
from bridge.view.server import ViewerServer
from bridge.world import open_loopback_pair
from vision.frame import RGBDFrame, downscale, encode_frame
from vision.pipeline import VisionPipeline
from vision.synthetic import render_showing

GREETING = "Hello! Show me an object and ask me what it is, or tell me its name."
FRAMES = 6


def rows(path: Path) -> Counter[str]:
    """Rows logged per entity path in an .rrd file."""
    counts: Counter[str] = Counter()
    for chunk in RrdReader(path).stream():
        counts[chunk.entity_path] += chunk.num_rows
    return counts


def timelines(path: Path, entity: str) -> set[str]:
    return {t for c in RrdReader(path).stream() if c.entity_path == entity for t in c.timeline_names}


def colours(path: Path, entity: str) -> set[tuple[int, int, int]]:
    """The distinct RGB colours of an entity's points (packed 0xRRGGBBAA in the colour column)."""
    found: set[tuple[int, int, int]] = set()
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        column = next(name for name in batch.schema.names if name.endswith("colors"))
        for packed in batch.column(column).to_pylist():
            for value in packed or []:
                found.add(((value >> 24) & 255, (value >> 16) & 255, (value >> 8) & 255))
    return found


def write_session(path: Path, frames: int = FRAMES, downscale_by: int = 1) -> None:
    """A short session: a mug on the table, the user greets and asks what the robot knows."""
    shown = [downscale(f, downscale_by) for f in render_showing("mug", 1, 1, n_frames=frames)]
    with open_writer(path) as writer:
        t = 100.0
        for frame in shown:
            frame.stamp = t
            writer.write_frame(frame, t)
            t += 0.25
        writer.write_json("speech/in", {"text": "hello", "source": "typed", "stamp": t}, t)
        writer.write_json("speech/out", {"text": GREETING, "stamp": t + 0.1}, t + 0.1)
        writer.write_json(
            "speech/in", {"text": "what do you know?", "source": "typed", "stamp": t + 1}, t + 1
        )
        writer.write_json("speech/out", {"text": "I know nothing yet.", "stamp": t + 1.1}, t + 1.1)


def saved_scene(path: Path, config: ViewConfig) -> SceneLogger:
    stream = rr.RecordingStream("apprentice-test")
    stream.set_sinks(rr.FileSink(str(path)))
    return SceneLogger(stream, config)


def test_frames_are_drawn_at_a_bounded_rate_with_segments_coloured_by_track(tmp_path: Path) -> None:
    """30 frames at 30 Hz of camera time drawn at most 5 times a second: 5 of them; each drawn frame
    has its 2-D boxes and 3-D points, the object's points in its track's colour, the plane grey."""
    pipeline = VisionPipeline()
    shown = render_showing("mug", 1, 1, n_frames=30)
    for i, frame in enumerate(shown):
        frame.stamp = 1000.0 + i / 30.0
    reports = [protocol.VisionObjects.from_result(pipeline.process(f), f.frame_id) for f in shown]
    path = tmp_path / "scene.rrd"
    scene = saved_scene(path, ViewConfig(max_hz=5.0))
    drawn: list[protocol.VisionObjects] = []
    for frame, report in zip(shown, reports, strict=True):  # as fast as vision would report them
        before = scene.frames_drawn
        scene.frame(encode_frame(frame))
        scene.objects(report)
        drawn += [report] if scene.frames_drawn > before else []
    tracks = {o.track_id for r in drawn for o in r.objects if o.track_id is not None and o.points}
    scene.stream.flush()
    scene.stream.disconnect()
    counts = rows(path)
    assert scene.frames_drawn == 5
    assert counts["/world/camera/color"] == 5 and counts["/world/camera/objects"] == 5
    assert counts["/world/segments"] == 5 and counts["/world/plane"] == 5
    assert counts["/world/camera/depth"] == 1  # depth at most once a second of camera time
    assert tracks, "vision found no object on the synthetic mug"
    assert (
        {track_color(t) for t in tracks}
        <= colours(path, "/world/segments")
        <= {track_color(o.track_id) for r in drawn for o in r.objects}
    )
    assert colours(path, "/world/plane") == {(150, 150, 150)}
    assert "camera" in timelines(path, "/world/camera/color")


def reported_frames(n: int) -> tuple[list[RGBDFrame], list[protocol.VisionObjects]]:
    """``n`` frames of a mug showing one second apart, and vision's report of each."""
    pipeline = VisionPipeline()
    shown = render_showing("mug", 1, 1, n_frames=n)
    for i, frame in enumerate(shown):
        frame.stamp = 1000.0 + i
    return shown, [protocol.VisionObjects.from_result(pipeline.process(f), f.frame_id) for f in shown]


@pytest.mark.parametrize("ahead", [1, 3])
def test_reports_that_arrive_before_their_frames_are_drawn_with_their_points_when_the_frames_come(
    tmp_path: Path, ahead: int
) -> None:
    """Frames and vision's reports come on separate subscriber threads: vision may win the race, on a
    loaded machine by several reports (``ahead``; with one waiting report kept, the second drew the
    first without its frame, whose colour image was then never drawn)."""
    shown, reports = reported_frames(3)
    path = tmp_path / "scene.rrd"
    scene = saved_scene(path, ViewConfig(max_hz=100.0))
    for i in range(0, len(shown), ahead):
        for report in reports[i : i + ahead]:
            scene.objects(report)
        for frame in shown[i : i + ahead]:
            scene.frame(encode_frame(frame))
    scene.stream.flush()
    scene.stream.disconnect()
    counts = rows(path)
    assert scene.frames_drawn == 3
    assert counts["/world/camera/objects"] == 3  # each report drawn once, with its frame
    assert counts["/world/segments"] == 3 and counts["/world/camera/color"] == 3


class HeldScene(SceneLogger):
    """A scene whose first frame is held up before it is drawn, as a long draw holds a loaded view."""

    def __init__(self, stream: rr.RecordingStream, config: ViewConfig) -> None:
        super().__init__(stream, config)
        self.held, self.release = threading.Event(), threading.Event()
        self.reports_seen = 0

    def frame(self, payload: bytes) -> None:
        if not self.held.is_set():
            self.held.set()
            self.release.wait(30)
        super().frame(payload)

    def objects(self, report: protocol.VisionObjects) -> None:
        super().objects(report)
        self.reports_seen += 1


def test_a_view_closed_right_after_the_last_frame_draws_every_report_it_was_sent(tmp_path: Path) -> None:
    """``replay --save`` closes the view as soon as the robot is done, when the camera's subscriber may
    still be frames behind vision (held up drawing): reports wait for frames its drop-oldest ring
    holds. Closed at once, the ring lost them (a saved replay in CI had 5 of 6 reports)."""
    shown, reports = reported_frames(3)
    path = tmp_path / "closing.rrd"
    stream = rr.RecordingStream("apprentice-test")
    stream.set_sinks(rr.FileSink(str(path)))
    scene = HeldScene(stream, ViewConfig(max_hz=100.0))
    with open_loopback_pair() as (server, client):
        node = ViewNode(server, "closing", scene=scene)
        node.start()
        assert wait_alive(client, "closing", "view", timeout=30)
        client.put(protocol.key("closing", protocol.CAMERA_RGBD), encode_frame(shown[0]))
        assert scene.held.wait(30)
        for frame in shown[1:]:
            client.put(protocol.key("closing", protocol.CAMERA_RGBD), encode_frame(frame))
        for report in reports:  # after the frames on one link: the frames are in the ring by then
            client.put(protocol.key("closing", protocol.VISION_OBJECTS), report.encode())
        deadline = time.monotonic() + 30
        while scene.reports_seen < len(reports) and time.monotonic() < deadline:
            time.sleep(0.02)
        threading.Timer(0.3, scene.release.set).start()
        node.close()
    stream.flush()
    stream.disconnect()
    counts = rows(path)
    assert counts["/world/camera/objects"] == 3 and counts["/world/camera/color"] == 3
    assert counts["/world/segments"] == 3


def test_dialogue_recognition_and_memory_are_logged_on_the_turn_timeline(tmp_path: Path) -> None:
    path = tmp_path / "talk.rrd"
    scene = saved_scene(path, ViewConfig())
    scene.heard(protocol.SpeechIn("What is this?", stamp=1.0))
    scene.state(protocol.DialogueState("recognising", "idle", "recognize", stamp=1.1))
    ranking = (protocol.Candidate("mug", 0.4, 0.8), protocol.Candidate("laundry detergent", 0.9, 1.6))
    answer = protocol.RecognizeReply("mug", "mug", True, 0.8, 0.4, ranking)
    recognized = protocol.Recognized(answer, 1.1, 1.2)
    assert protocol.Recognized.parse(recognized.encode()) == recognized  # the new topic round-trips
    scene.recognized(recognized)
    scene.said(protocol.SpeechOut("It's a mug.", 1.3))
    scene.labels(protocol.LabelsReply((protocol.LabelInfo("mug", (), 14, 30, 1),)))
    scene.stream.flush()
    scene.stream.disconnect()
    counts = rows(path)
    assert counts["/dialogue/transcript"] == 2 and counts["/dialogue/state"] == 1
    assert counts["/recognition/answer"] == 1 and counts["/recognition/threshold"] == 1
    assert counts["/recognition/scores/mug"] == 1 and counts["/recognition/scores/laundry\\ detergent"] == 1
    assert counts["/memory/nodes/mug"] == 1 and counts["/memory/showings/mug"] == 1
    assert {"camera", "turn"} <= timelines(path, "/dialogue/transcript")


def test_a_replay_saved_with_save_holds_the_sessions_entities(tmp_path: Path) -> None:
    """``apprentice replay --save``: the replayed session's frames, vision reports and both sides of
    the conversation end up in the .rrd, every frame drawn at a rate above the recording's."""
    recording, saved = tmp_path / "session.mcap", tmp_path / "session.rrd"
    write_session(recording)
    command = [sys.executable, "-m", "bridge.cli", "replay", str(recording), "--features", "handmade"]
    command += ["--save", str(saved), "--view-rate", "100"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    counts = rows(saved)
    assert counts["/world/camera/objects"] == FRAMES  # one vision report per replayed frame
    assert counts["/world/camera/color"] >= FRAMES
    assert counts["/dialogue/transcript"] == 4  # two user lines, two robot answers
    assert counts["/world/camera"] == 1  # the pinhole
    assert np.all([counts[e] > 0 for e in ("/world/segments", "/world/plane", "/world/objects")])


@pytest.mark.parametrize("rate", ["0", "-1", "fast"])
def test_a_bad_view_rate_is_a_usage_error(rate: str) -> None:
    command = [sys.executable, "-m", "bridge.cli", "view", "--view-rate", rate]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "--view-rate" in done.stderr and "Traceback" not in done.stderr


def test_the_viewer_listens_on_loopback_only() -> None:
    """Rerun's own servers listen on every interface; ours only where --view-address says."""
    server = ViewerServer()
    try:
        listening = [
            c.laddr for c in psutil.Process(server.pid).net_connections("tcp") if c.status == "LISTEN"
        ]
        assert sorted(a.port for a in listening) == sorted([server.grpc_port, server.web_port])
        assert {a.ip for a in listening} == {"127.0.0.1"}
        assert server.url.startswith(f"http://127.0.0.1:{server.web_port}/?url=")
    finally:
        server.close()
    assert not psutil.pid_exists(server.pid) or psutil.Process(server.pid).status() == psutil.STATUS_ZOMBIE


@pytest.mark.slow
def test_apprentice_view_joins_a_robot_running_elsewhere(tmp_path: Path, free_port: int) -> None:
    """``apprentice view --connect`` in its own process, only listening to a camera and vision that
    run here: it draws their frames and reports, and leaves cleanly on Ctrl-C."""
    endpoint, saved = f"tcp/127.0.0.1:{free_port}", tmp_path / "remote.rrd"
    with (
        zenoh.open(ZenohSettings(listen=[endpoint], robot="viewed").to_zenoh()) as session,
        CameraNode(session, "viewed", scene="synthetic:mug", rate_hz=10.0, downscale=2),
        VisionNode(session, "viewed", features="handmade"),
    ):
        command = [sys.executable, "-m", "bridge.cli", "view", "--connect", endpoint, "--robot", "viewed"]
        view = subprocess.Popen([*command, "--save", str(saved)], stderr=subprocess.PIPE, text=True)
        assert view.stderr is not None
        assert "viewing apprentice/viewed/**" in view.stderr.readline()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and _rows_so_far(saved)["/world/segments"] < 3:
            time.sleep(1.0)
        view.send_signal(signal.SIGINT)
        _, err = view.communicate(timeout=30)
    assert view.returncode == 0, err
    counts = rows(saved)
    assert counts["/world/segments"] >= 3 and counts["/world/camera/objects"] >= 3
    assert counts["/world/camera"] == 1


def _rows_so_far(path: Path) -> Counter[str]:
    """The rows of an .rrd still being written (none before its first complete message)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer": it is still being written
        try:
            return rows(path)
        except (OSError, ValueError):
            return Counter()


def test_the_transport_bench_measures_the_view_overhead() -> None:
    """``apprentice bench transport``'s view_overhead runs (figures are the benchmark's, not checked)."""
    from bridge.benchmarks import transport

    overhead = transport.view_overhead(15.0, 3.0)
    assert overhead["with"]["frames_drawn"] > 0 and overhead["without"]["delivered_hz"] > 0
    assert overhead["draw_ms"]["drawn_p50"] > 0 and overhead["with"]["viewer_server_cpu_s_per_s"] is not None
