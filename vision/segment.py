"""Table-top segmentation of one organised RGB-D frame (Part et al. Sec. III-C 1; RACE Table 1).

Pass-through ROI → voxel grid → RANSAC plane (largest roughly horizontal one) → 2-D convex hull of the
inliers → prism above the hull → Euclidean clustering → object candidates with full-resolution masks.

Differences from the textbook PCL chain, and why:

* Before the voxel grid the organised cloud is subsampled by a pixel stride (default 3 at a 525-pixel
  focal length, 640×480; scaled with the focal length, so 1 at 320×240). At 0.6–1.2 m a 640×480 pixel
  covers 1–2 mm, so every 1 cm voxel still gets points, and the voxel grid costs a ninth.
* The hull is computed with scipy in the plane's own 2-D coordinates: Open3D's hull is 3-D (qhull fails or
  is degenerate on coplanar points) and Open3D has no point-in-polygon test; the 2-D hull's half-planes give
  a vectorised inside test and a distance to the table edge.
* Points just *outside* the hull (within ``reach_margin``) are clustered too. A cluster that continues
  outside the table is a hand or arm reaching in (or an object hanging over the edge): it is flagged
  ``reaches_outside`` and only its part above the table becomes the candidate.
* Clusters are mapped back to full-resolution pixels (nearest voxel point within ``mask_radius``) so the
  candidate carries a pixel mask aligned with the colour image.

Every failure mode is a :class:`SegmentResult` with a status; :func:`segment` never raises.
"""

from __future__ import annotations

import enum
import functools
import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt
import open3d as o3d
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

from vision.depth_noise import KINECT
from vision.frame import RGBDFrame
from vision.normals import normal_planes

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]


class SegmentStatus(enum.Enum):
    OK = "ok"
    EMPTY = "empty"  # no pixels, or nothing inside the region of interest
    ALL_NAN = "all_nan"  # the depth map has no valid pixel
    NO_PLANE = "no_plane"  # no roughly horizontal plane large enough
    NO_OBJECTS = "no_objects"  # a plane, but nothing on it
    ERROR = "error"  # an unexpected failure, logged; the message says what


class Flag(enum.StrEnum):
    TOUCHES_BORDER = "touches_border"  # cut by the image border or the ROI: a partial view
    TOO_SMALL = "too_small"  # fewer voxels than min_cluster_size
    TOO_LARGE = "too_large"  # more voxels than max_cluster_size
    REACHES_OUTSIDE = "reaches_outside"  # continues beyond the table hull: a hand/arm reaching in
    ATTACHED = "attached"  # a tracked object merged with something else in its cluster (a hand holding it)


@dataclass(frozen=True)
class SegmentConfig:
    """Parameters; defaults follow RACE Table 1 where the paper gives them."""

    roi_min: tuple[float, float, float] = (-1.5, -1.5, 0.2)  # pass-through box, camera frame, metres
    roi_max: tuple[float, float, float] = (1.5, 1.5, 1.6)
    stride: int = 3  # organised subsampling before the voxel grid at fx = reference_fx (1 = every pixel)
    reference_fx: float = 525.0  # the focal length (pixels) ``stride`` is for; other cameras scale it
    max_points: int = 400_000  # larger clouds get a larger stride (and the result says so)
    voxel_size: float = 0.01
    plane_distance: float = 0.012  # RANSAC inlier threshold
    ransac_iterations: int = 200
    # RANSAC scores hypotheses on a random subset of this many voxels: the winner is only a seed (its inliers
    # are re-selected among all voxels and the plane refit to them), so 2000 give the same figures as 4000
    # (mOSD, PCL, synthetic showings) at half the RANSAC cost.
    ransac_points: int = 2000
    hull_points: int = 1500  # the hull is computed on at most this many inliers (a subset keeps the edges)
    max_plane_tries: int = 3  # planes tried, largest first, until a roughly horizontal one
    camera_pitch_deg: float = 35.0  # how far the head camera looks down; sets "up" in the camera frame
    max_tilt_deg: float = 30.0  # a "roughly horizontal" plane's normal is within this of up
    min_plane_points: int = 300  # voxels
    # Heights above the plane are judged against the depth noise sigma(z) = a + b (z - z0)^2 (the Kinect
    # model of Nguyen et al. 2012, also the synthetic sensor's): RACE's fixed 1 cm prism floor misses
    # objects under 1.5 cm (scissors lying flat) yet lets far, noisy floor through.
    depth_noise: tuple[float, float, float] = KINECT.as_tuple()  # a, b, z0 (vision.depth_noise)
    prism_min: float = 0.005  # the prism starts at max(prism_min, prism_sigmas * sigma(z))
    prism_sigmas: float = 3.0
    prism_max: float = 0.6
    mask_min_height: float = 0.004  # pixels join a cluster's mask from max(this, 2 sigma(z)) up
    min_object_height: float = 0.008  # a cluster lower than max(this, 5 sigma(z)) is plane noise
    object_sigmas: float = 5.0
    reach_margin: float = 0.12  # points this far outside the hull are clustered too (hand/arm test)
    reach_min_points: int = 8  # voxels outside the hull that make a cluster reach outside
    cluster_tolerance: float = 0.03
    min_cluster_size: int = 10
    max_cluster_size: int = 10_000
    mask_radius: float = 0.012  # full-res pixel joins a cluster within this of one of its voxels
    morphology: int = 2  # closing radius of the masks, pixels (then holes are filled: a plate's inside)
    border_px: int = 2
    # Splitting a cluster into the objects that touch, stand on or hide each other (docs/VISION.md):
    # cut where neighbouring pixels jump in depth or meet at a concave crease, then connected components.
    split: bool = True
    split_stride: int = 2  # pixel stride of the edge image (at fx = reference_fx)
    split_smooth: int = 5  # box filter (strided pixels) of the points the normals come from
    depth_jump: float = 0.02  # a step of more than this + depth_jump_z * z^2 (metres) between neighbours
    depth_jump_z: float = 0.01
    concavity: float = 0.1  # cut when (n_a - n_b) . (p_a - p_b) / |p_a - p_b| < -concavity
    # Crease lines widened by this many strided pixels close their gaps where a crease meets the outline
    # (mOSD: per part 0.905 -> 0.912), but cut a hand-held object into pieces that pass for objects
    # (docs/VISION.md): off by default.
    cut_dilate: int = 0
    min_part_pixels: int = 60  # strided pixels a split part needs to stand alone (else it joins a neighbour)
    part_ground: float = 0.02  # a part whose lowest voxel is this close to the table stands on it
    part_small_voxels: int = 60  # a part off the table smaller than this and ...
    part_inner_share: float = 0.5  # a container's inner wall is smaller than the container's outside
    part_small_share: float = 0.15  # ... than this share of its neighbour is a piece of it (cap, handle)


