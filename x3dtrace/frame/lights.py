"""Per-light factors of the X3D lighting equation, vectorised over hit points.

For each light (X3D-NOTES section 1.1): the unit vector L from the point to
the light, and the product ``on·att·spot`` — radius test, attenuation
``1/max(a1 + a2·dL + a3·dL², 1)`` and the linear spot factor — with dL
measured in the light's own frame.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.frame.types import Light
from x3dtrace.model import transforms as tf


def light_factors(light: Light, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """L (m, 3) float64 unit, and ``on·att·spot`` (m,) float64, for points (m, 3)."""
    m = len(points)
    if light.kind == "directional":
        return np.broadcast_to(-light.direction, (m, 3)), np.ones(m)
    to_light = light.location - points
    L = tf.unitize(to_light, -light.direction if light.kind == "spot" else np.array([0, 0, 1.0]))
    # dL in the light's coordinate system (X3D-NOTES section 3).
    local = tf.apply_points(light.light_from_world, points)
    location_local = tf.apply_points(light.light_from_world, light.location[None])[0]
    d_light = np.linalg.norm(local - location_local, axis=1)
    a = light.attenuation
    factor = 1.0 / np.maximum(a[0] + a[1] * d_light + a[2] * d_light * d_light, 1.0)
    factor = np.where(d_light <= light.radius, factor, 0.0)
    if light.kind == "spot":
        cos_angle = np.clip(-np.einsum("ij,j->i", L, light.direction), -1.0, 1.0)
        angle = np.arccos(cos_angle)
        if light.cutoff > light.beam_width:
            ramp = (angle - light.cutoff) / (light.beam_width - light.cutoff)
        else:
            ramp = np.ones(m)
        spot = np.where(angle >= light.cutoff, 0.0, np.where(angle <= light.beam_width, 1.0, ramp))
        factor = factor * spot
    return L, factor
