"""Sensors that need no user, evaluated from the bound camera and the scene at one time.

A browser generates these events itself, each frame, from where the viewer is
(ISO/IEC 19775-1 clause 22, Environmental sensor component; clause 9 for LoadSensor):

* **ProximitySensor** — the viewer is inside its box (``center``, ``size``, in the
  sensor's coordinate system, bounds included): ``isActive``, ``enterTime``,
  ``exitTime``; while inside, ``position_changed`` and ``orientation_changed`` are the
  viewer's position and orientation in the sensor's coordinate system.
* **VisibilitySensor** — its box meets the view frustum: ``isActive``, ``enterTime``,
  ``exitTime``.  The test is conservative (a box counts as visible unless all its 8
  corners lie outside one plane of the frustum), not occlusion-aware, for an image of
  aspect :data:`ASPECT` (the renderer's size is not known to the animation stage),
  between the NavigationInfo's near distance and its visibilityLimit.
* A sensor with ``enabled`` FALSE or a size with a component <= 0 senses nothing; one
  used in several places senses the union of its boxes.

The viewer is the viewpoint a browser binds: the first Viewpoint or OrthoViewpoint
of the main file in traversal order (as ``frame/flatten.py`` chooses it without
``--viewpoint``; a chosen ``--viewpoint`` or a camera override does not move it).
Everything here reads a ``values`` object with ``values.get(node, field)`` (a
:class:`~x3dtrace.animation.values.FieldValues`) and never writes the graph.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from x3dtrace.model import transforms as tf
from x3dtrace.model.nodes import Node, SceneGraph

#: Width / height of the view whose frustum VisibilitySensors are tested against.
ASPECT = 4.0 / 3.0

#: Sensors computed from the viewer (the rest of clause 22 and 20 stays silent).
REGION_SENSORS = ("ProximitySensor", "VisibilitySensor")


@dataclasses.dataclass(frozen=True)
class Viewer:
    """The bound camera at one time, in world coordinates.

    eye : (3,) float64; basis : (3, 3) float64, orthonormal columns right, up, back
    (the camera looks along −column 2); fov : the smaller dimension's angle (radians);
    ortho : (4,) minX minY maxX maxY for an OrthoViewpoint, else None; near, far :
    clipping distances (far may be inf).
    """

    eye: np.ndarray
    basis: np.ndarray
    fov: float
    ortho: np.ndarray | None
    near: float
    far: float


@dataclasses.dataclass
class Places:
    """Where the bound viewpoint and the sensors are: (node, world (4, 4)) lists."""

    viewpoints: list = dataclasses.field(default_factory=list)
    navigation: list = dataclasses.field(default_factory=list)
    sensors: list = dataclasses.field(default_factory=list)


def _visit(node: Node, world, values, places: Places, in_inline: bool) -> None:
    get = lambda f: values.get(node, f)  # noqa: E731
    roles = node.type.roles
    if "visible" in node.values and not get("visible"):
        return
    if node.type_name in REGION_SENSORS:
        places.sensors.append((node, world))
        return
    if "viewpoint" in roles:
        if not in_inline:
            places.viewpoints.append((node, world))
        return
    if "navigation" in roles:
        if not in_inline:
            places.navigation.append(node)
        return
    if "grouping" not in roles or "shape" in roles:
        return
    if "transform" in roles:
        world = world @ tf.transform_matrix(get("translation"), get("rotation"), get("scale"),
                                            get("scaleOrientation"), get("center"))
    name = node.type_name
    if name == "HAnimHumanoid":
        children = get("skeleton") + get("skin")
    elif name == "Switch":
        choice, all_children = get("whichChoice"), get("children")
        children = (all_children[choice],) if 0 <= choice < len(all_children) else ()
    elif name == "LOD":
        children = get("children")[:1]       # the first level, as flatten before the viewer
    else:
        children = get("children")
    inline = in_inline or "inline" in roles
    for child in children:
        _visit(child, world, values, places, inline)


def places(graph: SceneGraph, values) -> Places:
    """The viewpoints, NavigationInfos and region sensors drawn at ``values``' time,
    in traversal order, each with its world matrix (a USEd node once per place)."""
    out = Places()
    for root in graph.roots:
        _visit(root, tf.IDENTITY, values, out, False)
    return out


def viewer(graph: SceneGraph, values, found: Places | None = None) -> Viewer | None:
    """The bound camera at ``values``' time (X3D-NOTES section 4), or None when the
    viewpoint's transform is singular or its fieldOfView invalid (flatten reports it)."""
    found = found if found is not None else places(graph, values)
    vp, world = found.viewpoints[0] if found.viewpoints else (None, tf.IDENTITY)
    position, orientation, fov, ortho = (0.0, 0.0, 10.0), (0, 0, 1, 0), math.pi / 4, None
    near, far = 0.125, math.inf
    if found.navigation:
        nav = found.navigation[0]
        avatar = values.get(nav, "avatarSize")
        if len(avatar) and avatar[0] > 0:
            near = float(avatar[0]) / 2
        if values.get(nav, "visibilityLimit") > 0:
            far = float(values.get(nav, "visibilityLimit"))
    if vp is not None:
        position, orientation = values.get(vp, "position"), values.get(vp, "orientation")
        if vp.type_name == "OrthoViewpoint":
            ortho = np.asarray(values.get(vp, "fieldOfView"), float)
            if len(ortho) != 4:
                return None
        else:
            fov = float(values.get(vp, "fieldOfView"))
            if not 0.0 < fov < math.pi:
                return None
        if values.get(vp, "nearDistance") > 0:
            near = float(values.get(vp, "nearDistance"))
        if values.get(vp, "farDistance") > 0:
            far = float(values.get(vp, "farDistance"))
    m = world @ tf.translation_matrix(np.asarray(position, float)) @ tf.linear(
        tf.rotation_matrix(orientation))
    basis = m[:3, :3]
    norms = np.linalg.norm(basis, axis=0)
    if np.any(norms == 0) or not np.all(np.isfinite(m)):
        return None
    scale = float(np.cbrt(abs(np.prod(norms))))
    return Viewer(m[:3, 3].copy(), basis / norms, fov,
                  None if ortho is None else ortho * scale, near * scale, far * scale)


