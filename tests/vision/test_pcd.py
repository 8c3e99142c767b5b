"""Reading organised PCD files: the real captures, all three encodings, LZF, and broken files."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from vision.frame import CameraIntrinsics
from vision.sources.pcd import PCDError, lzf_decompress, read_pcd

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "pcl"
REAL = ["table_scene_mug_stereo_textured.pcd", "milk_cartoon_all_small_clorox.pcd"]


def _organised_cloud(w: int = 32, h: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Points of a tilted plane seen by a pinhole camera (fx = fy = 50), with a NaN hole; and colours."""
    k = CameraIntrinsics(w, h, 50.0, 50.0, (w - 1) / 2, (h - 1) / 2)
    v, u = np.indices((h, w), dtype=np.float32)
    z = 1.0 + 0.01 * v
    pts = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=-1).astype(np.float32)
    pts[3:6, 4:9] = np.nan
    rgb = np.stack([u * 7 % 256, v * 9 % 256, (u + v) % 256], axis=-1).astype(np.uint8)
    return pts, rgb


def _header(w: int, h: int, data: str, rgb_type: str = "F", field: str = "rgb") -> bytes:
    return (
        f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z {field}\nSIZE 4 4 4 4\nTYPE F F F {rgb_type}\n"
        "COUNT 1 1 1 1\n"
        f"WIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {w * h}\nDATA {data}\n"
    ).encode()


def _packed(rgb: np.ndarray) -> np.ndarray:
    r, g, b = (rgb[..., i].astype(np.uint32) for i in range(3))
    return ((r << 16) | (g << 8) | b).reshape(-1)


def _lzf_literal(data: bytes) -> bytes:
    """A valid LZF stream made of literal runs only (what a compressor emits for incompressible data)."""
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i : i + 32]
        out += bytes([len(chunk) - 1]) + chunk
    return bytes(out)


def _write(path: Path, data: str, pts: np.ndarray, rgb: np.ndarray) -> Path:
    h, w = pts.shape[:2]
    flat = pts.reshape(-1, 3)
    colour = _packed(rgb)
    if data == "ascii":
        rows = [f"{x} {y} {z} {c}" for (x, y, z), c in zip(flat.tolist(), colour.tolist(), strict=False)]
        path.write_bytes(_header(w, h, "ascii", "U", "rgba") + ("\n".join(rows) + "\n").encode())
    elif data == "binary":
        rec = np.zeros(w * h, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
        rec["x"], rec["y"], rec["z"], rec["rgb"] = flat[:, 0], flat[:, 1], flat[:, 2], colour
        path.write_bytes(_header(w, h, "binary") + rec.tobytes())
    else:
        plain = b"".join(
            [flat[:, i].astype("<f4").tobytes() for i in range(3)] + [colour.astype("<u4").tobytes()]
        )
        packed = _lzf_literal(plain)
        path.write_bytes(
            _header(w, h, "binary_compressed") + struct.pack("<II", len(packed), len(plain)) + packed
        )
    return path


@pytest.mark.parametrize("name", REAL)
def test_real_captures_load_organised(name: str) -> None:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"real PCD captures not found at {DATA} (../shared/data/pcl)")
    frame = read_pcd(path)
    assert frame.shape == (480, 640)
    assert np.isnan(frame.depth).any() and np.isfinite(frame.depth).mean() > 0.5
    rms = frame.metadata["pinhole_rms_px"]
    original = frame.metadata["points"]
    assert isinstance(rms, float) and rms < 0.5
    assert isinstance(original, np.ndarray)
    assert original.shape == (480, 640, 3)
    np.testing.assert_allclose(frame.points(), original, atol=1e-3, equal_nan=True)
    assert frame.color.std() > 10  # real colours, not a placeholder


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
def test_encodings_round_trip(tmp_path: Path, data: str) -> None:
    pts, rgb = _organised_cloud()
    frame = read_pcd(_write(tmp_path / f"c_{data}.pcd", data, pts, rgb))
    assert frame.shape == (24, 32)
    assert frame.intrinsics.fx == pytest.approx(50.0, rel=1e-4)
    assert frame.intrinsics.cx == pytest.approx(15.5, abs=1e-3)
    np.testing.assert_allclose(frame.depth, pts[..., 2], rtol=1e-6, equal_nan=True)
    valid = np.isfinite(pts[..., 2])
    np.testing.assert_array_equal(frame.color[valid], rgb[valid])
    np.testing.assert_allclose(frame.points(), pts, atol=1e-5, equal_nan=True)


def test_lzf_back_references_repeat_patterns() -> None:
    # literal "abc", then a back-reference of length 5 at distance 3 (overlapping: "abcab")
    stream = bytes([2]) + b"abc" + bytes([(3 << 5) | 0, 2])
    assert lzf_decompress(stream, 8) == b"abcabcab"
    # a long reference: length code 7 plus an extra byte
    stream = bytes([0]) + b"z" + bytes([(7 << 5) | 0, 3, 0])
    assert lzf_decompress(stream, 1 + 7 + 3 + 2) == b"z" * 13


def test_lzf_rejects_corrupt_streams() -> None:
    with pytest.raises(ValueError, match="before the start"):
        lzf_decompress(bytes([(1 << 5) | 0, 9]), 3)
    with pytest.raises(ValueError, match="past the end"):
        lzf_decompress(bytes([10]) + b"ab", 11)
    with pytest.raises(ValueError, match="header says"):
        lzf_decompress(bytes([1]) + b"ab", 5)


