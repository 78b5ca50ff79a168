"""Shapes at one instant: each instance's local mesh from the tessellation cache (as
finely as the image needs: segments chosen from the shape's size on screen), its
line and point geometry, and the one concatenated world mesh."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from x3dtrace.animation.values import FieldValues
from x3dtrace.frame.camera import Camera
from x3dtrace.frame.types import (
    ShapeInstance,
    WorldLines,
    WorldMesh,
)
from x3dtrace.geometry import tessellate as tess
from x3dtrace.geometry.lines import line_mesh
from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model import memory
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import GeometryError, X3DError, warn
from x3dtrace.model.nodes import Node

#: What a mesh costs a frame in all, per triangle, as the memory budget counts it before
#: tessellating (from :func:`x3dtrace.geometry.tessellate.triangle_bound`): the larger of
#: the tessellation's own peak (measured on a 400k-triangle IndexedFaceSet: 267 bytes,
#: 322 with a creaseAngle) and what stays (the local mesh, 156, its copy in the world
#: mesh, 164, and Embree's, 84 to 116: 450 measured).
MESH_BYTES_PER_TRIANGLE = 512
#: ... and more for per-corner colours (a Color node: 96 bytes in the local mesh and 96
#: in the world mesh; measured 395 at the tessellation's peak, 640 in all).
COLOR_BYTES_PER_TRIANGLE = 192
#: Bytes per triangle of Embree's scene: its float32 copy of the mesh and its tree
#: (84 to 116 measured on 1 M and 3 M triangles, ``x3dtrace.trace.accel.Accelerator``).
EMBREE_BYTES_PER_TRIANGLE = 128


def mesh_nbytes(mesh: LocalMesh) -> int:
    """Bytes of a mesh's arrays (positions, triangles, normals, colours, coordinates)."""
    return sum(a.nbytes for a in (mesh.positions, mesh.triangles, mesh.normals, mesh.colors,
                                  mesh.texcoords) if a is not None)


def instance_nbytes(mesh: LocalMesh) -> int:
    """Bytes one instance of ``mesh`` adds to a frame: its copy in the world mesh (the
    same arrays, and the shape index of each triangle, 8 bytes) and in Embree's scene
    (what :meth:`TessellationCache.get` charges for each)."""
    return mesh_nbytes(mesh) + mesh.n_triangles * (8 + EMBREE_BYTES_PER_TRIANGLE)


class TessellationCache:
    """Local meshes keyed by (geometry node, segments, identity of its field values).

    Field values are immutable arrays, and an animated value is a new object,
    so the key changes exactly when the geometry does.  The cache holds the
    values it was keyed by, so an ``id`` is never reused while cached.

    Each mesh a frame asks for is charged to the active memory budget
    (:mod:`x3dtrace.model.memory`): a new one from its node's triangle bound before it
    is tessellated (:data:`MESH_BYTES_PER_TRIANGLE`), then at its size, and every
    instance at what it adds to the world mesh and Embree's scene
    (:func:`instance_nbytes`); over the budget is an X3DError naming the node.
    """

    #: Versions kept per (node, segments): an animated mesh makes a new one every
    #: frame, and only the current and previous are likely to be asked for again.
    VERSIONS = 2

    def __init__(self, max_entries: int = 4096):
        self._entries: dict = {}
        self._max = max_entries
        self._versions: dict = {}        # (serial, segments) → keys, oldest first
        self._last_world = None          # (key, local meshes kept alive, WorldMesh)
        self._calls = itertools.count()  # tells the instances' memory charges apart

    def world_mesh(self, instances, local_meshes, uv_matrices, build) -> "WorldMesh":
        """The frame's concatenated world mesh, reused as the same object when no
        shape moved or changed since the previous frame (so its Embree scene can
        be reused too); ``build()`` makes a new one otherwise."""
        key = tuple((id(mesh), inst.world_from_local.tobytes(),
                     b"" if uv is None else uv.tobytes())
                    for inst, mesh, uv in zip(instances, local_meshes, uv_matrices))
        if self._last_world is not None and self._last_world[0] == key:
            return self._last_world[2]
        world = build()
        self._last_world = (key, list(local_meshes), world)
        return world

    def get(self, node: Node, values: FieldValues, segments: int) -> LocalMesh | None:
        deps = geometry_values(node, values)
        key = (node.serial, segments, tuple(id(v) for v in deps))
        hit = self._entries.get(key)
        if hit is not None:
            self._charge(key, node, hit[0], hit[2])
            return hit[0]
        bound = tess.triangle_bound(node, values, segments)
        if bound:
            color = "color" in node.values and values.get(node, "color") is not None
            per = MESH_BYTES_PER_TRIANGLE + (COLOR_BYTES_PER_TRIANGLE if color else 0)
            memory.charge(("mesh", key), bound * per, f"its mesh of up to {bound} triangles",
                          node.loc, node.label)
        mesh = tess.tessellate(node, values, segments)
        nbytes = mesh_nbytes(mesh) if mesh is not None else 0
        if mesh is not None:
            self._charge(key, node, mesh, nbytes)
        if len(self._entries) >= self._max:
            self._entries.clear()
            self._versions.clear()
        versions = self._versions.setdefault((node.serial, segments), [])
        while len(versions) >= self.VERSIONS:
            self._entries.pop(versions.pop(0), None)
        versions.append(key)
        self._entries[key] = (mesh, deps, nbytes)
        return mesh

    def _charge(self, key, node: Node, mesh: LocalMesh, nbytes: int) -> None:
        """Charge the active memory budget with ``mesh`` (``nbytes``: its arrays; once per
        frame) and with one instance of it (:func:`instance_nbytes`)."""
        budget = memory.current()
        if budget is None or not mesh.n_triangles:
            return
        n = mesh.n_triangles
        budget.charge(("mesh", key), nbytes, lambda: f"its mesh of {n} triangles", node.loc,
                      node.label)
        budget.charge(("instance", next(self._calls)),
                      nbytes + n * (8 + EMBREE_BYTES_PER_TRIANGLE),
                      lambda: f"one more instance of its mesh of {n} triangles", node.loc,
                      node.label)