@dataclass
class Plane:
    coefficients: tuple[float, float, float, float]  # n·p + d = 0, n unit, camera on the positive side
    inliers: int  # voxels
    hull: FloatArray  # (K, 3) hull vertices in camera coordinates, in order


@dataclass
class Candidate:
    """One object candidate: voxel points (camera frame) and its full-resolution pixel mask."""

    points: FloatArray  # (N, 3) voxel centroids above the table
    colors: FloatArray  # (N, 3) RGB in [0, 1]
    mask: BoolArray  # (H, W)
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 (inclusive-exclusive) in pixels
    centroid: tuple[float, float, float]
    flags: frozenset[Flag] = frozenset()
    # voxels of the cluster outside the table hull: the arm of a hand reaching in
    outside_points: FloatArray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    # The geometric parts the object was joined from (:func:`_rejoin`: a mug's inside and handle, a
    # pot's handles), full-resolution masks covering ``mask``; empty when the object is one part.
    parts: tuple[BoolArray, ...] = ()

    @property
    def usable(self) -> bool:
        return not (self.flags & {Flag.TOO_SMALL, Flag.TOO_LARGE})

    @property
    def point_count(self) -> int:
        return int(np.count_nonzero(self.mask))


@dataclass
class SegmentResult:
    status: SegmentStatus
    message: str = ""
    plane: Plane | None = None
    candidates: list[Candidate] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    above: FloatArray = field(default_factory=lambda: np.zeros((0, 3), np.float32))  # voxels above plane
    above_colors: FloatArray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    voxel_count: int = 0
    counts: dict[str, int] = field(default_factory=dict)  # points entering each stage (for points/s)
    stride: int = 1
    timings_ms: dict[str, float] = field(default_factory=dict)
    cpu_ms: dict[str, float] = field(default_factory=dict)


def backproject(frame: RGBDFrame, box: tuple[int, int, int, int], stride: int = 1) -> FloatArray:
    """Camera points (h, w, 3) of the pixels in box (x0, y0, x1, y1), every ``stride``-th; NaN = missing.

    Only the windows that are needed are back-projected: a full 640x480 cloud costs more than the rest.
    """
    x0, y0, x1, y1 = box
    k = frame.intrinsics
    z = frame.depth[y0:y1:stride, x0:x1:stride]
    u = (np.arange(x0, x1, stride, dtype=np.float32) - np.float32(k.cx)) / np.float32(k.fx)
    v = (np.arange(y0, y1, stride, dtype=np.float32) - np.float32(k.cy)) / np.float32(k.fy)
    return np.stack([u[None, :] * z, v[:, None] * z, z], axis=-1)