def test_truncated_binary_names_file_and_problem(tmp_path: Path) -> None:
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "t.pcd", "binary", pts, rgb)
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(PCDError, match=r"t\.pcd: truncated binary data"):
        read_pcd(path)


def test_corrupt_compressed_data(tmp_path: Path) -> None:
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "c.pcd", "binary_compressed", pts, rgb)
    raw = bytearray(path.read_bytes())
    start = raw.index(b"DATA binary_compressed\n") + len("DATA binary_compressed\n") + 8
    raw[start] = 0xFF  # a back-reference far before the start of the output
    path.write_bytes(bytes(raw))
    with pytest.raises(PCDError, match=r"c\.pcd: corrupt compressed data"):
        read_pcd(path)
    path.write_bytes(bytes(raw[: start + 10]))
    with pytest.raises(PCDError, match="truncated compressed data"):
        read_pcd(path)


def test_unorganised_cloud_is_projected(tmp_path: Path) -> None:
    """A HEIGHT 1 cloud is no longer refused: it is z-buffered into a virtual image and says so."""
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "u.pcd", "binary", pts, rgb)
    raw = path.read_bytes().replace(b"WIDTH 32\nHEIGHT 24", b"WIDTH 768\nHEIGHT 1")
    path.write_bytes(raw)
    frame = read_pcd(path)
    assert frame.metadata["virtual_pixels"] is True
    assert np.isfinite(frame.depth).sum() > 0.8 * np.isfinite(pts[..., 2]).sum()
    valid = np.isfinite(frame.depth)
    back = frame.points()[valid]
    # Every projected pixel holds one of the file's points (to a pixel's rounding).
    nearest = np.abs(back[:, None, 2] - pts[np.isfinite(pts[..., 2])][None, :, 2]).min(axis=1)
    assert nearest.max() < 1e-6


def test_flat_stored_sensor_image_is_reshaped(tmp_path: Path) -> None:
    """640x480 points stored with HEIGHT 1 that fit a pinhole are read back as the organised image."""
    k = CameraIntrinsics.default()
    v, u = np.indices((480, 640), dtype=np.float32)
    z = 1.0 + 0.001 * v
    pts = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=-1).astype(np.float32)
    rgb = np.zeros((480, 640, 3), np.uint8)
    path = _write(tmp_path / "flat.pcd", "binary", pts, rgb)
    path.write_bytes(path.read_bytes().replace(b"WIDTH 640\nHEIGHT 480", b"WIDTH 307200\nHEIGHT 1"))
    frame = read_pcd(path)
    assert frame.shape == (480, 640) and "virtual_pixels" not in frame.metadata
    assert abs(frame.intrinsics.fx - 525.0) < 0.1


def test_device_file_is_refused_without_reading(tmp_path: Path) -> None:
    """F11: pcd:/dev/zero grew memory without bound; only regular files are read."""
    for path in (Path("/dev/zero"), tmp_path):
        if not path.exists():
            continue
        with pytest.raises(PCDError, match="not a regular file") as info:
            read_pcd(path)
        assert str(path) in str(info.value)


def test_file_over_the_size_cap_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import vision.sources.pcd as pcd

    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "big.pcd", "binary", pts, rgb)
    monkeypatch.setattr(pcd, "MAX_FILE_BYTES", 1000)
    with pytest.raises(PCDError, match="more than the 1000") as info:
        read_pcd(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("data", ["binary", "binary_compressed", "ascii"])
def test_huge_count_names_the_file(tmp_path: Path, data: str) -> None:
    """F11: COUNT 1 1 1000000000 gave an error without the file name; now a PCDError naming it."""
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "count.pcd", data, pts, rgb)
    path.write_bytes(path.read_bytes().replace(b"COUNT 1 1 1 1", b"COUNT 1 1 1000000000 1"))
    with pytest.raises(PCDError, match="COUNT") as info:
        read_pcd(path)
    assert str(path) in str(info.value)


def test_header_larger_than_the_file_is_refused(tmp_path: Path) -> None:
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "lie.pcd", "binary", pts, rgb)
    raw = path.read_bytes().replace(b"WIDTH 32\nHEIGHT 24", b"WIDTH 3200\nHEIGHT 2400")
    path.write_bytes(raw.replace(b"POINTS 768", b"POINTS 7680000"))
    with pytest.raises(PCDError, match="truncated binary data") as info:
        read_pcd(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"hello world\n" * 70, "no DATA line"),
        (b"", "header ends"),
        (b"FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 2\nDATA binary\n", "no z field"),
        (
            b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nPOINTS 9\nDATA binary\n",
            "does not match",
        ),
        (b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nDATA binary\n", "different lengths"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nDATA zip\n", "unknown DATA"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH two\nHEIGHT 2\nDATA binary\n", "malformed header"),
    ],
)
def test_bad_headers(tmp_path: Path, content: bytes, problem: str) -> None:
    path = tmp_path / "bad.pcd"
    path.write_bytes(content)
    with pytest.raises(PCDError, match=problem) as info:
        read_pcd(path)
    assert str(path) in str(info.value)


def test_missing_file_and_no_valid_points(tmp_path: Path) -> None:
    with pytest.raises(PCDError, match="cannot read"):
        read_pcd(tmp_path / "absent.pcd")
    pts, rgb = _organised_cloud()
    path = _write(tmp_path / "nan.pcd", "binary", np.full_like(pts, np.nan), rgb)
    with pytest.raises(PCDError, match="fewer than 10 valid points"):
        read_pcd(path)
