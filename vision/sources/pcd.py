"""Read PCL ``.pcd`` files (organised or not) (ASCII, binary, binary_compressed) into an :class:`RGBDFrame`.

PCL's organised clouds (640x480 from a Kinect/Xtion or a stereo rig) keep one point per pixel, NaN where
the sensor saw nothing, so they carry the image structure the pipeline needs. A PCD file, however, has
no intrinsics: we estimate a pinhole model by least squares (u against x/z, v against y/z over the valid
points) so that ``frame.points()`` reproduces the file's points and pixels stay aligned with 3-D points.
The fit residual is reported in ``metadata["pinhole_rms_px"]`` and the file's own points are kept in
``metadata["points"]`` for consumers that want them exactly.

``binary_compressed`` data is LZF-compressed (liblzf, as PCL writes it) and laid out field after field
(structure of arrays). No LZF package is installed, so :func:`lzf_decompress` is a small loop.
"""

from __future__ import annotations

import logging
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from vision.frame import CameraIntrinsics, RGBDFrame

log = logging.getLogger(__name__)

_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4"}
_TYPES.update({("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4", ("U", 8): "<u8", ("I", 8): "<i8"})
_MAX_HEADER_LINES = 64
_MAX_POINTS = 4096 * 4096
# A file bigger than this is refused before it is read: a 4096x4096 binary x y z rgb cloud is 256 MiB,
# and a spec such as pcd:/dev/zero must not grow a node's memory without bound (issue 17, F11).
MAX_FILE_BYTES = 512 * 1024 * 1024
_MAX_COUNT = 4096  # values per field and point; PCL's largest descriptors (FPFH 33, VFH 308) fit
# Widths an unorganised (HEIGHT 1) cloud of exactly w*h points is tried as, before it is projected.
_SENSOR_WIDTHS = ((640, 480), (320, 240), (1280, 960), (1280, 1024), (512, 424), (1920, 1080))


class PCDError(ValueError):
    """A PCD file cannot be read as an organised RGB-D frame; the message names the file and the problem."""


@dataclass(frozen=True)
class PCDHeader:
    fields: tuple[str, ...]
    sizes: tuple[int, ...]
    types: tuple[str, ...]
    counts: tuple[int, ...]
    width: int
    height: int
    points: int
    data: str

    def dtype(self) -> np.dtype:
        """The record layout of one point (all fields, including padding fields named ``_``)."""
        parts = []
        for i, (name, size, kind, count) in enumerate(
            zip(self.fields, self.sizes, self.types, self.counts, strict=False)
        ):
            base = _TYPES[(kind, size)]
            parts.append((f"{name}__{i}", base, (count,)) if count > 1 else (f"{name}__{i}", base))
        return np.dtype(parts)


def read_pcd(path: str | Path) -> RGBDFrame:
    """Read a PCD file (fields x y z, optionally rgb/rgba and label) as an RGB-D frame.

    An organised cloud maps point to pixel directly. An unorganised one (HEIGHT 1) is first tried as a
    sensor image stored flat (640x480, ...: kept when its points fit a pinhole camera); otherwise it is
    projected through an assumed 525-pixel pinhole into a virtual image (nearest point per pixel), and
    ``metadata["virtual_pixels"]`` says that its pixel boxes are not a real camera's. A ``label`` field
    is kept as ``metadata["labels"]`` (int64, image-shaped) for scoring.
    """
    path = Path(path)
    raw = _read_regular(path)
    header, body = _split_header(path, raw)
    _check_size(path, header, len(body))
    records = _decode_body(path, header, body)
    points, rgb, labels = _columns(path, header, records)
    if header.height == 1:
        flat_labels = None if labels is None else labels[0]
        return _unorganised_frame(path, points[0], None if rgb is None else rgb[0], flat_labels)
    return _to_frame(path, points, rgb, labels)


def _read_regular(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES: never a device, a pipe or a directory."""
    try:
        info = path.stat()
    except OSError as exc:
        raise PCDError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(info.st_mode):
        raise PCDError(f"{path}: not a regular file (a device, pipe or directory is never read)")
    if info.st_size > MAX_FILE_BYTES:
        raise PCDError(f"{path}: {info.st_size} bytes, more than the {MAX_FILE_BYTES} a PCD may have")
    try:
        with path.open("rb") as handle:
            return handle.read(MAX_FILE_BYTES + 1)[:MAX_FILE_BYTES]
    except OSError as exc:
        raise PCDError(f"{path}: cannot read ({exc.strerror or exc})") from None


def _check_size(path: Path, header: PCDHeader, body_bytes: int) -> None:
    """The header must describe data that can be in the file: refuse before allocating anything."""
    itemsize = sum(s * c for s, c in zip(header.sizes, header.counts, strict=False))
    need = header.points * itemsize
    if header.data == "binary" and need > body_bytes:
        raise PCDError(
            f"{path}: truncated binary data ({body_bytes} of {need} bytes for {header.points} points)"
        )
    if header.data == "ascii" and header.points * sum(header.counts) * 2 > body_bytes + 1:
        raise PCDError(f"{path}: truncated ASCII data ({body_bytes} bytes for {header.points} points)")
    if header.data == "binary_compressed" and need > MAX_FILE_BYTES:
        raise PCDError(f"{path}: {header.points} points of {itemsize} bytes exceed the size limit")


def lzf_decompress(data: bytes | memoryview, expected: int) -> bytes:
    """Decompress liblzf data into exactly ``expected`` bytes; ValueError if the stream is corrupt.

    Each control byte c is either a literal run (c < 32: copy c+1 bytes) or a back-reference of
    length (c >> 5) + 2 (extended by a byte when the 3-bit length is 7) at distance ((c & 31) << 8) +
    next + 1. Overlapping references repeat the pattern, which slicing handles by doubling.
    """
    src = bytes(data)
    out = bytearray()
    i, n = 0, len(src)
    while i < n:
        ctrl = src[i]
        i += 1
        if ctrl < 32:
            end = i + ctrl + 1
            if end > n:
                raise ValueError("literal run past the end of the compressed data")
            out += src[i:end]
            i = end
            continue
        length = ctrl >> 5
        if length == 7:
            if i >= n:
                raise ValueError("truncated back-reference")
            length += src[i]
            i += 1
        if i >= n:
            raise ValueError("truncated back-reference")
        ref = len(out) - ((ctrl & 0x1F) << 8) - src[i] - 1
        i += 1
        length += 2
        if ref < 0:
            raise ValueError("back-reference before the start of the output")
        chunk = out[ref : ref + length]
        while len(chunk) < length:  # overlapping copy: the pattern repeats
            chunk += chunk[: length - len(chunk)]
        out += chunk
        if len(out) > expected:
            break
    if len(out) != expected:
        raise ValueError(f"decompressed to {len(out)} bytes, header says {expected}")
    return bytes(out)


def _split_header(path: Path, raw: bytes) -> tuple[PCDHeader, bytes]:
    entries: dict[str, list[str]] = {}
    pos = 0
    for _ in range(_MAX_HEADER_LINES):
        end = raw.find(b"\n", pos)
        if end < 0:
            raise PCDError(f"{path}: header ends before the DATA line (truncated or not a PCD file)")
        line = raw[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        entries[key.upper()] = values
        if key.upper() == "DATA":
            return _parse_header(path, entries), raw[pos:]
    raise PCDError(f"{path}: no DATA line in the first {_MAX_HEADER_LINES} lines (not a PCD file)")


def _parse_header(path: Path, entries: dict[str, list[str]]) -> PCDHeader:
    try:
        fields = tuple(entries["FIELDS"])
        sizes = tuple(int(s) for s in entries["SIZE"])
        types = tuple(t.upper() for t in entries["TYPE"])
        counts = tuple(int(c) for c in entries.get("COUNT", ["1"] * len(fields)))
        if any(not 1 <= c <= _MAX_COUNT for c in counts):
            raise ValueError(f"COUNT {' '.join(entries['COUNT'])}: each must be 1..{_MAX_COUNT}")
        width, height = int(entries["WIDTH"][0]), int(entries["HEIGHT"][0])
        points = int(entries.get("POINTS", [str(width * height)])[0])
        data = entries["DATA"][0].lower()
    except (KeyError, IndexError, ValueError) as exc:
        raise PCDError(f"{path}: malformed header ({type(exc).__name__}: {exc})") from None
    if not (len(fields) == len(sizes) == len(types) == len(counts)):
        raise PCDError(f"{path}: FIELDS, SIZE, TYPE and COUNT have different lengths")
    for kind, size in zip(types, sizes, strict=False):
        if (kind, size) not in _TYPES:
            raise PCDError(f"{path}: unsupported field type {kind}{size}")
    if data not in ("ascii", "binary", "binary_compressed"):
        raise PCDError(f"{path}: unknown DATA encoding {data!r}")
    for name in ("x", "y", "z"):
        if name not in fields:
            raise PCDError(f"{path}: no {name} field (fields: {' '.join(fields)})")
    if height < 1 or width <= 0 or width * height != points or points > _MAX_POINTS:
        raise PCDError(f"{path}: WIDTH {width} x HEIGHT {height} does not match POINTS {points}")
    return PCDHeader(fields, sizes, types, counts, width, height, points, data)


def _decode_body(path: Path, header: PCDHeader, body: bytes) -> np.ndarray:
    dtype = header.dtype()
    n = header.points
    if header.data == "ascii":
        return _decode_ascii(path, header, body)
    if header.data == "binary":
        if len(body) < n * dtype.itemsize:
            raise PCDError(f"{path}: truncated binary data ({len(body)} of {n * dtype.itemsize} bytes)")
        return np.frombuffer(body, dtype=dtype, count=n)
    if len(body) < 8:
        raise PCDError(f"{path}: truncated compressed data (no size words)")
    packed, unpacked = (int(v) for v in np.frombuffer(body[:8], dtype="<u4"))
    if unpacked != n * dtype.itemsize:
        raise PCDError(
            f"{path}: compressed block says {unpacked} bytes, {n} points need {n * dtype.itemsize}"
        )
    if len(body) < 8 + packed:
        raise PCDError(f"{path}: truncated compressed data ({len(body) - 8} of {packed} bytes)")
    try:
        plain = lzf_decompress(memoryview(body)[8 : 8 + packed], unpacked)
    except ValueError as exc:
        raise PCDError(f"{path}: corrupt compressed data ({exc})") from None
    # binary_compressed stores each field contiguously (all x, then all y, ...): rebuild the records.
    records = np.empty(n, dtype=dtype)
    offset = 0
    for name, kind, size, count in zip(
        dtype.names or (), header.types, header.sizes, header.counts, strict=False
    ):
        column = np.frombuffer(plain, dtype=_TYPES[(kind, size)], count=n * count, offset=offset)
        records[name] = column.reshape(records[name].shape)
        offset += n * count * size
    return records


def _decode_ascii(path: Path, header: PCDHeader, body: bytes) -> np.ndarray:
    dtype = header.dtype()
    width = sum(header.counts)
    text = body.decode("ascii", errors="replace").replace("nan", "NaN")
    try:
        values = np.array(text.split(), dtype=np.float64)
    except ValueError as exc:
        raise PCDError(f"{path}: unreadable ASCII data ({exc})") from None
    if values.size < header.points * width:
        raise PCDError(f"{path}: truncated ASCII data ({values.size // width} of {header.points} points)")
    table = values[: header.points * width].reshape(header.points, width)
    records = np.empty(header.points, dtype=dtype)
    col = 0
    for name, kind, size, count in zip(
        dtype.names or (), header.types, header.sizes, header.counts, strict=False
    ):
        chunk = table[:, col : col + count]
        if name.startswith(("rgb__", "rgba__")) and kind == "F":
            # PCL writes packed rgb floats in ASCII as their integer bit pattern.
            chunk = chunk.astype(np.uint32).view(np.float32)
        records[name] = chunk.reshape(records[name].shape).astype(_TYPES[(kind, size)])
        col += count
    return records


def _columns(
    path: Path, header: PCDHeader, records: np.ndarray
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8] | None, npt.NDArray[np.int64] | None]:
    def field(name: str) -> np.ndarray:
        column = records[f"{name}__{header.fields.index(name)}"]
        return column if column.ndim == 1 else column[:, 0]

    points = np.stack([field(c).astype(np.float32) for c in ("x", "y", "z")], axis=-1)
    rgb = None
    for name in ("rgb", "rgba"):
        if name in header.fields:
            packed = np.ascontiguousarray(field(name)).view(np.uint32)
            rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1).astype(
                np.uint8
            )
            break
    labels = None
    if "label" in header.fields:
        labels = field("label").astype(np.int64).reshape(header.height, header.width)
    return (
        points.reshape(header.height, header.width, 3),
        None if rgb is None else rgb.reshape(header.height, header.width, 3),
        labels,
    )


def _unorganised_frame(
    path: Path,
    points: npt.NDArray[np.float32],
    rgb: npt.NDArray[np.uint8] | None,
    labels: npt.NDArray[np.int64] | None,
) -> RGBDFrame:
    """A HEIGHT 1 cloud: a flat-stored sensor image when its points fit a pinhole, else a projection."""
    n = len(points)
    for w, h in _SENSOR_WIDTHS:
        if w * h != n:
            continue
        grid = points.reshape(h, w, 3)
        valid = np.isfinite(grid).all(axis=-1) & (grid[..., 2] > 0)
        if valid.sum() >= 10 and estimate_intrinsics(grid, valid)[1] < 0.5:
            frame = _to_frame(
                path,
                grid,
                None if rgb is None else rgb.reshape(h, w, 3),
                None if labels is None else labels.reshape(h, w),
            )
            frame.metadata["notes"] = [f"unorganised cloud stored flat: read as a {w}x{h} image"]
            return frame
    return _projected_frame(path, points, rgb, labels)


def _projected_frame(
    path: Path,
    points: npt.NDArray[np.float32],
    rgb: npt.NDArray[np.uint8] | None,
    labels: npt.NDArray[np.int64] | None,
) -> RGBDFrame:
    """Z-buffer the points through a virtual 525-pixel pinhole sized to their extent (nearest wins)."""
    valid = np.isfinite(points).all(axis=-1) & (points[:, 2] > 0.05)
    if valid.sum() < 10:
        raise PCDError(f"{path}: fewer than 10 valid points in front of the camera")
    p = points[valid]
    f = CameraIntrinsics.default().fx
    (u, phase_u), (v, phase_v) = _dephase(f * p[:, 0] / p[:, 2]), _dephase(f * p[:, 1] / p[:, 2])
    lo_u, lo_v = np.floor(u.min()), np.floor(v.min())
    w, h = int(u.max() - lo_u) + 2, int(v.max() - lo_v) + 2
    if w * h > _MAX_POINTS:
        raise PCDError(f"{path}: the unorganised cloud spans {w}x{h} pixels of a 525 px camera: too wide")
    k = CameraIntrinsics(w, h, f, f, float(-lo_u - phase_u), float(-lo_v - phase_v))
    col, row = np.rint(u - lo_u).astype(np.int64), np.rint(v - lo_v).astype(np.int64)
    order = np.argsort(-p[:, 2])  # far first: the nearest point of a pixel is written last and wins
    pixel = row[order] * w + col[order]
    depth = np.full(h * w, np.nan, np.float32)
    depth[pixel] = p[order, 2]
    color = np.full((h * w, 3), 128, np.uint8)
    if rgb is not None:
        color[pixel] = rgb[valid][order]
    metadata: dict[str, object] = {"source": str(path), "virtual_pixels": True, "pinhole_rms_px": 0.0}
    metadata["notes"] = [f"unorganised cloud: projected into a virtual {w}x{h} image (525 px pinhole)"]
    if labels is not None:
        image = np.zeros(h * w, np.int64)
        image[pixel] = labels[valid][order]
        metadata["labels"] = image.reshape(h, w)
    return RGBDFrame(color.reshape(h, w, 3), depth.reshape(h, w), k, 0.0, path.stem, metadata)


def _dephase(coord: npt.NDArray[np.float32]) -> tuple[npt.NDArray[np.float64], float]:
    """Shift pixel coordinates by their common sub-pixel phase (circular mean of the fractions).

    A sensor cloud stored flat lands on a regular grid; with its true centre at x.5 plain rounding
    puts half the points on ties, two per pixel and holes between (87 k of 195 k pixels of an mOSD scene).
    """
    angle = 2.0 * np.pi * coord.astype(np.float64)
    phase = float(np.arctan2(np.sin(angle).mean(), np.cos(angle).mean()) / (2.0 * np.pi))
    return coord.astype(np.float64) - phase, phase


def _to_frame(
    path: Path,
    points: npt.NDArray[np.float32],
    rgb: npt.NDArray[np.uint8] | None,
    labels: npt.NDArray[np.int64] | None = None,
) -> RGBDFrame:
    h, w = points.shape[:2]
    valid = np.isfinite(points).all(axis=-1) & (points[..., 2] > 0)
    if valid.sum() < 10:
        raise PCDError(f"{path}: fewer than 10 valid points in front of the camera")
    intrinsics, rms = estimate_intrinsics(points, valid)
    depth = np.where(valid, points[..., 2], np.nan).astype(np.float32)
    color = rgb if rgb is not None else np.full((h, w, 3), 128, np.uint8)
    metadata: dict[str, object] = {"source": str(path), "points": points, "pinhole_rms_px": rms}
    if labels is not None:
        metadata["labels"] = labels
    if rms > 1.0:
        log.warning("%s: points fit a pinhole camera only to %.2f px RMS", path, rms)
    return RGBDFrame(color, depth, intrinsics, stamp=0.0, frame_id=path.stem, metadata=metadata)


def estimate_intrinsics(
    points: npt.NDArray[np.float32], valid: npt.NDArray[np.bool_]
) -> tuple[CameraIntrinsics, float]:
    """Least-squares pinhole fit of an organised cloud: u = fx·x/z + cx, v = fy·y/z + cy; and its RMS (px)."""
    h, w = valid.shape
    v, u = np.nonzero(valid)
    p = points[v, u].astype(np.float64)
    fits, residuals = [], []
    for pixel, ratio in ((u, p[:, 0] / p[:, 2]), (v, p[:, 1] / p[:, 2])):
        design = np.stack([ratio, np.ones_like(ratio)], axis=1)
        coef, *_ = np.linalg.lstsq(design, pixel.astype(np.float64), rcond=None)
        fits.append(coef)
        residuals.append(pixel - design @ coef)
    (fx, cx), (fy, cy) = fits
    if not (fx > 0 and fy > 0):
        # A degenerate fit (a flat fronto-parallel cloud of one column, say): fall back to the head camera.
        return CameraIntrinsics.default(), float("inf")
    rms = float(np.sqrt(np.mean(np.concatenate(residuals) ** 2)))
    return CameraIntrinsics(w, h, float(fx), float(fy), float(cx), float(cy)), rms
