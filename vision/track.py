"""Particle-filter tracking of table-top objects and the detector that associates clusters with tracks.

As in RACE (PCL's ParticleFilterTracker with ≤ 200 particles), each object gets its own filter over its
pose: position and yaw about the table normal. The motion model is damped constant velocity plus Gaussian
noise; a particle's likelihood combines, over a subset of the object's model points moved to that pose,
the distance to the nearest scene point above the table and the colour difference to it. The filter
resamples (systematically) when the effective sample size falls below a fraction of the particle count.

The object detector (RACE's OD) matches each segmented cluster with the tracks by overlap: the share of
the cluster's points inside a track's predicted bounding box (or of the track's points inside the
cluster's box, whichever is larger, so a hand holding the object does not dilute the match). The track's
shape is aligned to what it matched by a 6-DoF ICP (tilts in the hand). A clean match (no flags, and
nearly every point explained by the shape) that also covers the shape (the object seen whole) re-anchors
the track and refreshes its shape; a clean part (the rest hidden) leaves the filter's pose and the shape
as they are; otherwise the aligned shape stands for the object. Unmatched clean clusters start new tracks
unless they belong to a hand (reaching in, or right next to something that does); a track without
support for ``max_missing`` frames is reported lost and dropped, and a later cluster there becomes a new
track.

A track is *moving* when the positions at which it was seen whole over the last ``motion_window`` frames
lie at least ``min_motion`` apart; the object of interest is the moving track that moved most, else the
previous one, else the largest.
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import open3d as o3d
from scipy.spatial import cKDTree

from vision.segment import Candidate, Flag, SegmentResult

FloatArray = npt.NDArray[np.float32]


class TrackStatus(enum.Enum):
    TRACKING = "tracking"  # matched with a cluster this frame
    OCCLUDED = "occluded"  # no clean match, the filter follows what is visible (or predicts)
    LOST = "lost"  # reported once, then dropped


@dataclass(frozen=True)
class TrackerConfig:
    particles: int = 100  # RACE: at most 200
    model_points: int = 32  # model points scored per particle
    sigma_position: float = 0.012  # motion noise per frame, metres
    sigma_yaw: float = 0.08  # radians
    velocity_damping: float = 0.6
    distance_sigma: float = 0.008
    color_sigma: float = 0.2
    outlier_likelihood: float = 0.02  # floor for a model point with no scene point near it
    resample_ess: float = 0.5  # resample when ESS < this fraction of the particles
    inlier_distance: float = 0.02
    min_visible: float = 0.3  # share of model points seen for the object to count as visible
    max_missing: int = 8  # frames without support before a track is lost
    min_overlap: float = 0.4
    icp_distance: float = 0.015  # correspondence distance of the ICP refinement of a held object
    icp_iterations: int = 15
    jump_distance: float = 0.03  # metres between the filtered shape and a matched cluster: a jump
    hand_margin: float = 0.05  # a cluster this near a reaching-in cluster does not start a track
    confirm_frames: int = 3  # a track this young that a hand reaches is dropped (it was the hand)
    # Where a hand was in the last frames still counts as hand: the last piece of an arm leaving the
    # view is no new object (it started a track every loop of a looped showing: issue 17, F12).
    hand_memory_frames: int = 5
    hand_memory_points: int = 400  # per frame, a random subset of the reaching clusters' voxels
    # A new object stands on the table or on another object: a cluster floating higher than this above
    # both (a hand coming in over the far edge, its arm still beyond the reach margin) starts no track.
    support_gap: float = 0.03
    # An unmatched cluster with a third of its voxels this near a live track's points is a piece the
    # segmenter split off that object (a mug's rim just put down), not a new object.
    piece_radius: float = 0.02
    # A track matched to no cluster with this share of its points this near other live tracks' points
    # is one of them again (issue 17, F12): dropped.
    duplicate_share: float = 0.6
    max_unexplained: float = 0.4  # share of a cluster's points the object's shape cannot explain
    max_unexplained_near_hand: float = 0.15  # the same when a hand reaches in next to the cluster
    min_cover: float = 0.85  # share of the shape's points a cluster covers for the object to be seen whole
    max_growth: float = 1.6  # a matched cluster this much larger than the model has something attached
    box_margin: float = 0.03
    motion_window: int = 10
    min_motion: float = 0.03  # metres of path over the window that make an object "moving"
    seed: int = 0


@dataclass
class TrackState:
    """What one track reports for one frame."""

    track_id: int
    status: TrackStatus
    position: tuple[float, float, float]
    yaw: float
    points: FloatArray  # the object's points this frame (camera frame)
    visible: float  # share of model points matched in the scene
    motion: float  # metres between the farthest two positions seen whole in the motion window
    candidate: int | None = None  # index into the frame's candidates
    clean: bool = False  # the matched cluster is the object alone (its points and mask are the object's)
    colors: FloatArray | None = None  # (N, 3) in [0, 1] for ``points`` when they come from the model
    moving: bool = False  # being moved (or just held up after moving): see ``ParticleTracker._mark_moving``
    # Past ``confirm_frames``: a hand reaching it no longer drops the track as the hand's own fingertips.
    # Younger, the track may still vanish, so no view of it is kept (a collection would lose its object).
    confirmed: bool = False


@dataclass
class _Track:
    track_id: int
    up: FloatArray
    model: FloatArray  # (M, 3) points relative to the position, at yaw 0
    colors: FloatArray  # (M, 3)
    shape: FloatArray  # (K, 3) all voxels of the last clean view, same frame as ``model``: for masks
    shape_colors: FloatArray  # (K, 3)
    particles: npt.NDArray[np.float64]  # (N, 4): x, y, z, yaw
    weights: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))
    estimate: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))
    missing: int = 0
    age: int = 0  # frames since the track started
    history: deque[npt.NDArray[np.float64]] = field(default_factory=deque)


def rotation_about(axis: FloatArray, angle: float) -> npt.NDArray[np.float64]:
    """Rodrigues' rotation matrix about a unit axis."""
    a = np.asarray(axis, np.float64)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