@dataclass
class _Scene:
    """Per-frame data shared between the stages: the frame and its region of interest."""

    frame: RGBDFrame
    lo: FloatArray
    hi: FloatArray

    def rays(self, box: tuple[int, int, int, int]) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Depth (h, w) of a pixel window, the rays' x/z per column and y/z per row, and which pixels are
        valid and inside the ROI: the points are (u z, v z, z), built only where needed."""
        x0, y0, x1, y1 = box
        k = self.frame.intrinsics
        z = self.frame.depth[y0:y1, x0:x1]
        u = (np.arange(x0, x1, dtype=np.float32) - np.float32(k.cx)) / np.float32(k.fx)
        v = (np.arange(y0, y1, dtype=np.float32) - np.float32(k.cy)) / np.float32(k.fy)
        with np.errstate(invalid="ignore"):
            ok = (z >= self.lo[2]) & (z <= self.hi[2])
            x, y = u[None, :] * z, v[:, None] * z
            ok &= (x >= self.lo[0]) & (x <= self.hi[0]) & (y >= self.lo[1]) & (y <= self.hi[1])
        return z, u, v, ok

    def window(self, box: tuple[int, int, int, int], stride: int = 1) -> tuple[FloatArray, BoolArray]:
        """Points of a pixel window and which of them are valid and inside the ROI."""
        pts = backproject(self.frame, box, stride)
        with np.errstate(invalid="ignore"):
            ok = (pts[..., 2] >= self.lo[2]) & (pts[..., 2] <= self.hi[2])
            ok &= (pts[..., 0] >= self.lo[0]) & (pts[..., 0] <= self.hi[0])
            ok &= (pts[..., 1] >= self.lo[1]) & (pts[..., 1] <= self.hi[1])
        return pts, ok


def segment(frame: RGBDFrame, config: SegmentConfig | None = None) -> SegmentResult:
    """Segment the objects on the largest roughly horizontal plane; never raises."""
    config = config or SegmentConfig()
    try:
        return _segment(frame, config)
    except Exception as exc:  # the dialogue must get an answer, never a traceback
        log.exception("segmentation failed")
        return SegmentResult(SegmentStatus.ERROR, f"segmentation failed: {type(exc).__name__}: {exc}")


def _segment(frame: RGBDFrame, config: SegmentConfig) -> SegmentResult:
    timer = StageTimer()
    h, w = frame.shape
    if h * w == 0:
        return SegmentResult(SegmentStatus.EMPTY, "the frame has no pixels")
    if not np.any(frame.depth > 0):  # NaN compares False
        return SegmentResult(SegmentStatus.ALL_NAN, "the depth map has no valid pixel")
    scene = _Scene(frame, np.asarray(config.roi_min, np.float32), np.asarray(config.roi_max, np.float32))
    stride, notes = _stride(h * w, frame.intrinsics.fx, config)
    sub_points, sub_ok = scene.window((0, 0, w, h), stride)
    timer.lap("passthrough")
    voxels, colors = _voxelize(*_pick(frame, sub_points, sub_ok, stride), config.voxel_size)
    timer.lap("voxel")
    result = SegmentResult(SegmentStatus.OK, notes=notes, voxel_count=len(voxels), stride=stride)
    n_in = int(np.count_nonzero(sub_ok))
    result.counts = {"passthrough": h * w, "voxel": n_in, "plane": len(voxels), "hull_prism": len(voxels)}
    if len(voxels) < config.min_plane_points:
        result.status, result.message = SegmentStatus.EMPTY, f"only {len(voxels)} voxels in the region"
        return _finish(result, timer)
    plane_fit = _find_plane(voxels, config)
    timer.lap("plane")
    if plane_fit is None:
        result.status, result.message = SegmentStatus.NO_PLANE, "no roughly horizontal plane found"
        return _finish(result, timer)
    normal, offset, inliers = plane_fit
    basis = _plane_basis(normal)
    try:
        plane_uv = voxels[inliers] @ basis.T
        step = max(1, len(plane_uv) // config.hull_points)
        hull = ConvexHull(plane_uv[::step].astype(np.float64))
    except QhullError:
        result.status, result.message = SegmentStatus.NO_PLANE, "the plane inliers span no area"
        return _finish(result, timer)
    result.plane = Plane(
        (float(normal[0]), float(normal[1]), float(normal[2]), float(offset)),
        int(inliers.sum()),
        _hull_points(hull, basis, normal, offset),
    )
    above, inside = _prism(voxels, normal, offset, basis, hull, config)
    result.above, result.above_colors = voxels[above], colors[above]
    result.counts["cluster"] = len(result.above)
    timer.lap("hull_prism")
    result.candidates = _clusters(scene, result, inside[above], normal, offset, config)
    timer.lap("cluster")
    if config.split:
        table = (normal, offset)
        result.candidates = [p for cand in result.candidates for p in _split(scene, cand, table, config)]
        result.candidates = _join_containers(frame, result.candidates, table, config)
        timer.lap("split")
    if not result.candidates:
        result.status, result.message = SegmentStatus.NO_OBJECTS, "a plane, but nothing on it"
    return _finish(result, timer)


def _finish(result: SegmentResult, timer: StageTimer) -> SegmentResult:
    result.timings_ms, result.cpu_ms = timer.laps, timer.cpu_laps
    return result


def _stride(count: int, fx: float, config: SegmentConfig) -> tuple[int, list[str]]:
    """The pixel stride that keeps the subsampled spacing in metres of ``config.stride`` at reference_fx."""
    stride = max(1, round(config.stride * fx / config.reference_fx))
    if count <= config.max_points * stride * stride:
        return stride, []
    stride = int(np.ceil(np.sqrt(count / config.max_points)))
    return stride, [f"huge cloud: {count} pixels, subsampled with pixel stride {stride}"]


def _pick(
    frame: RGBDFrame, points: FloatArray, ok: BoolArray, stride: int
) -> tuple[FloatArray, npt.NDArray[np.uint8]]:
    """The points of a strided full-frame window where ``ok`` holds, and their pixels' colours, in pixel
    order: ``points[ok]`` and ``color[::stride, ::stride][ok]``, gathered by flat indices (``np.take``
    copies whole rows; boolean indexing of (H, W, 3) arrays costs several times more)."""
    picked = np.flatnonzero(ok)
    rows, cols = np.divmod(picked, ok.shape[1])
    pixels = rows * (stride * frame.shape[1]) + cols * stride
    return np.take(points.reshape(-1, 3), picked, axis=0), np.take(frame.color.reshape(-1, 3), pixels, axis=0)


def _voxelize(pts: FloatArray, rgb: npt.NDArray[np.uint8], voxel: float) -> tuple[FloatArray, FloatArray]:
    if len(pts) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
    cloud.colors = o3d.utility.Vector3dVector(rgb.astype(np.float64) / 255.0)
    down = cloud.voxel_down_sample(voxel)
    return np.asarray(down.points, np.float32), np.asarray(down.colors, np.float32)


def _find_plane(voxels: FloatArray, config: SegmentConfig) -> tuple[FloatArray, float, BoolArray] | None:
    """RANSAC planes, largest first; the first roughly horizontal one with enough inliers wins."""
    pitch = np.radians(config.camera_pitch_deg)
    up = np.array([0.0, -np.cos(pitch), -np.sin(pitch)])  # world up seen from a camera pitched down
    remaining = np.arange(len(voxels))
    cos_max = np.cos(np.radians(config.max_tilt_deg))
    rng = np.random.default_rng(0)
    for _ in range(config.max_plane_tries):
        if len(remaining) < config.min_plane_points:
            return None
        # Score on a random subset: the cost is points x iterations, and the plane is the same.
        sample = remaining
        if len(sample) > config.ransac_points:
            sample = np.sort(rng.choice(remaining, config.ransac_points, replace=False))
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(voxels[sample].astype(np.float64)))
        o3d.utility.random.seed(0)  # reproducible planes
        model, idx = cloud.segment_plane(config.plane_distance, 3, config.ransac_iterations)
        if len(idx) * len(remaining) / len(sample) < config.min_plane_points:
            return None
        normal = np.asarray(model[:3], np.float64)
        scale = float(np.linalg.norm(normal))
        normal, offset = normal / scale, float(model[3]) / scale
        if offset < 0:  # orient the normal towards the camera (the origin): "above" is positive
            normal, offset = -normal, -offset
        if abs(float(normal @ up)) >= cos_max:
            # Re-select the inliers among all voxels (RANSAC saw only the remaining ones), then refine
            # the plane by least squares on them: the RANSAC sample of 3 points is only roughly right.
            dist = np.abs(voxels @ normal.astype(np.float32) + np.float32(offset))
            inliers = dist <= config.plane_distance
            refined, offset = _refine_plane(voxels[inliers], normal)
            dist = np.abs(voxels @ refined + np.float32(offset))
            return refined, offset, dist <= config.plane_distance
        normal32 = normal.astype(np.float32)
        remaining = remaining[
            np.abs(voxels[remaining] @ normal32 + np.float32(offset)) > config.plane_distance
        ]
    return None


def _refine_plane(pts: FloatArray, normal: npt.NDArray[np.float64]) -> tuple[FloatArray, float]:
    centre = pts.mean(axis=0, dtype=np.float64)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    refined = vt[2] if vt[2] @ normal > 0 else -vt[2]
    return refined.astype(np.float32), float(-refined @ centre)


def _plane_basis(normal: FloatArray) -> FloatArray:
    """Two orthonormal in-plane axes (rows) for 2-D plane coordinates."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = _cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = _cross(normal, e1)
    return np.stack([e1, e2]).astype(np.float32)


