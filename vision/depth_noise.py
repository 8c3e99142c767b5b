"""The depth-noise model, owned here: axial noise of a Kinect-class sensor, sigma(z) = a + b (z - z0)².

Nguyen, Izadi and Lovell (2012): a = 1.2 mm, b = 1.9 mm/m², z0 = 0.4 m. The synthetic sensor draws its
noise from it (vision.synthetic.sensor), segmentation judges heights above the plane against it
(vision.segment) and the backbone's training augmentation scales it (vision.backbone.with_depth_noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class DepthNoise:
    a: float = 0.0012  # metres at z0
    b: float = 0.0019  # metres per square metre of distance from z0
    z0: float = 0.4  # metres

    def sigma(self, z: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Standard deviation (m) of the axial depth noise at distance ``z`` (m), in float64."""
        z = np.asarray(z, dtype=np.float64)
        return self.a + self.b * (z - self.z0) ** 2

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.a, self.b, self.z0)


KINECT = DepthNoise()
