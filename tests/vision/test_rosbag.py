"""ROS bags written here with rosbags replay as RGB-D frames."""

from __future__ import annotations

import io
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from vision.sources import SourceError, open_source

W, H = 32, 24
TIAGO = {
    "color_topic": "/xtion/rgb/image_raw",
    "depth_topic": "/xtion/depth_registered/image_raw",
    "info_topic": "/xtion/rgb/camera_info",
}


def _messages(ts: Typestore, i: int, depth_encoding: str, ros1: bool = False) -> tuple[Any, ...]:
    """Colour (bgr8, with row padding), depth and camera info of frame ``i``."""
    t = ts.types
    stamp = t["builtin_interfaces/msg/Time"](sec=100 + i // 10, nanosec=(i % 10) * 100_000_000)
    seq = {"seq": i} if ros1 else {}
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="xtion_rgb_optical_frame", **seq)
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 0] = i * 10  # red channel carries the frame number
    rgb[:, :, 1] = np.arange(W, dtype=np.uint8)[None, :]
    step = W * 3 + 4
    padded = np.zeros((H, step), np.uint8)
    padded[:, : W * 3] = rgb[:, :, ::-1].reshape(H, W * 3)
    color = t["sensor_msgs/msg/Image"](
        header=header, height=H, width=W, encoding="bgr8", is_bigendian=0, step=step, data=padded.reshape(-1)
    )
    z = np.full((H, W), 0.8 + 0.01 * i, np.float32)
    z[0, 0] = 0.0  # missing
    if depth_encoding == "16UC1":
        raw = np.rint(z * 1000).astype("<u2").view(np.uint8).reshape(-1)
        step_d = W * 2
    else:
        raw = z.astype("<f4").view(np.uint8).reshape(-1)
        step_d = W * 4
    depth = t["sensor_msgs/msg/Image"](
        header=header, height=H, width=W, encoding=depth_encoding, is_bigendian=0, step=step_d, data=raw
    )
    matrices = {
        "d": np.zeros(5),
        "k": np.array([30.0, 0, 15.5, 0, 31.0, 11.5, 0, 0, 1]),
        "r": np.eye(3).reshape(-1),
        "p": np.zeros(12),
    }
    info = t["sensor_msgs/msg/CameraInfo"](
        header=header,
        height=H,
        width=W,
        distortion_model="plumb_bob",
        **{(k.upper() if ros1 else k): v for k, v in matrices.items()},
        binning_x=0,
        binning_y=0,
        roi=t["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )
    return rgb, z, color, depth, info


def _write_ros2(
    path: Path, n: int, depth_encoding: str = "16UC1", with_info: bool = True
) -> list[np.ndarray]:
    ts = get_typestore(Stores.ROS2_HUMBLE)
    colours = []
    with Writer2(path, version=8) as writer:
        img = "sensor_msgs/msg/Image"
        c_color = writer.add_connection(TIAGO["color_topic"], img, typestore=ts)
        c_depth = writer.add_connection(TIAGO["depth_topic"], img, typestore=ts)
        if with_info:
            c_info = writer.add_connection(TIAGO["info_topic"], "sensor_msgs/msg/CameraInfo", typestore=ts)
        for i in range(n):
            rgb, _z, color, depth, info = _messages(ts, i, depth_encoding)
            colours.append(rgb)
            t_ns = (100 + i // 10) * 1_000_000_000 + (i % 10) * 100_000_000
            if with_info:
                writer.write(c_info, t_ns, ts.serialize_cdr(info, info.__msgtype__))
            writer.write(c_color, t_ns, ts.serialize_cdr(color, color.__msgtype__))
            writer.write(c_depth, t_ns + 1000, ts.serialize_cdr(depth, depth.__msgtype__))
    return colours


def test_ros2_bag_replays_as_frames(tmp_path: Path) -> None:
    colours = _write_ros2(tmp_path / "bag", 5)
    with open_source(f"rosbag:{tmp_path / 'bag'}", **TIAGO) as source:
        frames = list(source.frames())
    assert len(frames) == 5
    for i, frame in enumerate(frames):
        np.testing.assert_array_equal(frame.color, colours[i])
        assert np.isnan(frame.depth[0, 0])
        assert frame.depth[5, 5] == pytest.approx(0.8 + 0.01 * i, abs=1e-6)
        assert frame.stamp == pytest.approx(100 + i * 0.1)
    k = frames[0].intrinsics
    assert (k.width, k.height, k.fx, k.fy, k.cx, k.cy) == (W, H, 30.0, 31.0, 15.5, 11.5)
    assert frames[0].frame_id == "xtion_rgb_optical_frame"


def test_float_depth_and_ros1_bags(tmp_path: Path) -> None:
    _write_ros2(tmp_path / "float", 2, depth_encoding="32FC1")
    frames = list(open_source(f"rosbag:{tmp_path / 'float'}", **TIAGO).frames())
    assert len(frames) == 2 and frames[1].depth[3, 3] == np.float32(0.81)
    ts = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "session.bag"
    with Writer1(path) as writer:
        img = "sensor_msgs/msg/Image"
        roles = (("info_topic", "sensor_msgs/msg/CameraInfo"), ("color_topic", img), ("depth_topic", img))
        conns = [writer.add_connection(TIAGO[k], m, typestore=ts) for k, m in roles]
        for i in range(3):
            _rgb, _z, color, depth, info = _messages(ts, i, "16UC1", ros1=True)
            t_ns = 100 * 1_000_000_000 + i * 100_000_000
            for conn, msg in zip(conns, (info, color, depth), strict=True):
                writer.write(conn, t_ns, ts.serialize_ros1(msg, msg.__msgtype__))
    frames = list(open_source(f"rosbag:{path}", **TIAGO).frames())
    assert len(frames) == 3
    assert frames[-1].depth[4, 4] == pytest.approx(0.82, abs=1e-6)


def _png(array: np.ndarray) -> np.ndarray:
    out = io.BytesIO()
    Image.fromarray(array).save(out, format="PNG")
    return np.frombuffer(out.getvalue(), dtype=np.uint8)


def test_compressed_colour_and_depth_topics(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """image_transport's ``compressed`` colour and ``compressedDepth`` depth, as Tiago bags often hold."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    compressed = "sensor_msgs/msg/CompressedImage"
    colours = []
    with Writer2(tmp_path / "bag", version=8) as writer:
        c_color = writer.add_connection(TIAGO["color_topic"], compressed, typestore=ts)
        c_depth = writer.add_connection(TIAGO["depth_topic"], compressed, typestore=ts)
        c_info = writer.add_connection(TIAGO["info_topic"], "sensor_msgs/msg/CameraInfo", typestore=ts)
        for i in range(3):
            rgb, z, _color, _depth, info = _messages(ts, i, "16UC1")
            colours.append(rgb)
            header = info.header
            data = _png(rgb) if i != 1 else np.frombuffer(b"not an image", dtype=np.uint8)
            color = ts.types[compressed](header=header, format="rgb8; png compressed rgb8", data=data)
            mm = np.rint(z * 1000).astype(np.uint16)
            depth_data = np.concatenate([np.zeros(12, np.uint8), _png(mm)])
            depth = ts.types[compressed](header=header, format="16UC1; compressedDepth png", data=depth_data)
            t_ns = 100 * 1_000_000_000 + i * 100_000_000
            for conn, msg in ((c_info, info), (c_color, color), (c_depth, depth)):
                writer.write(conn, t_ns, ts.serialize_cdr(msg, msg.__msgtype__))
    with caplog.at_level(logging.WARNING):
        frames = list(open_source(f"rosbag:{tmp_path / 'bag'}", **TIAGO).frames())
    assert len(frames) == 2  # the frame whose colour does not decode is skipped, with a warning
    assert "does not decode" in caplog.text
    np.testing.assert_array_equal(frames[1].color, colours[2])
    assert np.isnan(frames[1].depth[0, 0]) and frames[1].depth[3, 3] == pytest.approx(0.82, abs=1e-6)


def test_bag_without_the_named_topics_is_a_clear_error(tmp_path: Path) -> None:
    _write_ros2(tmp_path / "bag", 1)
    with pytest.raises(SourceError, match="color topic '/camera/color/image_raw' is missing") as err:
        open_source(f"rosbag:{tmp_path / 'bag'}")
    assert "/xtion/rgb/image_raw (sensor_msgs/msg/Image)" in str(err.value)
    _write_ros2(tmp_path / "noinfo", 1, with_info=False)
    with pytest.raises(SourceError, match="info topic"):
        open_source(f"rosbag:{tmp_path / 'noinfo'}", **TIAGO)
    with pytest.raises(SourceError, match="not a readable ROS bag"):
        open_source(f"rosbag:{tmp_path / 'absent.bag'}")
    (tmp_path / "junk.bag").write_bytes(b"#ROSBAG V2.0\n garbage")
    with pytest.raises(SourceError, match=r"junk\.bag"):
        open_source(f"rosbag:{tmp_path / 'junk.bag'}")