def _box_corners(center, size) -> np.ndarray:
    """(8, 3) corners of the box ``center`` ± ``size``/2."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return np.asarray(center, float) + 0.5 * signs * np.asarray(size, float)


def _senses(node: Node, values) -> bool:
    return bool(values.get(node, "enabled")) and bool(np.all(
        np.asarray(values.get(node, "size"), float) > 0))


def inside(node: Node, world: np.ndarray, values, view: Viewer) -> np.ndarray | None:
    """The viewer's position in the ProximitySensor's coordinate system (3,) if it is
    inside the box (bounds included), else None."""
    if view is None or not _senses(node, values):
        return None
    try:
        local = np.linalg.solve(world, np.append(view.eye, 1.0))[:3]
    except np.linalg.LinAlgError:
        return None
    half = 0.5 * np.asarray(values.get(node, "size"), float)
    if np.all(np.abs(local - np.asarray(values.get(node, "center"), float)) <= half):
        return local
    return None


def local_orientation(world: np.ndarray, view: Viewer) -> tuple[float, float, float, float]:
    """The viewer's orientation in the coordinate system of ``world`` as axis-angle
    (x, y, z, angle): the rotation taking the unrotated camera to the viewer."""
    m3 = world[:3, :3]
    norms = np.linalg.norm(m3, axis=0)
    rot = (m3 / np.where(norms > 0, norms, 1.0)).T @ view.basis       # sensor ← view
    u, _, vt = np.linalg.svd(rot)
    rot = u @ vt                                   # nearest rotation (shear, mirror aside)
    angle = math.acos(max(-1.0, min(1.0, (np.trace(rot) - 1.0) / 2.0)))
    if angle < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if np.linalg.norm(axis) < 1e-9:                # angle π: the axis from the symmetric part
        k = int(np.argmax(np.diag(rot)))
        axis = rot[:, k] + np.eye(3)[k]
    axis = axis / np.linalg.norm(axis)
    return (float(axis[0]), float(axis[1]), float(axis[2]), float(angle))


def in_view(node: Node, world: np.ndarray, values, view: Viewer) -> bool:
    """Does the VisibilitySensor's box meet the view frustum (conservative test)?"""
    if view is None or not _senses(node, values):
        return False
    corners = tf.apply_points(world, _box_corners(values.get(node, "center"),
                                                  values.get(node, "size")))
    v = (corners - view.eye) @ view.basis          # (8, 3) camera coordinates
    depth = -v[:, 2]
    outside = [depth < view.near, depth > view.far]
    if view.ortho is not None:
        min_x, min_y, max_x, max_y = view.ortho
        cx, cy = (min_x + max_x) / 2, (min_y + max_y) / 2
        hx, hy = (max_x - min_x) / 2, (max_y - min_y) / 2
        if hx / hy < ASPECT:
            hx = hy * ASPECT
        else:
            hy = hx / ASPECT
        outside += [v[:, 0] < cx - hx, v[:, 0] > cx + hx, v[:, 1] < cy - hy, v[:, 1] > cy + hy]
    else:
        ty = math.tan(view.fov / 2)
        tx = ty * ASPECT                           # fieldOfView is the smaller dimension's
        outside += [v[:, 0] > tx * depth, v[:, 0] < -tx * depth,
                    v[:, 1] > ty * depth, v[:, 1] < -ty * depth]
    return not any(bool(np.all(o)) for o in outside)


def sense(graph: SceneGraph, values, found: Places | None = None):
    """Each region sensor's reading at ``values``' time: ``{serial: (node, active,
    position, orientation)}`` where position/orientation are a ProximitySensor's
    viewer pose in its coordinate system while active (else None)."""
    found = found if found is not None else places(graph, values)
    view = viewer(graph, values, found)
    out = {}
    for node, world in found.sensors:
        previous = out.get(node.serial)
        if previous is not None and previous[1]:
            continue                               # the union of a USEd sensor's boxes
        if node.type_name == "ProximitySensor":
            local = inside(node, world, values, view)
            if local is not None:
                out[node.serial] = (node, True, tuple(float(x) for x in local),
                                    local_orientation(world, view))
                continue
        elif in_view(node, world, values, view):
            out[node.serial] = (node, True, None, None)
            continue
        out[node.serial] = (node, False, None, None)
    return out


def load_events(graph: SceneGraph, nodes) -> list:
    """The LoadSensors' events at load (t = 0): ``[(node, field, value), ...]``.

    Every node of ``watchList`` was read when the scene loaded (an Inline that gave no
    nodes counts as not loaded); ``progress`` is the loaded share, ``isLoaded`` TRUE
    when all loaded (then ``loadTime`` 0), FALSE otherwise; an empty watchList or a
    disabled sensor sends nothing."""
    events = []
    for node in nodes:
        if node.type_name != "LoadSensor" or not node["enabled"] or not node["watchList"]:
            continue
        watched = node["watchList"]
        loaded = [not (w.type_name == "Inline" and not w["children"]) for w in watched]
        share = sum(loaded) / len(loaded)
        events.append((node, "progress", float(share)))
        events.append((node, "isLoaded", all(loaded)))
        if all(loaded):
            events.append((node, "loadTime", 0.0))
        events.append((node, "isActive", False))
    return events