def geometry_values(node: Node, values: FieldValues, depth: int = 2) -> tuple:
    """Every field value the tessellation of ``node`` reads: its own, its child nodes'
    and theirs (a MultiTextureCoordinate's TextureCoordinate)."""
    out = []
    for name in node.values:
        value = values.get(node, name)
        out.append(value)
        if depth == 0:
            continue
        children = (value,) if isinstance(value, Node) else (
            value if isinstance(value, tuple) and value and isinstance(value[0], Node) else ())
        for child in children:
            out.extend(geometry_values(child, values, depth - 1))
    return tuple(out)


def segments_for(inst: ShapeInstance, values: FieldValues, camera: Camera, size, options) -> int:
    if options.tessellation is not None:
        if not tess.MIN_SEGMENTS // 2 <= options.tessellation <= tess.MAX_SEGMENTS:
            raise X3DError(f"tessellation {options.tessellation} is out of range "
                           f"({tess.MIN_SEGMENTS // 2} to {tess.MAX_SEGMENTS} segments)")
        return int(options.tessellation)
    radius = tess.curved_radius(inst.geometry, values)
    m3 = inst.world_from_local[:3, :3]
    singular = np.linalg.svd(m3, compute_uv=False)
    radius_world = radius * float(singular[0])
    anisotropy = float(singular[0] / singular[2]) if singular[2] > 0 else 8.0
    center = inst.world_from_local[:3, 3]
    if camera.ortho is not None:
        radius_px = radius_world * camera.pixels_per_unit(*size, 1.0)
    else:
        dist = float(np.linalg.norm(center - camera.position))
        if dist <= radius_world * 1.0001:
            return tess.MAX_SEGMENTS
        angular = math.asin(min(1.0, radius_world / dist))
        hx, hy = camera.half_extents(*size)
        focal_px = (size[1] / 2) / hy
        # Off the view axis a sphere projects larger (radially): half the span of
        # tan between its two tangent directions, at the angle ``off`` from the axis.
        off = math.acos(min(1.0, max(-1.0, float((center - camera.position) @ camera.forward)
                                     / dist)))
        radius_px = focal_px * (math.tan(min(off + angular, 1.5))
                                - math.tan(min(off - angular, 1.5))) / 2
    return tess.segments_for_radius(radius_px, options.tolerance_px, anisotropy)


def world_lines(inst: ShapeInstance, values: FieldValues, camera: Camera):
    """(segments, segment colours, points, point colours, segment widths, point sizes)
    of a line shape, in world space (widths and sizes in pixels)."""
    geometry = inst.geometry
    try:
        lm = line_mesh(geometry, values)
    except GeometryError as exc:
        raise X3DError(exc.reason, geometry.loc, geometry.label(), exc.field) from None
    if lm is None:
        return None
    # Unlit: Color per vertex, else the Material's emissiveColor, else white (X3D 11.4).
    appearance = values.get(inst.shape, "appearance")
    material = values.get(appearance, "material") if appearance is not None else None
    base = np.ones(3)
    if material is not None and "emissiveColor" in material.values:
        base = np.asarray(values.get(material, "emissiveColor"), float)
    m4 = inst.world_from_local
    segments = tf.apply_points(m4, lm.segments.reshape(-1, 3)).reshape(-1, 2, 3)
    seg_colors = (lm.segment_colors[..., :3] if lm.segment_colors is not None
                  else np.broadcast_to(base, segments.shape))
    points = tf.apply_points(m4, lm.points)
    point_colors = (lm.point_colors[:, :3] if lm.point_colors is not None
                    else np.broadcast_to(base, points.shape))
    widths = np.full(len(segments), line_width(appearance, values))
    sizes = point_sizes(appearance, values, points, camera)
    return segments, seg_colors, points, point_colors, widths, sizes


