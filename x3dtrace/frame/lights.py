"""Light kinds, declared once each, and their per-light factors over hit points.

A :class:`LightKind` says everything the pipeline needs to know about one X3D
light node type: how flatten builds its world-space :class:`Light`
(``from_node``), its factors at points (``factors``: X3D-NOTES section 1.1, the
unit vector L from the point to the light and ``on·att·spot`` — radius test,
attenuation ``1/max(a1 + a2·dL + a3·dL², 1)`` and the linear spot factor, with dL
measured in the light's own frame), the directions and distances of shadow rays
toward it (``toward``) and the id the compiled kernel
(:mod:`x3dtrace.shading.kernels`) branches on.  :data:`LIGHT_KINDS` holds them by
X3D node type name; :func:`kind_of` finds a :class:`Light`'s by its ``kind``.
A new light type is declared in :mod:`x3dtrace.model.nodes` (role "light"),
gets a record here, and a branch on its ``kernel_id`` in the kernel.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from x3dtrace.animation.values import FieldValues
from x3dtrace.frame.types import Light
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import X3DError
from x3dtrace.model.nodes import Node


@dataclasses.dataclass(frozen=True)
class LightKind:
    """One kind of light.

    name : :attr:`Light.kind` ("directional", "point", "spot")
    node_type : the X3D node type it is built from
    kernel_id : what the compiled light loop branches on
    own_fields(node, values, world) -> the Light fields of this kind (keyword arguments
        of :func:`_light`: direction, location, attenuation, radius, beam_width, cutoff)
    factors(light, points (m, 3)) -> L (m, 3) unit, on·att·spot (m,)
    toward(light, origins (m, 3)) -> unit directions (m, 3), distances (m,) (inf: none)
    """

    name: str
    node_type: str
    kernel_id: int
    own_fields: Callable[[Node, FieldValues, np.ndarray], dict]
    factors: Callable[[Light, np.ndarray], tuple[np.ndarray, np.ndarray]]
    toward: Callable[[Light, np.ndarray], tuple[np.ndarray, np.ndarray]]

    def from_node(self, node: Node, values: FieldValues, world: np.ndarray) -> Light:
        """The world-space :class:`Light` of ``node`` under the transform ``world``."""
        return _light(self.name, node, values, world, **self.own_fields(node, values, world))


# -- from the node ----------------------------------------------------------------------
def _world_direction(node: Node, values: FieldValues, world: np.ndarray) -> np.ndarray:
    return tf.unitize(tf.apply_vectors(world[:3, :3], np.asarray(values.get(node, "direction"),
                                                                 float)),
                      np.array([0.0, 0.0, -1.0]))


def _pointlike(node: Node, values: FieldValues, world: np.ndarray) -> dict:
    """location, attenuation and radius of a PointLight or SpotLight."""
    location = tf.apply_points(world, np.asarray(values.get(node, "location"), float)[None])[0]
    attenuation = np.maximum(np.asarray(values.get(node, "attenuation"), float), 0.0)
    radius = float(values.get(node, "radius"))
    if radius < 0:
        raise X3DError(f"radius must be ≥ 0, got {radius:g}", node.loc, node.label(), "radius")
    return {"location": location, "attenuation": attenuation, "radius": radius}


def _light(kind: str, node: Node, values: FieldValues, world: np.ndarray,
           direction=None, location=None, attenuation=None, radius=math.inf, beam_width=0.0,
           cutoff=0.0) -> Light:
    """A Light: the fields every light has, and the kind's own (unset: zero location and
    direction, no attenuation, no radius limit, no cone)."""
    def get(name):
        return values.get(node, name)

    try:
        light_from_world = np.linalg.inv(world)
    except np.linalg.LinAlgError:
        light_from_world = np.linalg.pinv(world)
    intensity = float(get("intensity"))
    if intensity < 0:
        raise X3DError(f"intensity must be ≥ 0, got {intensity:g}", node.loc, node.label(),
                       "intensity")
    return Light(kind, np.asarray(get("color"), float), intensity,
                 float(np.clip(get("ambientIntensity"), 0.0, 1.0)),
                 np.zeros(3) if location is None else location,
                 np.zeros(3) if direction is None else direction,
                 np.array([1.0, 0.0, 0.0]) if attenuation is None else attenuation,
                 radius, beam_width, cutoff, light_from_world, bool(get("shadows")),
                 node.label(), float(np.clip(get("shadowIntensity"), 0.0, 1.0)))


def _directional_fields(node: Node, values: FieldValues, world: np.ndarray) -> dict:
    return {"direction": _world_direction(node, values, world)}


def _spot_fields(node: Node, values: FieldValues, world: np.ndarray) -> dict:
    direction = _world_direction(node, values, world)
    pointlike = _pointlike(node, values, world)
    cutoff = float(values.get(node, "cutOffAngle"))
    beam = min(float(values.get(node, "beamWidth")), cutoff)   # beamWidth > cutOffAngle → cutOffAngle
    return {"direction": direction, **pointlike, "beam_width": beam, "cutoff": cutoff}


def headlight(forward: np.ndarray) -> Light:
    """X3D-NOTES 1.4: a global DirectionalLight along the view direction (no shadows)."""
    return Light(LIGHT_KINDS["DirectionalLight"].name, np.ones(3), 1.0, 0.0, np.zeros(3), forward,
                 np.array([1.0, 0.0, 0.0]), math.inf, 0.0, 0.0, np.eye(4), False, "headlight")


# -- factors at points ------------------------------------------------------------------
def _directional_factors(light: Light, points: np.ndarray):
    m = len(points)
    return np.broadcast_to(-light.direction, (m, 3)), np.ones(m)


def _attenuated(light: Light, points: np.ndarray, fallback: np.ndarray):
    """L (``fallback`` at the light itself) and on·att of a light with a location."""
    L = tf.unitize(light.location - points, fallback)
    # dL in the light's coordinate system (X3D-NOTES section 3).
    local = tf.apply_points(light.light_from_world, points)
    location_local = tf.apply_points(light.light_from_world, light.location[None])[0]
    d_light = np.linalg.norm(local - location_local, axis=1)
    a = light.attenuation
    factor = 1.0 / np.maximum(a[0] + a[1] * d_light + a[2] * d_light * d_light, 1.0)
    return L, np.where(d_light <= light.radius, factor, 0.0)


def _point_factors(light: Light, points: np.ndarray):
    return _attenuated(light, points, np.array([0, 0, 1.0]))


def _spot_factors(light: Light, points: np.ndarray):
    L, factor = _attenuated(light, points, -light.direction)
    cos_angle = np.clip(-np.einsum("ij,j->i", L, light.direction), -1.0, 1.0)
    angle = np.arccos(cos_angle)
    if light.cutoff > light.beam_width:
        ramp = (angle - light.cutoff) / (light.beam_width - light.cutoff)
    else:
        ramp = np.ones(len(points))
    spot = np.where(angle >= light.cutoff, 0.0, np.where(angle <= light.beam_width, 1.0, ramp))
    return L, factor * spot


# -- shadow rays --------------------------------------------------------------------------
def _toward_direction(light: Light, origins: np.ndarray):
    directions = np.ascontiguousarray(np.broadcast_to(-light.direction, origins.shape))
    return directions, np.full(len(origins), np.inf)


def _toward_location(light: Light, origins: np.ndarray):
    vec = light.location - origins
    distance = np.linalg.norm(vec, axis=1)
    return vec / np.maximum(distance, 1e-300)[:, None], distance


# -- the kinds -------------------------------------------------------------------------------
#: Every light kind, by X3D node type name.
LIGHT_KINDS: dict[str, LightKind] = {kind.node_type: kind for kind in (
    LightKind("directional", "DirectionalLight", 0, _directional_fields, _directional_factors,
              _toward_direction),
    LightKind("point", "PointLight", 1, _pointlike, _point_factors, _toward_location),
    LightKind("spot", "SpotLight", 2, _spot_fields, _spot_factors, _toward_location),
)}
_BY_NAME = {kind.name: kind for kind in LIGHT_KINDS.values()}


def kind_of(light: Light) -> LightKind:
    """The :class:`LightKind` of a :class:`Light`."""
    return _BY_NAME[light.kind]


def light_from_node(node: Node, values: FieldValues, world: np.ndarray) -> Light:
    """The world-space :class:`Light` of a light node under the transform ``world``."""
    return LIGHT_KINDS[node.type_name].from_node(node, values, world)


def light_factors(light: Light, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """L (m, 3) float64 unit, and ``on·att·spot`` (m,) float64, for points (m, 3)."""
    return kind_of(light).factors(light, points)


def toward_light(light: Light, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (m, 3) from ``origins`` to ``light`` and the distance to it
    (m,) float64: inf for a DirectionalLight."""
    return kind_of(light).toward(light, origins)
