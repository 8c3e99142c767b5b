"""Read organised PCL ``.pcd`` files (ASCII, binary, binary_compressed) into an :class:`RGBDFrame`.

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
    """Read an organised PCD file (fields x y z and optionally rgb/rgba) as an RGB-D frame."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PCDError(f"{path}: cannot read ({exc.strerror or exc})") from None
    header, body = _split_header(path, raw)
    records = _decode_body(path, header, body)
    points, rgb = _columns(path, header, records)
    return _to_frame(path, header, points, rgb)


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
    if height <= 1:
        raise PCDError(f"{path}: cloud is not organised (HEIGHT {height}); an image-shaped cloud is needed")
    if width <= 0 or width * height != points or points > _MAX_POINTS:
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
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8] | None]:
    def field(name: str) -> np.ndarray:
        return records[f"{name}__{header.fields.index(name)}"]

    points = np.stack([field(c).astype(np.float32) for c in ("x", "y", "z")], axis=-1)
    rgb = None
    for name in ("rgb", "rgba"):
        if name in header.fields:
            packed = np.ascontiguousarray(field(name)).view(np.uint32)
            rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1).astype(
                np.uint8
            )
            break
    return points.reshape(header.height, header.width, 3), (
        None if rgb is None else rgb.reshape(header.height, header.width, 3)
    )


def _to_frame(
    path: Path, header: PCDHeader, points: npt.NDArray[np.float32], rgb: npt.NDArray[np.uint8] | None
) -> RGBDFrame:
    h, w = header.height, header.width
    valid = np.isfinite(points).all(axis=-1) & (points[..., 2] > 0)
    if valid.sum() < 10:
        raise PCDError(f"{path}: fewer than 10 valid points in front of the camera")
    intrinsics, rms = estimate_intrinsics(points, valid)
    depth = np.where(valid, points[..., 2], np.nan).astype(np.float32)
    color = rgb if rgb is not None else np.full((h, w, 3), 128, np.uint8)
    metadata: dict[str, object] = {"source": str(path), "points": points, "pinhole_rms_px": rms}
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
