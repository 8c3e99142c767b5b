"""Table-top segmentation on hand-made scenes ray-cast with Open3D, and every bad-input case."""

from __future__ import annotations

import dataclasses

import numpy as np
import open3d as o3d
import pytest

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.segment import Flag, SegmentConfig, SegmentStatus, segment

Box = tuple[tuple[float, float, float], tuple[float, float, float], tuple[int, int, int]]  # min, size, rgb
TABLE: Box = ((-0.6, -0.3, -0.03), (1.2, 0.8, 0.03), (150, 110, 70))
FLOOR: Box = ((-3.0, -3.0, -0.76), (6.0, 6.0, 0.01), (90, 90, 90))


def render_scene(
    boxes: list[Box],
    intrinsics: CameraIntrinsics | None = None,
    height: float = 0.55,
    distance: float = 0.7,
    noise: float = 0.0,
    seed: int = 0,
) -> RGBDFrame:
    """Ray-cast axis-aligned boxes (world z up, table top at z = 0) from a head camera looking at the origin.

    The camera stands ``distance`` behind and ``height`` above the table centre (Part et al.'s Tiago set-up),
    so it looks down by about 38 degrees. Colours are flat per box with a little pixel noise.
    """
    k = intrinsics or CameraIntrinsics.default()
    scene = o3d.t.geometry.RaycastingScene()
    colors = [np.zeros(3)]
    for lo, size, rgb in boxes:
        mesh = o3d.geometry.TriangleMesh.create_box(*size)
        mesh.translate(lo)
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
        colors.append(np.asarray(rgb, float))
    eye, target = np.array([0.0, -distance, height]), np.zeros(3)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    world_to_cam = np.eye(4)
    world_to_cam[:3, :3] = np.stack([right, down, forward])
    world_to_cam[:3, 3] = -world_to_cam[:3, :3] @ eye
    rays = scene.create_rays_pinhole(
        o3d.core.Tensor.from_numpy(k.matrix()), o3d.core.Tensor.from_numpy(world_to_cam), k.width, k.height
    )
    hit = scene.cast_rays(rays)
    depth = hit["t_hit"].numpy().astype(np.float32)  # camera-z of every ray is 1, so t is the depth
    ids = hit["geometry_ids"].numpy().astype(np.int64)
    rng = np.random.default_rng(seed)
    valid = np.isfinite(depth)
    depth = np.where(valid, depth + rng.normal(0, noise, depth.shape).astype(np.float32), np.nan)
    lut = np.stack(colors)
    color = lut[np.where(valid, ids + 1, 0)] + rng.normal(0, 3, (*depth.shape, 3))
    frame = RGBDFrame(np.clip(color, 0, 255).astype(np.uint8), depth.astype(np.float32), k)
    frame.metadata["ids"] = np.where(valid, ids, -1)
    return frame


def cube(x: float, y: float, size: float, rgb: tuple[int, int, int] = (200, 30, 30), z: float = 0.0) -> Box:
    return (x - size / 2, y - size / 2, z), (size, size, size), rgb


def usable(result):
    return [c for c in result.candidates if c.usable]


def test_two_objects_on_a_table_are_two_candidates_with_accurate_masks() -> None:
    frame = render_scene([TABLE, FLOOR, cube(-0.15, 0.0, 0.08), cube(0.15, 0.05, 0.06, (30, 30, 200))])
    result = segment(frame)
    assert result.status is SegmentStatus.OK and result.plane is not None
    _a, b, _c, _ = result.plane.coefficients
    assert abs(np.degrees(np.arccos(abs(b)))) == pytest.approx(38, abs=4)  # the table, seen from the head
    objects = sorted(usable(result), key=lambda c: c.centroid[0])
    assert len(objects) == 2
    ids = np.asarray(frame.metadata["ids"])
    for obj, geometry in zip(objects, (2, 3), strict=False):
        truth = ids == geometry
        iou = (obj.mask & truth).sum() / (obj.mask | truth).sum()
        assert iou > 0.85
        assert not obj.flags
    assert objects[0].centroid[0] < 0 < objects[1].centroid[0]


def test_objects_are_never_inside_the_plane() -> None:
    frame = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.08)], noise=0.002)
    result = segment(frame)
    assert len(usable(result)) == 1
    ids = np.asarray(frame.metadata["ids"])
    for cand in result.candidates:
        assert (ids[cand.mask] == 0).mean() < 0.05  # geometry 0 is the table