def _cross(a: npt.NDArray[np.floating], b: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
    """``np.cross`` of two 3-vectors in doubles (the same products and differences), without its
    per-call overhead of ~50 us, which three calls a frame made noticeable."""
    a0, a1, a2 = (float(x) for x in a)
    b0, b1, b2 = (float(x) for x in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _hull_points(hull: ConvexHull, basis: FloatArray, normal: FloatArray, offset: float) -> FloatArray:
    uv = hull.points[hull.vertices].astype(np.float32)
    return (uv @ basis - np.float32(offset) * normal).astype(np.float32)


def hull_distance(uv: npt.NDArray[np.floating], hull: ConvexHull) -> npt.NDArray[np.floating]:
    """Signed distance-like value to a 2-D convex hull: ≤ 0 inside, the largest half-plane excess outside."""
    eq = hull.equations
    return (uv @ eq[:, :2].T + eq[:, 2]).max(axis=1)


def _prism(
    voxels: FloatArray,
    normal: FloatArray,
    offset: float,
    basis: FloatArray,
    hull: ConvexHull,
    config: SegmentConfig,
) -> tuple[BoolArray, BoolArray]:
    """(above, inside): voxels in the height band within reach of the hull, and those inside it."""
    height = voxels @ normal + np.float32(offset)
    floor = noise_floor(voxels[:, 2], config.prism_min, config.prism_sigmas, config)
    band = (height >= floor) & (height <= config.prism_max)
    outside = np.full(len(voxels), np.inf, np.float32)
    outside[band] = hull_distance(voxels[band] @ basis.T, hull)
    return outside <= config.reach_margin, outside <= 0


def _clusters(
    scene: _Scene,
    result: SegmentResult,
    inside: BoolArray,
    normal: FloatArray,
    offset: float,
    config: SegmentConfig,
) -> list[Candidate]:
    """Euclidean clusters of the voxels above the table that have a part inside the hull, with flags."""
    pts, cols = result.above, result.above_colors
    if not inside.any():
        return []
    labels = euclidean_clusters(pts, config.cluster_tolerance)
    height = pts @ normal + np.float32(offset)
    members = [labels == lab for lab in range(labels.max() + 1)]
    keep = [m for m in members if (inside & m).any()]
    keep = [m for m in keep if _tall_enough(pts[inside & m], height[inside & m], config)]
    if not keep:
        return []
    masks = _pixel_masks(scene, [pts[inside & m] for m in keep], normal, offset, config)
    h, w = scene.frame.shape
    roi_lo, roi_hi = np.asarray(config.roi_min), np.asarray(config.roi_max)
    candidates = []
    for member, (mask, bbox) in zip(keep, masks, strict=True):
        own, out = member & inside, member & ~inside
        if bbox is None:
            continue
        flags: set[Flag] = set()
        n = int(own.sum())
        if n < config.min_cluster_size:
            flags.add(Flag.TOO_SMALL)
        if n > config.max_cluster_size:
            flags.add(Flag.TOO_LARGE)
        if int(out.sum()) >= config.reach_min_points:
            flags.add(Flag.REACHES_OUTSIDE)
        b = config.border_px
        near_roi = np.any(pts[own] <= roi_lo + config.voxel_size) or np.any(
            pts[own] >= roi_hi - config.voxel_size
        )
        if bbox[0] <= b or bbox[1] <= b or bbox[2] >= w - b or bbox[3] >= h - b or near_roi:
            flags.add(Flag.TOUCHES_BORDER)
        centroid = pts[own].mean(axis=0)
        candidates.append(
            Candidate(
                pts[own],
                cols[own],
                mask,
                bbox,
                (float(centroid[0]), float(centroid[1]), float(centroid[2])),
                frozenset(flags),
                pts[out],
            )
        )
    return candidates


def _join_containers(
    frame: RGBDFrame, candidates: list[Candidate], table: tuple[FloatArray, float], config: SegmentConfig
) -> list[Candidate]:
    """Join a cluster seen over another's front wall to it when it lies inside that wall's circle.

    The rim of a pot or bowl is thin and often without depth, so its front wall and its inside (farther
    away) are two Euclidean clusters. A cluster P is the inside of Q when their masks touch, P is behind
    Q along the touching pixels and P's table-plane centre lies inside the circle Q's wall follows
    (:func:`_within_wall`); a joined container keeps its wall for the next cluster (its rim, its bottom).
    The wall and the inside stay the joined object's :attr:`Candidate.parts`.
    """
    usable = [c for c in candidates if c.usable]
    if len(usable) < 2:
        return candidates
    normal, _ = table
    basis = _plane_basis(normal)
    depth = frame.depth
    tested: dict[tuple[int, int], bool] = {}  # pairs already found apart (the loop restarts on a join)
    alive = list(candidates)  # keeps the ids in ``tested`` unique
    walls: dict[int, Candidate] = {}  # a joined container's wall: its front cluster
    joined = True
    while joined:
        joined = False
        usable = [c for c in candidates if c.usable]
        for q in sorted(usable, key=lambda c: c.centroid[2]):
            for p in usable:
                if p is q or p.centroid[2] <= q.centroid[2] or tested.get((id(p), id(q))) is False:
                    continue
                tested[(id(p), id(q))] = False
                wall = walls.get(id(q), q)
                if not _touch_behind(p, wall, depth, config):
                    continue
                if not _within_wall(p.points @ basis.T, wall.points @ basis.T):
                    continue
                candidates = [c for c in candidates if c is not p and c is not q] + [_merge(q, p)]
                alive.append(candidates[-1])
                walls[id(candidates[-1])] = wall
                joined = True
                break
            if joined:
                break
    return candidates


def _touch_behind(p: Candidate, q: Candidate, depth: FloatArray, config: SegmentConfig) -> bool:
    """Whether mask p touches mask q (within 2 pixels) and is farther than q along the touching pixels."""
    g = 2
    # touching pixels lie where both boxes, grown by g, overlap
    x0, y0 = max(p.bbox[0], q.bbox[0]) - g, max(p.bbox[1], q.bbox[1]) - g
    x1, y1 = min(p.bbox[2], q.bbox[2]) + g, min(p.bbox[3], q.bbox[3]) + g
    if x1 <= x0 or y1 <= y0:
        return False
    x0, y0, x1, y1 = max(0, x0 - g), max(0, y0 - g), x1 + g, y1 + g
    window = (slice(y0, y1), slice(x0, x1))
    pm, qm = p.mask[window], q.mask[window]
    if not pm.any() or not qm.any():
        return False
    near_q = _dilate_cross(qm, g) & pm
    near_p = _dilate_cross(pm, g) & qm
    if near_q.sum() < 5 or near_p.sum() < 5:
        return False
    z = depth[window]
    zq, zp = z[near_q], z[near_p]
    zq, zp = zq[~np.isnan(zq)], zp[~np.isnan(zp)]  # np.nanmedian's answer, a tenth of its overhead
    if len(zq) == 0 or len(zp) == 0:
        return False
    return bool(np.median(zq) - np.median(zp) > config.depth_jump / 2)


def _merge(a: Candidate, b: Candidate) -> Candidate:
    """One candidate of two clusters (the union of their voxels, masks and arm points)."""
    points = np.concatenate([a.points, b.points])
    mask = a.mask | b.mask
    centroid = points.mean(axis=0)
    return Candidate(
        points,
        np.concatenate([a.colors, b.colors]),
        mask,
        _bbox(mask),
        (float(centroid[0]), float(centroid[1]), float(centroid[2])),
        a.flags | b.flags,
        np.concatenate([a.outside_points, b.outside_points]),
        (a.parts or (a.mask,)) + (b.parts or (b.mask,)),
    )


def euclidean_clusters(points: FloatArray, tolerance: float) -> npt.NDArray[np.int64]:
    """PCL's Euclidean cluster extraction: connected components of the graph of points closer than
    ``tolerance``, labelled in the order of their first point.

    The same labels as Open3D's ``cluster_dbscan(tolerance, min_points=1)`` (identical on all 45 mOSD
    learn scenes), a quarter cheaper: one k-d tree pair query and a sparse connected-components pass.
    """
    if len(points) == 0:
        return np.zeros(0, np.int64)
    pairs = cKDTree(points.astype(np.float64)).query_pairs(tolerance, output_type="ndarray")
    n = len(points)
    # float64 CSR: the type connected_components converts any graph to (a boolean COO costs a conversion)
    graph = csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.int64)


def _split(
    scene: _Scene, cand: Candidate, table: tuple[FloatArray, float], config: SegmentConfig
) -> list[Candidate]:
    """The parts of a cluster separated by depth jumps and concave creases (LCCP's convexity criterion).

    Works on the cluster's own pixels at a stride: normals from its smoothed points (so neither table nor
    background bend them), then an edge between 4-neighbours is cut when their 3-D step exceeds the
    depth-jump threshold (one object in front of another) or when their normals turn inwards, i.e.
    (n_a − n_b)·(p_a − p_b)/|p_a − p_b| < −concavity (a box on a box, two cylinders side by side).
    Pixels at a cut are set aside, the rest labelled in connected components; parts smaller than
    ``min_part_pixels`` and the set-aside pixels join the nearest large part. Parts that are pieces of
    one object are then joined again (:func:`_rejoin`): a container's inside, a cap, a handle.
    """
    if not cand.usable or len(cand.points) < 2 * config.min_cluster_size:
        return [cand]
    frame = scene.frame
    s = max(1, round(config.split_stride * frame.intrinsics.fx / config.reference_fx))
    x0, y0, x1, y1 = cand.bbox
    pts, ok = scene.window(cand.bbox, s)
    inside = ok & cand.mask[y0:y1:s, x0:x1:s]
    if np.count_nonzero(inside) < 2 * config.min_part_pixels:
        return [cand]  # too few pixels for two parts that may stand alone: no normals needed to say so
    pts = np.where(inside[..., None], pts, np.nan).astype(np.float32)
    cut = _cut_pixels(pts, inside, config)
    labels, n = ndimage.label(inside & ~cut)
    if n < 2:
        return [cand]
    sizes = np.bincount(labels.ravel())[1:]
    big = np.nonzero(sizes >= config.min_part_pixels)[0] + 1
    if len(big) < 2:
        return [cand]
    keep = np.isin(labels, big)
    # Every pixel of the window takes its nearest kept part: the cut pixels, small parts, and the
    # full-resolution pixels and voxels that fall between strided samples.
    _, (iy, ix) = ndimage.distance_transform_edt(~keep, return_indices=True)
    pieces = labels[iy, ix]
    nearest, roots = _rejoin(frame, cand, pieces, big, pts, inside, (x0, y0, s), table, config)
    return _parts(frame, cand, nearest, roots, pieces, (x0, y0, s), config)


def _project_to_grid(
    frame: RGBDFrame, points: FloatArray, shape: tuple[int, int], origin: tuple[int, int, int]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Row and column of each 3-D point in a strided window starting at pixel (x0, y0), clipped."""
    x0, y0, s = origin
    k = frame.intrinsics
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.rint((k.fx * points[:, 0] / points[:, 2] + k.cx - x0) / s)
        v = np.rint((k.fy * points[:, 1] / points[:, 2] + k.cy - y0) / s)
    u, v = np.nan_to_num(u), np.nan_to_num(v)
    return np.clip(v, 0, shape[0] - 1).astype(np.int64), np.clip(u, 0, shape[1] - 1).astype(np.int64)


def _rejoin(
    frame: RGBDFrame,
    cand: Candidate,
    nearest: npt.NDArray[np.int32],
    parts: npt.NDArray[np.int64],
    pts: FloatArray,
    inside: BoolArray,
    origin: tuple[int, int, int],
    table: tuple[FloatArray, float],
    config: SegmentConfig,
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int64]]:
    """Join parts that belong to one object, smallest first, until none qualifies.

    A part P joins a neighbour Q when
    (a) P lies behind Q across their boundary and its centre stands over Q's footprint (the inside of
        a bowl seen over its front rim: an object hidden behind another stands beside it);
    (b) P does not reach down to the table and is small, absolutely and next to Q (a cap, a handle);
    (c) P does not reach the table, is not behind Q, is less than half Q's size and reaches down lower
        than Q's top (a mug's inner wall).
    A box standing on a box is none of these: it is not behind the box it stands on, it starts at
    that box's top, and it is not small.
    """
    normal, offset = table
    rows, cols = _project_to_grid(frame, cand.points, nearest.shape, origin)
    voxel_part = nearest[rows, cols]
    height = cand.points @ normal + np.float32(offset)
    basis = _plane_basis(normal)
    uv = cand.points @ basis.T
    labels = {int(p): int(p) for p in parts}

    def root(p: int) -> int:
        while labels[p] != p:
            p = labels[p]
        return p

    def lookup() -> npt.NDArray[np.int64]:
        lut = np.arange(int(parts.max()) + 1, dtype=np.int64)
        for p in labels:
            lut[p] = root(p)
        return lut

    changed = True
    while changed and len({root(p) for p in labels}) > 1:
        changed = False
        lut = lookup()
        merged, grid = lut[voxel_part], lut[nearest]
        contact = _boundaries(grid, pts, inside)
        ids = sorted({root(p) for p in labels}, key=lambda p: int((merged == p).sum()))
        for p in ids:
            into = _absorber(p, merged, height, uv, contact, config)
            if into is not None:
                labels[p] = into
                changed = True
                break
    out = lookup()[nearest].astype(np.int32)
    return out, np.array(sorted({root(p) for p in labels}), np.int64)


def _boundaries(
    grid: npt.NDArray[np.int64], pts: FloatArray, inside: BoolArray
) -> dict[tuple[int, int], tuple[int, float]]:
    """Per ordered pair of touching parts (a, b): boundary length and mean depth of a minus that of b.

    Each boundary edge adds its depth step to (a, b) and its negation to (b, a); the sums are
    accumulated in edge order (``np.bincount``, in doubles), as a loop over the edges would add them."""
    firsts, seconds, steps = [], [], []
    for axis in (0, 1):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        la, lb = grid[tuple(a)], grid[tuple(b)]
        za, zb = pts[tuple(a)][..., 2], pts[tuple(b)][..., 2]
        both = (la != lb) & inside[tuple(a)] & inside[tuple(b)]
        p, q, dz = la[both], lb[both], (za - zb)[both].astype(np.float64)
        firsts.append(np.stack([p, q], -1).ravel())  # edge i gives (p, q, dz) then (q, p, -dz)
        seconds.append(np.stack([q, p], -1).ravel())
        steps.append(np.stack([dz, -dz], -1).ravel())
    first, second, step = np.concatenate(firsts), np.concatenate(seconds), np.concatenate(steps)
    if len(first) == 0:
        return {}
    keys, index = np.unique(first * (int(grid.max()) + 1) + second, return_inverse=True)
    counts = np.bincount(index).tolist()
    totals = np.bincount(index, weights=step).tolist()
    pairs = np.stack(np.divmod(keys, int(grid.max()) + 1), -1).tolist()
    return {(p, q): (n, total / n) for (p, q), n, total in zip(pairs, counts, totals, strict=True)}


def _absorber(
    p: int,
    merged: npt.NDArray[np.int64],
    height: FloatArray,
    uv: FloatArray,
    contact: dict[tuple[int, int], tuple[int, float]],
    config: SegmentConfig,
) -> int | None:
    """The neighbour part p belongs to (see :func:`_rejoin`), or None when p is an object of its own."""
    own = merged == p
    if not own.any():
        return None
    neighbours = sorted(((n, q) for (a, q), (n, _) in contact.items() if a == p), reverse=True)
    grounded = float(height[own].min()) <= config.part_ground
    for _, q in neighbours:
        other = merged == q
        if not other.any():
            continue
        behind = contact[(p, q)][1] > config.depth_jump / 2
        if behind and (_over_footprint(uv[own].mean(axis=0), uv[other]) or _within_wall(uv[own], uv[other])):
            return q
        inner = own.sum() < config.part_inner_share * other.sum()
        if (
            inner
            and not grounded
            and not behind
            and height[own].min() < height[other].max() - config.part_ground
        ):
            return q  # reaches down inside q: the inner wall of a container; a box on a box sits on q
        small = own.sum() < config.part_small_voxels and own.sum() < config.part_small_share * other.sum()
        if not grounded and small:
            return q
    return None


def _within_wall(inner: FloatArray, wall: FloatArray) -> bool:
    """Whether table-plane points lie inside the circle a curved wall's footprint follows: the inside of a
    pot or bowl seen over its front wall. The wall must be an arc (least-squares circle, Kasa's fit)
    that turns enough to be one: radius at most its chord (an arc of 60 degrees or more), residual under
    a fifth of the radius; a flat box face fits no such circle."""
    if len(wall) < 10 or len(inner) == 0:
        return False
    w = wall.astype(np.float64)
    design = np.column_stack([2.0 * w, np.ones(len(w))])
    (cu, cv, c), *_ = np.linalg.lstsq(design, np.sum(w * w, axis=1), rcond=None)
    centre = np.array([cu, cv])
    radius = float(np.sqrt(max(c + cu * cu + cv * cv, 0.0)))
    if radius <= 0.0:
        return False
    residual = float(np.sqrt(np.mean((np.linalg.norm(w - centre, axis=1) - radius) ** 2)))
    axis = np.linalg.svd(w - w.mean(axis=0), full_matrices=False)[2][0]
    chord = float(np.ptp(w @ axis))
    if radius > chord or residual > 0.2 * radius:
        return False
    return bool(np.linalg.norm(inner.mean(axis=0) - centre) < radius)


def _over_footprint(centre: FloatArray, footprint: FloatArray) -> bool:
    """Whether a table-plane point lies inside the 2-D convex hull of other table-plane points."""
    if len(footprint) < 4:
        return False
    try:
        hull = ConvexHull(footprint.astype(np.float64))
    except QhullError:
        return False
    return bool(hull_distance(centre[None, :].astype(np.float64), hull)[0] <= 0.0)


def _cut_pixels(pts: FloatArray, inside: BoolArray, config: SegmentConfig) -> BoolArray:
    """Pixels with at least one cut edge to a 4-neighbour (depth jump or concave crease).

    Worked on (3, H, W) coordinate planes (the normals' own layout), sums of the coordinates written
    out in the order ``np.sum(..., axis=-1)`` adds them: the same edges, a third of the cost."""
    normals = normal_planes(pts, config.split_smooth, 1)
    planes = np.ascontiguousarray(np.moveaxis(pts, -1, 0))
    cut = np.zeros(inside.shape, bool)
    crease = np.zeros(inside.shape, bool)
    for axis in (1, 2):
        a = [slice(None), slice(None), slice(None)]
        b = [slice(None), slice(None), slice(None)]
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        pa, pb, na, nb = planes[tuple(a)], planes[tuple(b)], normals[tuple(a)], normals[tuple(b)]
        diff = pa - pb
        turn = na - nb
        dist = np.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2])
        z = np.fmin(pa[2], pb[2])
        both = inside[tuple(a[1:])] & inside[tuple(b[1:])]
        with np.errstate(invalid="ignore", divide="ignore"):
            jump = (dist > config.depth_jump + config.depth_jump_z * z * z) & both
            bend = turn[0] * diff[0] + turn[1] * diff[1] + turn[2] * diff[2]
            concave = (bend / dist < -config.concavity) & both
        for target, edge in ((cut, jump), (crease, concave)):
            target[tuple(a[1:])] |= edge
            target[tuple(b[1:])] |= edge
    if config.cut_dilate:
        # A crease fades where it meets the object's outline: a gap of a pixel or two in its line lets
        # two objects flow into one component (a box lying on a box, learn19/25 of mOSD).
        crease = ndimage.binary_dilation(crease, iterations=config.cut_dilate) & inside
    return cut | crease


def _parts(
    frame: RGBDFrame,
    cand: Candidate,
    nearest: npt.NDArray[np.int32],
    parts: npt.NDArray[np.int64],
    pieces: npt.NDArray[np.int32],
    origin: tuple[int, int, int],
    config: SegmentConfig,
) -> list[Candidate]:
    """One candidate per (rejoined) part: its full-resolution pixels, voxels and arm points, flags
    recomputed, and the masks of the geometric pieces (``pieces``, before the rejoin) it was joined from."""
    x0, y0, s = origin
    gh, gw = nearest.shape
    k = frame.intrinsics

    def part_of(points: FloatArray) -> npt.NDArray[np.int32]:
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.rint((k.fx * points[:, 0] / points[:, 2] + k.cx - x0) / s).astype(np.int64)
            v = np.rint((k.fy * points[:, 1] / points[:, 2] + k.cy - y0) / s).astype(np.int64)
        return nearest[np.clip(v, 0, gh - 1), np.clip(u, 0, gw - 1)]

    rows = np.clip(np.rint((np.arange(y0, cand.bbox[3]) - y0) / s).astype(np.int64), 0, gh - 1)
    cols = np.clip(np.rint((np.arange(x0, cand.bbox[2]) - x0) / s).astype(np.int64), 0, gw - 1)
    local = nearest[rows[:, None], cols[None, :]]
    local_pieces = pieces[rows[:, None], cols[None, :]]
    window = (slice(y0, cand.bbox[3]), slice(x0, cand.bbox[2]))

    def piece_masks(mask: BoolArray) -> tuple[BoolArray, ...]:
        inner = mask[window]
        ids = np.unique(local_pieces[inner])
        if len(ids) < 2:
            return ()
        out = []
        for piece in ids:
            part = np.zeros_like(mask)
            part[window] = inner & (local_pieces == piece)
            out.append(part)
        return tuple(out)

    if len(parts) < 2:
        return [replace(cand, parts=piece_masks(cand.mask) or cand.parts)]
    voxel_part, out_part = part_of(cand.points), part_of(cand.outside_points)
    h, w = frame.shape
    out = []
    cand_window = cand.mask[window]
    for label in parts:
        part_window = cand_window & (local == label)
        own = voxel_part == label
        if not part_window.any() or not own.any():
            continue
        mask = np.zeros_like(cand.mask)
        mask[window] = part_window
        flags = set(cand.flags) - {Flag.TOUCHES_BORDER, Flag.REACHES_OUTSIDE, Flag.TOO_SMALL}
        if int(own.sum()) < config.min_cluster_size:
            flags.add(Flag.TOO_SMALL)
        if int((out_part == label).sum()) >= config.reach_min_points:
            flags.add(Flag.REACHES_OUTSIDE)
        px0, py0, px1, py1 = _bbox(part_window)
        bbox = (px0 + x0, py0 + y0, px1 + x0, py1 + y0)
        b = config.border_px
        if Flag.TOUCHES_BORDER in cand.flags and (
            bbox[0] <= b or bbox[1] <= b or bbox[2] >= w - b or bbox[3] >= h - b
        ):
            flags.add(Flag.TOUCHES_BORDER)
        centroid = cand.points[own].mean(axis=0)
        out.append(
            Candidate(
                cand.points[own],
                cand.colors[own],
                mask,
                bbox,
                (float(centroid[0]), float(centroid[1]), float(centroid[2])),
                frozenset(flags),
                cand.outside_points[out_part == label],
                piece_masks(mask),
            )
        )
    return out or [cand]


def noise_floor(z: FloatArray, base: float, sigmas: float, config: SegmentConfig) -> FloatArray:
    """max(base, sigmas * sigma(z)): a height that depth noise at distance z rarely reaches."""
    a, b, z0 = config.depth_noise
    return np.maximum(np.float32(base), np.float32(sigmas) * (a + b * (z - np.float32(z0)) ** 2))


def _tall_enough(pts: FloatArray, height: FloatArray, config: SegmentConfig) -> bool:
    floor = noise_floor(
        np.array([pts[:, 2].mean()], np.float32), config.min_object_height, config.object_sigmas, config
    )
    return bool(height.max() >= floor[0])


def _pixel_masks(
    scene: _Scene,
    clusters: list[FloatArray],
    normal: FloatArray,
    offset: float,
    config: SegmentConfig,
) -> list[tuple[BoolArray, tuple[int, int, int, int] | None]]:
    """Full-resolution masks and their bboxes: a pixel above the table joins a cluster when its point is
    near a cluster voxel.

    Each cluster only looks at the pixels of its own projected bbox, so the cost follows object size, and
    its mask is cleaned there too (no pass over the whole frame per cluster).
    Clusters are at least ``cluster_tolerance`` apart, so a pixel near two of them is rare: the first wins.
    """
    h, w = scene.frame.shape
    owner = np.full((h, w), -1, np.int32)
    reach = config.voxel_size + config.mask_radius  # voxel centroids sit inside the true extent
    n = normal.astype(np.float32)
    boxes: list[tuple[int, int, int, int] | None] = []
    for i, pts in enumerate(clusters):
        margin = int(np.ceil(scene.frame.intrinsics.fx * reach / max(float(pts[:, 2].min()), 0.05)))
        box = pixel_box(scene.frame, pts, margin=margin)
        boxes.append(box)
        if box is None:
            continue
        x0, y0, x1, y1 = box
        z, u, v, ok = scene.rays(box)
        # Height above the table without building the window's points: n.(u z, v z, z) + d.
        height = z * (n[0] * u[None, :] + n[1] * v[:, None] + n[2]) + np.float32(offset)
        local = owner[y0:y1, x0:x1]
        with np.errstate(invalid="ignore"):
            on = ok & (local < 0) & (height <= config.prism_max)
            on &= height >= noise_floor(z, config.mask_min_height, 2.0, config)
        rows, cols = np.nonzero(on)
        zs = z[rows, cols]
        near = NearGrid(pts, config.mask_radius).contains_xyz(u[cols] * zs, v[rows] * zs, zs)
        local[rows[near], cols[near]] = i
    out: list[tuple[BoolArray, tuple[int, int, int, int] | None]] = []
    for i, box in enumerate(boxes):
        mask = np.zeros((h, w), bool)
        if box is not None:
            x0, y0, x1, y1 = box
            mask[y0:y1, x0:x1] = owner[y0:y1, x0:x1] == i
        out.append(clean_mask_in(mask, config.morphology, box))
    return out


def clean_mask(mask: BoolArray, radius: int) -> BoolArray:
    """Close small gaps (missing depth, voxel sampling), fill holes, drop islands < 10 % of the largest."""
    return clean_mask_in(mask, radius)[0]


def clean_mask_in(
    mask: BoolArray, radius: int, within: tuple[int, int, int, int] | None = None
) -> tuple[BoolArray, tuple[int, int, int, int] | None]:
    """:func:`clean_mask` and the cleaned mask's bbox (None when empty). ``within`` (x0, y0, x1, y1) is a
    box the caller knows holds all of the mask: the bbox is then found there, not over the whole frame."""
    wx0, wy0, wx1, wy1 = within if within is not None else (0, 0, mask.shape[1], mask.shape[0])
    region = mask[wy0:wy1, wx0:wx1]
    if not region.any():
        return mask, None
    bx0, by0, bx1, by1 = _bbox(region)
    box = (bx0 + wx0, by0 + wy0, bx1 + wx0, by1 + wy0)
    pad = radius + 1
    x0, y0 = max(0, box[0] - pad), max(0, box[1] - pad)
    x1, y1 = min(mask.shape[1], box[2] + pad), min(mask.shape[0], box[3] + pad)
    local = mask[y0:y1, x0:x1]
    if radius > 0:
        padded = np.zeros((local.shape[0] + 2 * pad, local.shape[1] + 2 * pad), bool)
        padded[pad:-pad, pad:-pad] = local
        local = _close_cross(padded, radius)[pad:-pad, pad:-pad]
    local = _fill_holes(local)
    labels, n = ndimage.label(local)
    if n > 1:
        sizes = np.bincount(labels.ravel())[1:]
        local = np.isin(labels, np.nonzero(sizes >= 0.1 * sizes.max())[0] + 1)
    out = np.zeros_like(mask)
    out[y0:y1, x0:x1] = local
    lx0, ly0, lx1, ly1 = _bbox(local)
    return out, (lx0 + x0, ly0 + y0, lx1 + x0, ly1 + y0)


def _dilate_cross(mask: BoolArray, iterations: int) -> BoolArray:
    """``ndimage.binary_dilation(mask, iterations=iterations)`` (4-connected cross, outside = False) by
    shifted ORs: the same pixels at a fraction of scipy's cost on object-sized windows."""
    out = mask
    for _ in range(iterations):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def _close_cross(mask: BoolArray, iterations: int) -> BoolArray:
    """``ndimage.binary_closing(mask, generate_binary_structure(2, 1), iterations)`` (outside = False),
    by shifted ORs and ANDs: on object-sized windows a tenth of scipy's cost, the same pixels."""
    out = _dilate_cross(mask, iterations)
    for _ in range(iterations):
        shrunk = out.copy()
        shrunk[1:] &= out[:-1]
        shrunk[:-1] &= out[1:]
        shrunk[:, 1:] &= out[:, :-1]
        shrunk[:, :-1] &= out[:, 1:]
        shrunk[0] = shrunk[-1] = False
        shrunk[:, 0] = shrunk[:, -1] = False
        out = shrunk
    return out


def _fill_holes(mask: BoolArray) -> BoolArray:
    """``binary_fill_holes`` by one labelling of the background (4-connected, as scipy's default):
    background components that do not touch the border are holes. scipy propagates from the border
    iteratively, which costs a multiple of one labelling on object-sized windows."""
    background, n = ndimage.label(~mask)
    if n == 0:
        return mask
    edge = np.concatenate([background[0], background[-1], background[:, 0], background[:, -1]])
    outside = np.zeros(n + 1, bool)
    outside[edge] = True
    outside[0] = False
    return mask | ~outside[background] & (background > 0)


@functools.cache
def _ball(r: int) -> npt.NDArray[np.int64]:
    """Integer offsets (K, 3) within a ball of radius r cells."""
    offsets = np.indices((2 * r + 1,) * 3).reshape(3, -1).T - r
    return offsets[np.sum(offsets**2, axis=1) <= r * r]


class NearGrid:
    """Which query points lie within ``radius`` of a point set, by a splatted occupancy grid.

    For the tens of thousands of pixels in an object's bbox this is several times cheaper than k-d tree
    queries; the distance is exact up to the cell size (radius / 3). The grid is addressed by flat
    indices: one splat of N x K integers instead of three.
    """

    def __init__(self, points: FloatArray, radius: float, cells_per_radius: int = 3) -> None:
        self.cell = radius / cells_per_radius
        r = cells_per_radius
        self.origin = points.min(axis=0) - (r + 1) * self.cell
        idx = np.floor((points - self.origin) / self.cell).astype(np.int64)
        self.shape = idx.max(axis=0) + r + 2
        self.strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1], np.int64)
        self.grid = np.zeros(int(np.prod(self.shape)), bool)
        # Flat cell of each point (integer matmul is slow in numpy; a repeated cell is set twice, harmlessly).
        flat = idx[:, 0] * self.strides[0] + idx[:, 1] * self.strides[1] + idx[:, 2]
        ball = _ball(r)
        offsets = ball[:, 0] * self.strides[0] + ball[:, 1] * self.strides[1] + ball[:, 2]
        self.grid[(flat[:, None] + offsets[None]).ravel()] = True

    def contains(self, query: FloatArray) -> BoolArray:
        return self.contains_xyz(query[:, 0], query[:, 1], query[:, 2])

    def contains_xyz(self, x: FloatArray, y: FloatArray, z: FloatArray) -> BoolArray:
        """:meth:`contains` of the points (x, y, z), one coordinate array each (no (N, 3) array built)."""
        flat = np.zeros(len(x), np.int64)
        inside = np.ones(len(x), bool)
        for coord, origin, size, stride in zip((x, y, z), self.origin, self.shape, self.strides, strict=True):
            idx = np.floor((coord - origin) / self.cell).astype(np.int64)
            inside &= (idx >= 0) & (idx < size)
            idx *= stride
            flat += idx
        # Clipped indices are read but masked out: the same answer as indexing by ``inside`` alone.
        return np.take(self.grid, flat, mode="clip") & inside


