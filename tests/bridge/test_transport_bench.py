"""The transport benchmark's machinery works (figures are not checked: speed belongs to benchmarks)."""

from __future__ import annotations

import argparse

from bridge.benchmarks import transport


def test_frames_and_control_messages_cross_processes_without_control_loss() -> None:
    parser = argparse.ArgumentParser()
    transport.add_arguments(parser)
    quick = ["--seconds", "1", "--rate", "15", "--variants", "bytes,shm", "--no-max-rate", "--episodes", "0"]
    args = parser.parse_args([*quick, "--no-view-runs"])  # tests/bridge/test_view.py covers the view runs
    result = transport.run(args)
    assert {"frame_latency_ms_p50", "frame_latency_ms_p95", "frame_rate_hz", "learn_episode_s"} <= set(result)
    assert result["learn_episode_s"] is None and result["control_lost"] == 0
    for run in result["runs"].values():
        assert 0 < run["delivered"] <= run["sent"]  # drop-oldest may skip frames, never invent them
        assert run["control_sent"] == run["sent"] and run["control_lost"] == 0
        assert run["frame_bytes"] > 640 * 480 * 5  # colour + 16-bit depth + header
        assert run["latency_ms_p50"] is not None and run["latency_ms_p50"] > 0