def test_arm_reaching_in_from_outside_the_table_is_flagged() -> None:
    arm: Box = ((0.05, -0.05, 0.02), (0.8, 0.07, 0.07), (220, 170, 140))  # runs off the table's right end
    frame = render_scene(
        [TABLE, FLOOR, cube(-0.2, 0.0, 0.08), arm], intrinsics=None, distance=0.9, height=0.7
    )
    result = segment(frame)
    flags = {c.centroid[0] > 0: c.flags for c in usable(result)}
    assert Flag.REACHES_OUTSIDE in flags[True]
    assert Flag.REACHES_OUTSIDE not in flags[False]


def test_border_and_tiny_clusters_are_marked_not_used() -> None:
    stick: Box = ((-0.2, 0.1, 0.0), (0.01, 0.01, 0.04), (0, 200, 0))  # a few voxels: below min_cluster_size
    frame = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.07), cube(0.55, -0.05, 0.1), stick])
    result = segment(frame)
    by_x = {round(c.centroid[0], 1): c for c in result.candidates}
    assert Flag.TOUCHES_BORDER in next(c for x, c in by_x.items() if x > 0.4).flags
    tiny = [c for c in result.candidates if Flag.TOO_SMALL in c.flags]
    assert tiny and not tiny[0].usable
    centre = next(c for x, c in by_x.items() if abs(x) < 0.1)
    assert not centre.flags


def test_empty_frame() -> None:
    k = CameraIntrinsics(0, 0, 1.0, 1.0, 0.0, 0.0)
    frame = RGBDFrame(np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.float32), k)
    assert segment(frame).status is SegmentStatus.EMPTY


def test_all_nan_depth() -> None:
    frame = render_scene([TABLE])
    frame = dataclasses.replace(frame, depth=np.full_like(frame.depth, np.nan))
    result = segment(frame)
    assert result.status is SegmentStatus.ALL_NAN and "no valid pixel" in result.message


def test_nothing_in_the_region_of_interest() -> None:
    frame = render_scene([TABLE], distance=3.0, height=2.0)  # everything beyond the pass-through box
    assert segment(frame).status is SegmentStatus.EMPTY


def test_no_horizontal_plane() -> None:
    wall: Box = ((-2.0, 0.3, -1.0), (4.0, 0.02, 3.0), (200, 200, 200))  # faces the camera
    frame = render_scene([wall])
    result = segment(frame)
    assert result.status is SegmentStatus.NO_PLANE and result.plane is None


def test_plane_with_nothing_on_it() -> None:
    result = segment(render_scene([TABLE, FLOOR], noise=0.002))
    assert result.status is SegmentStatus.NO_OBJECTS
    assert result.plane is not None and result.plane.inliers > 1000


def test_huge_cloud_is_subsampled_and_says_so() -> None:
    small = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.08)])
    scale = 4  # a 2560x1920 frame, 4.9 M points
    k = small.intrinsics
    big_k = CameraIntrinsics(
        k.width * scale, k.height * scale, k.fx * scale, k.fy * scale, k.cx * scale, k.cy * scale
    )
    frame = RGBDFrame(
        np.repeat(np.repeat(small.color, scale, 0), scale, 1),
        np.repeat(np.repeat(small.depth, scale, 0), scale, 1),
        big_k,
    )
    result = segment(frame)  # the stride follows the focal length: the same spacing in metres
    assert result.status is SegmentStatus.OK and result.stride == 12 and not result.notes
    assert len(usable(result)) == 1
    capped = segment(frame, SegmentConfig(max_points=20_000))
    assert any("huge cloud" in note for note in capped.notes) and capped.stride > 12
    assert len(usable(capped)) == 1


def test_garbage_depth_gives_a_typed_result() -> None:
    frame = render_scene([TABLE])
    rng = np.random.default_rng(1)
    frame = dataclasses.replace(frame, depth=rng.uniform(-5, 5, frame.depth.shape).astype(np.float32))
    assert segment(frame).status in set(SegmentStatus)


def test_config_changes_the_prism() -> None:
    frame = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.08)])
    assert len(usable(segment(frame, SegmentConfig(prism_max=0.6)))) == 1
    assert segment(frame, SegmentConfig(prism_min=0.1)).status is SegmentStatus.NO_OBJECTS
