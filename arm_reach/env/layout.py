"""Target layouts (SPEC section 3, paper Figure 2): rings of targets about the arm's base."""

from __future__ import annotations

import numpy as np

from arm_reach.config import TargetSetConfig


def target_set(config: TargetSetConfig, reach: float,
               base: np.ndarray = np.zeros(3)) -> np.ndarray:
    """(N, 3) world positions: for each elevation, each ring radius, each azimuth."""
    steps = 360.0 * np.arange(config.azimuths) / config.azimuths
    az = np.deg2rad(config.azimuth_offset_deg + steps)
    points = []
    for el in np.deg2rad(config.elevations_deg):
        for r in config.radii:
            d = r * reach
            points.append(np.stack([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az),
                                    np.full_like(az, d * np.sin(el))], axis=-1))
    return np.concatenate(points) + np.asarray(base, float)
