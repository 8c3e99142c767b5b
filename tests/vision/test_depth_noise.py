"""The depth-noise model has one owner (vision.depth_noise); the sensor and segmentation read it."""

from __future__ import annotations

import numpy as np

from vision.depth_noise import KINECT
from vision.segment import SegmentConfig
from vision.synthetic.sensor import SensorConfig


def test_sensor_and_segmentation_use_the_one_depth_noise_model() -> None:
    sensor = SensorConfig()
    assert (sensor.sigma_a, sensor.sigma_b, sensor.sigma_z0) == KINECT.as_tuple()
    assert SegmentConfig().depth_noise == KINECT.as_tuple()


def test_sigma_grows_with_the_square_of_the_distance_from_z0() -> None:
    z = np.array([0.4, 1.4, 2.4])
    assert np.allclose(KINECT.sigma(z), [0.0012, 0.0012 + 0.0019, 0.0012 + 4 * 0.0019])
    assert np.allclose(SensorConfig().sigma(z), KINECT.sigma(z))