def pixel_box(frame: RGBDFrame, pts: FloatArray, margin: int = 0) -> tuple[int, int, int, int] | None:
    """Pixel bbox (x0, y0, x1, y1) of 3-D points projected with the frame's intrinsics, clipped."""
    pts = pts[pts[:, 2] > 1e-6] if len(pts) else pts
    if len(pts) == 0:
        return None
    k = frame.intrinsics
    u = k.fx * pts[:, 0] / pts[:, 2] + k.cx
    v = k.fy * pts[:, 1] / pts[:, 2] + k.cy
    x0, x1 = int(np.floor(u.min())) - margin, int(np.ceil(u.max())) + 1 + margin
    y0, y1 = int(np.floor(v.min())) - margin, int(np.ceil(v.max())) + 1 + margin
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(k.width, x1), min(k.height, y1)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1


def _bbox(mask: BoolArray) -> tuple[int, int, int, int]:
    rows, cols = np.any(mask, axis=1), np.any(mask, axis=0)
    y0, y1 = np.argmax(rows), len(rows) - np.argmax(rows[::-1])
    x0, x1 = np.argmax(cols), len(cols) - np.argmax(cols[::-1])
    return int(x0), int(y0), int(x1), int(y1)


class StageTimer:
    """Wall-clock and CPU milliseconds per named stage (CPU time is what a dedicated core would take)."""

    def __init__(self) -> None:
        self._wall, self._cpu = time.perf_counter(), time.process_time()
        self.laps: dict[str, float] = {}
        self.cpu_laps: dict[str, float] = {}

    def lap(self, name: str) -> None:
        wall, cpu = time.perf_counter(), time.process_time()
        self.laps[name] = self.laps.get(name, 0.0) + (wall - self._wall) * 1000.0
        self.cpu_laps[name] = self.cpu_laps.get(name, 0.0) + (cpu - self._cpu) * 1000.0
        self._wall, self._cpu = wall, cpu
