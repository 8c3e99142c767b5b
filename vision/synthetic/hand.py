"""A hand-and-forearm shape that reaches in from the user's side of the table and holds the object.

It is a composite of the same primitives as the objects: a sleeve, a forearm, a palm, four fingers and
a thumb. In its own frame the fingers point along +x, the palm is the plane x-y at z = 0 (palm facing
-z) and the arm runs back along -x. Its skin and sleeve colours vary per showing, as users do.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from vision.synthetic.catalog import Material
from vision.synthetic.scene import HAND, Surface
from vision.synthetic.shapes import Mesh, capsule, ellipsoid

F64 = npt.NDArray[np.float64]
SKIN_TONES = ((0.96, 0.80, 0.69), (0.87, 0.67, 0.52), (0.70, 0.50, 0.36), (0.45, 0.30, 0.21))
SLEEVES = ((0.15, 0.2, 0.45), (0.5, 0.5, 0.5), (0.6, 0.15, 0.15), (0.1, 0.1, 0.1), (0.85, 0.85, 0.8))
SKIN = Material(specular=0.08, shininess=12.0)
CLOTH = Material(specular=0.0, shininess=1.0)
FINGER_REACH = 0.075  # palm centre to curled fingertips along the fingers (m), before per-hand scaling


def _pose(x: float, y: float, z: float, ry: float = 0.0, rz: float = 0.0, rx: float = 0.0) -> F64:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("yzx", [ry, rz, rx], degrees=True).as_matrix()
    m[:3, 3] = (x, y, z)
    return m


def hand_parts(rng: np.random.Generator) -> list[Surface]:
    """The hand's surfaces in the hand frame (label HAND), with a random skin tone and sleeve colour."""
    skin = SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]
    sleeve = SLEEVES[int(rng.integers(len(SLEEVES)))]
    size = rng.uniform(0.9, 1.1)
    along_x = _pose(0, 0, 0, ry=90)  # capsules are built along z; turn them onto x
    pieces: list[tuple[Mesh, tuple[float, float, float], Material]] = [
        (capsule(0.034, 0.22).transformed(_pose(-0.19, 0, 0.02) @ along_x), skin, SKIN),
        (capsule(0.045, 0.3).transformed(_pose(-0.45, 0, 0.025) @ along_x), sleeve, CLOTH),
        (ellipsoid([0.05, 0.043, 0.018]).transformed(_pose(0.0, 0, 0)), skin, SKIN),
    ]
    curl = rng.uniform(15, 45)
    for i, y in enumerate((-0.03, -0.01, 0.01, 0.03)):
        length = (0.045, 0.055, 0.058, 0.052)[i]
        finger = capsule(0.0085, length).transformed(_pose(length / 2, 0, 0) @ along_x)
        pieces.append((finger.transformed(_pose(0.048, y, -0.004, ry=curl)), skin, SKIN))
    thumb = capsule(0.01, 0.045).transformed(_pose(0.0225, 0, 0) @ along_x)
    pieces.append((thumb.transformed(_pose(0.015, 0.045, -0.01, rz=55, ry=20)), skin, SKIN))
    scale = np.diag([size, size, size, 1.0])
    return [Surface(m.transformed(scale), c, [], mat, HAND) for m, c, mat in pieces]


def grasp_pose(target: F64, radius: float, azimuth_deg: float, elevation_deg: float) -> F64:
    """Hand -> world pose that puts the palm against a point ``radius`` from ``target``'s vertical axis.

    ``azimuth_deg`` is the direction (in the table plane, from +x) the user reaches in from; the arm
    rises towards the user by ``elevation_deg``. The palm is vertical, facing the object.
    """
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    towards_user = np.array([math.cos(az), math.sin(az), 0.0])
    forward = -towards_user * math.cos(el) - np.array([0.0, 0.0, math.sin(el)])  # fingers point here
    palm_normal = np.cross(forward, [0.0, 0.0, 1.0])  # the hand frame's -z
    palm_normal /= np.linalg.norm(palm_normal)
    z_axis = -palm_normal
    y_axis = np.cross(z_axis, forward)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = forward, y_axis, z_axis
    # palm beside the object, far enough that the curled fingertips end about at its surface
    pose[:3, 3] = target + towards_user * (radius + FINGER_REACH)
    return pose