def line_width(appearance: Node | None, values: FieldValues) -> float:
    """Line width in pixels: LineProperties.linewidthScaleFactor × 1 pixel (0: 1 pixel,
    the thinnest line), when applied (ISO/IEC 19775-1 12.4.3)."""
    props = values.get(appearance, "lineProperties") if appearance is not None else None
    if props is None or not values.get(props, "applied"):
        return 1.0
    if int(values.get(props, "linetype")) != 1:
        warn("line types other than 1 (solid) are drawn solid", props.loc, props.label(),
             "linetype")
    return max(1.0, float(values.get(props, "linewidthScaleFactor")))


def point_sizes(appearance: Node | None, values: FieldValues, points: np.ndarray,
                 camera: Camera) -> np.ndarray:
    """(m,) point sizes in pixels (ISO/IEC 19775-1 12.4.4): 1 × pointSizeScaleFactor
    divided by the attenuation a + b·r + c·r² (r the distance from the viewer, the
    divisor at least 1), clamped to [pointSizeMinValue, pointSizeMaxValue]."""
    props = values.get(appearance, "pointProperties") if appearance is not None else None
    if props is None or len(points) == 0:
        return np.ones(len(points))
    given = list(np.asarray(values.get(props, "attenuation"), float))
    a, b, c = (given + [0.0, 0.0, 0.0])[:3] if given else (1.0, 0.0, 0.0)
    r = np.linalg.norm(points - camera.position, axis=1)
    size = float(values.get(props, "pointSizeScaleFactor")) / np.maximum(a + b * r + c * r * r,
                                                                          1.0)
    low = max(float(values.get(props, "pointSizeMinValue")), 1.0)
    high = max(float(values.get(props, "pointSizeMaxValue")), low)
    return np.clip(size, low, high)


def join_lines(parts):
    parts = [p for p in parts if p is not None]
    if not parts:
        return WorldLines.empty()
    return WorldLines(*(np.concatenate([np.asarray(p[k], float) for p in parts])
                        for k in range(6)))


def flat_mesh(mesh: LocalMesh) -> LocalMesh:
    """The same mesh with each corner normal replaced by its face's normal."""
    p = mesh.positions[mesh.triangles]
    face = tf.unitize(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    normals = np.repeat(face[:, None, :], 3, axis=1)
    return dataclasses.replace(mesh, normals=normals)


def world_mesh(instances, local_meshes, n_shapes, uv_matrices) -> WorldMesh:
    """The frame's one world-space mesh: every instance's local mesh transformed and
    concatenated (per-corner colours and coordinates for all when any mesh has them:
    zeros where one has none, charged to the memory budget first)."""
    positions, triangles, normals, colors, texcoords, tri_shape = [], [], [], [], [], []
    any_color = any(m.colors is not None for m in local_meshes)
    any_uv = any(m.texcoords is not None for m in local_meshes)
    padding = sum(m.n_triangles * ((96 if any_color and m.colors is None else 0)
                                   + (48 if any_uv and m.texcoords is None else 0))
                  for m in local_meshes)
    memory.charge("world mesh padding", padding, "the world mesh's colours and texture "
                  "coordinates for the meshes without them")
    offset = 0
    for index, (inst, mesh) in enumerate(zip(instances, local_meshes)):
        if mesh.n_triangles == 0:
            continue
        m4 = inst.world_from_local
        m3 = m4[:3, :3]
        tri = mesh.triangles
        identity = np.array_equal(m4, tf.IDENTITY)      # common for big meshes: no copies
        corner_n = (mesh.normals if identity else
                    tf.unitize(tf.apply_vectors(tf.normal_matrix(m3), mesh.normals)))
        corner_c, corner_uv = mesh.colors, mesh.texcoords
        if corner_uv is not None and uv_matrices[index] is not None:
            m = uv_matrices[index]
            corner_uv = corner_uv @ m[:2, :2].T + m[:2, 2]
        if np.linalg.det(m3) < 0:
            # A mirroring transform reverses the winding; restore ccw = front.
            order = [0, 2, 1]
            tri = tri[:, order]
            corner_n = corner_n[:, order]
            corner_c = corner_c[:, order] if corner_c is not None else None
            corner_uv = corner_uv[:, order] if corner_uv is not None else None
        positions.append(mesh.positions if identity else tf.apply_points(m4, mesh.positions))
        triangles.append(tri + offset)
        normals.append(corner_n)
        if any_color:
            colors.append(corner_c if corner_c is not None else np.zeros((len(tri), 3, 4)))
        if any_uv:
            texcoords.append(corner_uv if corner_uv is not None else np.zeros((len(tri), 3, 2)))
        tri_shape.append(np.full(len(tri), index, np.int64))
        offset += len(mesh.positions)
    if not triangles:
        return WorldMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3, 3)),
                         None, None, np.zeros(0, np.int64))
    return WorldMesh(np.concatenate(positions), np.concatenate(triangles),
                     np.concatenate(normals), np.concatenate(colors) if any_color else None,
                     np.concatenate(texcoords) if any_uv else None, np.concatenate(tri_shape))