class ParticleTracker:
    """All tracks of one camera; :meth:`step` consumes one segmentation result per frame."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._rng = np.random.default_rng(self.config.seed)
        self._tracks: dict[int, _Track] = {}
        self._next_id = 1
        self.focus_id: int | None = None
        self._hand_memory: deque[FloatArray] = deque(maxlen=self.config.hand_memory_frames)

    @property
    def track_ids(self) -> list[int]:
        return sorted(self._tracks)

    def reset(self) -> None:
        self._tracks.clear()
        self._hand_memory.clear()
        self.focus_id = None

    def step(self, result: SegmentResult) -> list[TrackState]:
        """Predict, associate, weigh and resample; returns one state per track (lost ones once)."""
        if result.plane is None:
            up = None
            scene, scene_colors = np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
        else:
            up = np.asarray(result.plane.coefficients[:3], np.float32)
            scene, scene_colors = result.above, result.above_colors
        for track in self._tracks.values():
            self._predict(track)
        usable = [i for i, c in enumerate(result.candidates) if c.usable]
        matches = self._associate(result.candidates, usable)
        tree = cKDTree(scene) if len(scene) else None
        now = [c.points for c in result.candidates if c.flags & {Flag.REACHES_OUTSIDE, Flag.TOUCHES_BORDER}]
        reaching = now + list(self._hand_memory)
        self._remember_hand(now)
        states = []
        for track_id in list(self._tracks):
            track = self._tracks[track_id]
            cand_index = matches.get(track_id)
            cand = result.candidates[cand_index] if cand_index is not None else None
            near_hand = cand is not None and self._in_hand(cand, reaching)
            if near_hand and track.age < self.config.confirm_frames:
                del self._tracks[track_id]  # born from the hand's fingertips, not an object: forget it
                continue
            states.append(self._update(track, tree, scene, scene_colors, cand, cand_index, near_hand))
            if states[-1].status is TrackStatus.LOST:
                del self._tracks[track_id]
        self._drop_duplicates(states)
        matched = set(matches.values())
        track_trees = self._track_trees(states)  # the tracks before this frame's new ones
        for i in usable:
            cand = result.candidates[i]
            # Something reaching in (from outside the table or the view) is no new object, and neither is
            # a piece right next to it (the fingertips of a hand whose arm is a separate cluster).
            fresh = i not in matched and up is not None and not self._in_hand(cand, reaching)
            fresh = fresh and supported(cand, result, self.config.support_gap)
            if fresh and up is not None and not self._piece_of_track(cand, track_trees):
                states.append(self._start(cand, up, i))
        self._choose_focus(states)
        return sorted(states, key=lambda s: s.track_id)

    # --- filter -----------------------------------------------------------------------------------

    def _start(self, cand: Candidate, up: FloatArray, index: int) -> TrackState:
        cfg = self.config
        centre = cand.points.mean(axis=0).astype(np.float64)
        shape = (cand.points - centre).astype(np.float32)
        model, colors = self._subsample(shape, cand.colors)
        particles = np.tile(np.append(centre, 0.0), (cfg.particles, 1))
        particles += self._rng.normal(0, 1, particles.shape) * np.array(
            [cfg.sigma_position] * 3 + [cfg.sigma_yaw]
        )
        weights = np.full(cfg.particles, 1.0 / cfg.particles)
        track = _Track(
            self._next_id, up, model, colors, shape, cand.colors.astype(np.float32), particles, weights
        )
        track.estimate = np.append(centre, 0.0)
        track.history.append(track.estimate.copy())
        self._tracks[track.track_id] = track
        self._next_id += 1
        return TrackState(
            track.track_id, TrackStatus.TRACKING, _tuple(centre), 0.0, cand.points, 1.0, 0.0, index, True
        )

    def _subsample(self, points: FloatArray, colors: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = self.config.model_points
        if len(points) > n:
            pick = self._rng.choice(len(points), n, replace=False)
            points, colors = points[pick], colors[pick]
        return points.astype(np.float32), colors.astype(np.float32)

    def _predict(self, track: _Track) -> None:
        cfg = self.config
        noise = self._rng.normal(0, 1, track.particles.shape) * np.array(
            [cfg.sigma_position] * 3 + [cfg.sigma_yaw]
        )
        track.particles += track.velocity + noise

    def _transformed(self, track: _Track, pose: npt.NDArray[np.float64], full: bool = False) -> FloatArray:
        rot = rotation_about(track.up, float(pose[3]))
        return ((track.shape if full else track.model) @ rot.T + pose[:3]).astype(np.float32)

    def _weigh(self, track: _Track, tree: cKDTree, scene_colors: FloatArray) -> None:
        cfg = self.config
        n, m = len(track.particles), len(track.model)
        # Rotate the model once per particle: (N, M, 3) = R_n · model_m + t_n, with R about the table normal.
        c, s = np.cos(track.particles[:, 3]), np.sin(track.particles[:, 3])
        k = np.array(
            [[0, -track.up[2], track.up[1]], [track.up[2], 0, -track.up[0]], [-track.up[1], track.up[0], 0]]
        )
        km, kkm = track.model @ k.T, track.model @ (k @ k).T
        pts = track.model[None] + s[:, None, None] * km[None] + (1 - c)[:, None, None] * kkm[None]
        pts = pts + track.particles[:, None, :3]
        dist, idx = tree.query(pts.reshape(-1, 3), k=1, distance_upper_bound=3 * cfg.inlier_distance)
        found = np.isfinite(dist)
        lik = np.full(n * m, cfg.outlier_likelihood)
        colour_err = np.zeros(n * m)
        colour_err[found] = np.sum(
            (scene_colors[idx[found]] - np.tile(track.colors, (n, 1))[found]) ** 2, axis=1
        )
        lik[found] += np.exp(
            -0.5 * (dist[found] / cfg.distance_sigma) ** 2 - 0.5 * colour_err[found] / cfg.color_sigma**2
        )
        log_w = np.log(lik).reshape(n, m).sum(axis=1)
        w = np.exp(log_w - log_w.max()) * track.weights
        track.weights = w / w.sum()

    def _resample_if_needed(self, track: _Track) -> None:
        n = len(track.weights)
        ess = 1.0 / float(np.sum(track.weights**2))
        if ess >= self.config.resample_ess * n:
            return
        positions = (self._rng.random() + np.arange(n)) / n
        idx = np.minimum(np.searchsorted(np.cumsum(track.weights), positions), n - 1)
        track.particles = track.particles[idx]
        track.weights = np.full(n, 1.0 / n)

    def _estimate(self, track: _Track) -> npt.NDArray[np.float64]:
        w = track.weights
        pos = w @ track.particles[:, :3]
        yaw = float(np.arctan2(w @ np.sin(track.particles[:, 3]), w @ np.cos(track.particles[:, 3])))
        return np.append(pos, yaw)

    def _update(
        self,
        track: _Track,
        tree: cKDTree | None,
        scene: FloatArray,
        scene_colors: FloatArray,
        cand: Candidate | None,
        index: int | None,
        near_hand: bool,
    ) -> TrackState:
        cfg = self.config
        previous = track.estimate.copy()
        if tree is not None:
            self._weigh(track, tree, scene_colors)
        estimate = self._estimate(track)
        self._resample_if_needed(track)
        model_now = self._transformed(track, estimate)
        visible = 0.0
        if tree is not None:
            dist, _ = tree.query(model_now, k=1, distance_upper_bound=cfg.inlier_distance)
            visible = float(np.isfinite(dist).mean())
        # The last clean shape at the filtered pose, refined by ICP (6-DoF, so a tilt in the hand is followed)
        # on what the scene shows there.
        before = self._transformed(track, estimate, full=True)
        # A clean cluster the filtered shape already explains needs no ICP (most frames of a showing).
        clean = cand is not None and self._is_clean(track, cand, before, near_hand)
        aligned = before if clean else self._refine(before, cand.points if cand is not None else scene)
        clean = clean or (cand is not None and self._is_clean(track, cand, aligned, near_hand))
        evidence = cKDTree(cand.points) if cand is not None else tree
        whole = evidence is not None and self._covered(aligned, evidence) >= cfg.min_cover
        jumped_to = False
        if cand is not None and evidence is not None and not ((clean and whole) or near_hand):
            # The object jumped further than the ICP reaches (a looped showing starts again where the
            # object stood first; a frame drop under load): the shape placed on the cluster instead.
            # Taken only where it shows the object alone and whole there, so it re-anchors; otherwise
            # the filter, which drifted off by then, stayed matched and never clean (issue 17, F12).
            # Not next to a hand (an arm passing over a still object leaves a part of it, and the part's
            # centroid is no jump), and only beyond the ICP's reach.
            offset = cand.points.mean(axis=0) - before.mean(axis=0)
            jumped = self._refine(before + offset, cand.points)
            far = float(np.linalg.norm(offset)) > cfg.jump_distance
            seen_whole = far and self._covered(jumped, evidence) >= cfg.min_cover
            if seen_whole and self._is_clean(track, cand, jumped, near_hand):
                aligned, clean, whole, jumped_to = jumped, True, True, True
        colors: FloatArray | None = None
        if clean and cand is not None:
            points = cand.points
            # Only the whole object re-anchors: the centroid of a part (the rest hidden by an arm) is not
            # the object's, and a part is no shape to keep; the filter's pose and the shape stand.
            if whole:
                self._reanchor(track, cand, estimate)
                visible = 1.0
        else:
            # A hand holds it, or nothing matched: the aligned shape stands for the object.
            points, colors = aligned, track.shape_colors
            shift = aligned.mean(axis=0) - before.mean(axis=0)
            track.particles[:, :3] += shift
            estimate[:3] += shift
        status = self._bookkeep(
            track,
            estimate,
            previous,
            seen=cand is not None or visible >= cfg.min_visible,
            whole=whole,
            jumped=jumped_to,
        )
        if status is TrackStatus.TRACKING and cand is None:
            status = TrackStatus.OCCLUDED
        return TrackState(
            track.track_id,
            status,
            _tuple(estimate[:3]),
            float(estimate[3]),
            points,
            visible,
            _motion(track),
            index,
            clean,
            colors,
            confirmed=track.age >= cfg.confirm_frames,
        )

    def _reanchor(self, track: _Track, cand: Candidate, estimate: npt.NDArray[np.float64]) -> None:
        """Move the track onto a clean cluster and take its shape: the object, whole, as it looks now."""
        centre = cand.points.mean(axis=0).astype(np.float64)
        track.particles[:, :3] += centre - estimate[:3]
        estimate[:3] = centre
        rot = rotation_about(track.up, float(estimate[3]))
        track.shape = ((cand.points - centre) @ rot).astype(np.float32)
        track.shape_colors = cand.colors.astype(np.float32)
        track.model, track.colors = self._subsample(track.shape, cand.colors)

    def _bookkeep(
        self,
        track: _Track,
        estimate: npt.NDArray[np.float64],
        previous: npt.NDArray[np.float64],
        seen: bool,
        whole: bool,
        jumped: bool = False,
    ) -> TrackStatus:
        """Velocity, motion history and missing count; LOST after too many frames unseen.

        A jump (``jumped``: the object seen whole further away than the filter reaches) is no velocity:
        carried on, it threw the next prediction as far again past the object, whose shape there
        explained nothing, and the ICP dragged the track off (a looped showing's restart with dropped
        frames: issue 17, F12)."""
        cfg = self.config
        track.estimate = estimate
        track.age += 1
        track.missing = 0 if seen else track.missing + 1
        moved = seen and not jumped
        track.velocity = cfg.velocity_damping * (estimate - previous) if moved else np.zeros(4)
        track.velocity[3] = 0.0  # yaw is not re-measured on re-anchoring: its differences are noise
        # Motion counts only where the object is seen whole: a hidden part leaves the pose to the filter,
        # which wanders (or follows an arm passing over the object); the object stays where last seen.
        track.history.append(estimate.copy() if whole else track.history[-1].copy())
        while len(track.history) > cfg.motion_window:
            track.history.popleft()
        return TrackStatus.LOST if track.missing > cfg.max_missing else TrackStatus.TRACKING

    def _refine(self, shape: FloatArray, target: FloatArray) -> FloatArray:
        """Point-to-point ICP of the shape onto the nearby target points; the shape unchanged if it fails."""
        cfg = self.config
        lo, hi = shape.min(axis=0) - cfg.icp_distance, shape.max(axis=0) + cfg.icp_distance
        near = target[np.all((target >= lo) & (target <= hi), axis=1)]
        if len(near) < max(10, len(shape) // 4):
            return shape
        src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(shape.astype(np.float64)))
        dst = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(near.astype(np.float64)))
        criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=cfg.icp_iterations)
        reg = o3d.pipelines.registration.registration_icp(
            src, dst, cfg.icp_distance, np.eye(4), criteria=criteria
        )
        if reg.fitness < cfg.min_visible:
            return shape
        src.transform(reg.transformation)
        return np.asarray(src.points, np.float32)

    def _covered(self, shape: FloatArray, points: cKDTree) -> float:
        """Share of the shape's points the cluster has a point near: low when part of the object is hidden."""
        dist, _ = points.query(shape, k=1, distance_upper_bound=self.config.inlier_distance)
        return float(np.isfinite(dist).mean())

    def _is_clean(self, track: _Track, cand: Candidate, aligned: FloatArray, near_hand: bool) -> bool:
        """The cluster is the object alone: not reaching in, not cut, nothing attached the shape lacks.

        A turning object shows new faces the shape lacks, so the share of unexplained points allowed is
        generous, except next to a hand reaching in, whose fingertips are what would be unexplained.
        """
        if cand.flags & {Flag.REACHES_OUTSIDE, Flag.TOUCHES_BORDER}:
            return False
        if len(cand.points) > self.config.max_growth * max(len(track.shape), 1):
            return False
        dist, _ = cKDTree(aligned).query(cand.points, k=1, distance_upper_bound=self.config.inlier_distance)
        allowed = self.config.max_unexplained_near_hand if near_hand else self.config.max_unexplained
        return float(np.mean(~np.isfinite(dist))) <= allowed

    # --- detector ---------------------------------------------------------------------------------

    def _associate(self, candidates: list[Candidate], usable: list[int]) -> dict[int, int]:
        """Greedy one-to-one matching of tracks and candidates by bounding-box overlap."""
        pairs = []
        for track_id, track in self._tracks.items():
            pred = self._transformed(track, self._estimate(track))
            lo, hi = pred.min(axis=0) - self.config.box_margin, pred.max(axis=0) + self.config.box_margin
            for i in usable:
                pts = candidates[i].points
                in_track = float(np.all((pts >= lo) & (pts <= hi), axis=1).mean())
                clo, chi = pts.min(axis=0) - self.config.box_margin, pts.max(axis=0) + self.config.box_margin
                in_cand = float(np.all((pred >= clo) & (pred <= chi), axis=1).mean())
                overlap = max(in_track, in_cand)
                if overlap >= self.config.min_overlap:
                    pairs.append((overlap, track_id, i))
        matches: dict[int, int] = {}
        for _, track_id, i in sorted(pairs, reverse=True):
            if track_id not in matches and i not in matches.values():
                matches[track_id] = i
        return matches

    def _track_trees(self, states: list[TrackState]) -> list[list[cKDTree]]:
        """Per live track, k-d trees of its points this frame and of its last whole shape at its pose."""
        out = []
        for state in states:
            if state.status is TrackStatus.LOST:
                continue
            shapes = [state.points]
            track = self._tracks.get(state.track_id)
            if track is not None:
                shapes.append(self._transformed(track, self._estimate(track), full=True))
            out.append([cKDTree(shape) for shape in shapes if len(shape)])
        return out

    def _piece_of_track(self, cand: Candidate, trees: list[list[cKDTree]], share: float = 0.3) -> bool:
        """Whether ``share`` of the cluster's voxels lie within ``piece_radius`` of one live track."""
        if not len(cand.points):
            return False
        for track in trees:
            near = np.zeros(len(cand.points), bool)
            for tree in track:
                dist, _ = tree.query(cand.points, k=1, distance_upper_bound=self.config.piece_radius)
                near |= np.isfinite(dist)
            if near.mean() >= share:
                return True
        return False

    def _drop_duplicates(self, states: list[TrackState]) -> None:
        """A live track without a cluster whose points lie on another live track's is that object a
        second time: dropped (reported lost once). It got there by following the object's points with
        the ICP after losing its cluster (the object jumped away from a drifted filter, a new track
        started there); matched to nothing, it stayed "visible" on the other's object for ever, two
        tracks in front of one object (issue 17, F12). Matched tracks hold distinct clusters and stay;
        of two unmatched ones the younger goes."""
        live = [s for s in states if s.status is not TrackStatus.LOST and len(s.points)]
        unmatched = [s for s in live if s.candidate is None]
        unmatched.sort(key=lambda s: self._tracks[s.track_id].age)
        for state in unmatched:
            others = [o for o in live if o is not state]
            if not others:
                break
            near = np.zeros(len(state.points), bool)
            for other in others:
                dist, _ = cKDTree(other.points).query(
                    state.points, k=1, distance_upper_bound=self.config.piece_radius
                )
                near |= np.isfinite(dist)
            if near.mean() >= self.config.duplicate_share:
                state.status = TrackStatus.LOST
                del self._tracks[state.track_id]
                live.remove(state)

    def _remember_hand(self, reaching: list[FloatArray]) -> None:
        """Keep a bounded subset of this frame's reaching voxels (an empty frame is remembered too)."""
        points = np.concatenate(reaching) if reaching else np.zeros((0, 3), np.float32)
        if len(points) > self.config.hand_memory_points:
            points = points[self._rng.choice(len(points), self.config.hand_memory_points, replace=False)]
        self._hand_memory.append(points)

    def _in_hand(self, cand: Candidate, reaching: list[FloatArray]) -> bool:
        if cand.flags & {Flag.REACHES_OUTSIDE, Flag.TOUCHES_BORDER}:
            return True
        for arm in reaching:
            if arm is not cand.points and len(arm):
                dist, _ = cKDTree(arm).query(cand.points, k=1, distance_upper_bound=self.config.hand_margin)
                if np.isfinite(dist).any():
                    return True
        return False

    def _choose_focus(self, states: list[TrackState]) -> None:
        """Mark the moving tracks; the focus: the one moving most, else the previous one, else the largest."""
        alive = [s for s in states if s.status is not TrackStatus.LOST]
        if not alive:
            self.focus_id = None
            return
        self._mark_moving(alive)
        movers = [s for s in alive if s.moving]
        if movers:
            self.focus_id = max(movers, key=lambda s: s.motion).track_id
        elif self.focus_id not in {s.track_id for s in alive}:
            self.focus_id = max(alive, key=lambda s: len(s.points)).track_id

    def _mark_moving(self, alive: list[TrackState]) -> None:
        """``moving``: seen whole at places ``min_motion`` apart within the last ``motion_window`` frames.

        The extent is taken over the whole window, so an object stays moving for up to one window
        (10 frames, 0.7 s at 15 Hz) after it stops: a user who lifts an object and holds it up for a
        moment still means it, and the flag does not flicker between the strokes of a showing; an object
        put down goes still within that time. The extent, not the path: the frame-to-frame jitter of a
        standing object's centroid (1-4 mm) sums to 1.5-3 cm over a path of 10 frames. Only where the
        object is seen whole (``min_cover``): an arm passing over or next to a standing object hides part
        of it, and the pose of what is left wanders with the arm. A track younger than the window has no
        motion history worth comparing (its first frames re-anchor on a cluster still taking shape, or it
        is fingertips): it is not moving while an older track is in view, so the flag always agrees with
        the focus.
        """
        window = self.config.motion_window
        settled = [s for s in alive if len(self._tracks[s.track_id].history) >= window]
        for state in settled or alive:
            state.moving = state.motion >= self.config.min_motion


def _motion(track: _Track) -> float:
    if len(track.history) < 2:
        return 0.0
    positions = np.array(track.history)[:, :3]
    return float(np.linalg.norm(positions[:, None] - positions[None], axis=2).max())


def _tuple(v: npt.NDArray[np.floating]) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def supported(cand: Candidate, result: SegmentResult, gap: float) -> bool:
    """Whether a cluster's lowest points rest on the table or on another cluster (within ``gap``)."""
    if result.plane is None or not len(cand.points):
        return True
    a, b, c, d = result.plane.coefficients
    height = cand.points @ np.array([a, b, c], np.float32) + np.float32(d)
    if float(height.min()) <= gap:
        return True
    low = cand.points[height <= float(height.min()) + 0.01]
    for other in result.candidates:
        if other is not cand and len(other.points):
            dist, _ = cKDTree(other.points).query(low, k=1, distance_upper_bound=gap)
            if np.isfinite(dist).any():
                return True
    return False
