"""Extrusion (X3D 19775-1 clause 13.3.5) → :class:`~x3dtrace.geometry.mesh.LocalMesh`.

A 2D ``crossSection`` (points (x, z)) is scaled, rotated and placed at each
spine point in that point's spine-aligned cross-section plane (SCP):

    P[i, k] = spine[i] + [X_i Y_i Z_i] · R(orientation_i) · (sx_i·x_k, 0, sz_i·z_k)

with ``scale`` and ``orientation`` taken per spine point (one value applies to
all; a short list repeats its last value).

**SCP** (clause 13.3.5.2), computed by :func:`spine_frames`:

* Y, the approximate tangent: spine[i+1] − spine[i−1] at middle points;
  spine[1] − spine[0] at the first and spine[n−1] − spine[n−2] at the last
  point of an open spine; spine[1] − spine[n−2] at both ends of a closed one
  (first and last points coincident).
* Z = (spine[i+1] − spine[i]) × (spine[i−1] − spine[i]) at middle points; an
  open spine's end points take the Z of their neighbour (points 1 and n−2); a
  closed spine's ends use (spine[1] − spine[0]) × (spine[n−2] − spine[0]).
* Where Z is undefined (collinear neighbours) it is the previous point's Z,
  or, before the first defined one, that first defined Z; Y undefined
  (coincident points) likewise.  Each Z is flipped when its dot product with
  the previous Z is negative.  A closed spine's last SCP equals its first.
* If the whole spine is collinear, every SCP is the rotation taking +Y to the
  spine's direction (the first non-zero segment) applied to the standard axes;
  for a spine along −Y that is the half turn about +Z.  All points
  coincident: the identity.
* X = Y × Z.  Z is made orthogonal to Y first (Gram–Schmidt; it already is
  except where a filled-in Z came from a non-planar part of the spine).

**Surface.**  The body is one quadrilateral face per cross-section segment
and spine segment, corners (i,k) (i,k+1) (i+1,k+1) (i+1,k), front side outward
for the default (counter-clockwise seen from +Y) cross-section; it is fanned
into the triangles (i,k) (i,k+1) (i+1,k+1) and (i,k) (i+1,k+1) (i+1,k) and
shaded with the quad's Newell normal (so a vertex between two quads averages
exactly two face normals: a round tube gets radial normals).  Caps
are polygons of the first and last rings (the repeated closing point of a
closed cross-section left out): the begin cap in reversed order (it faces
back along the spine), the end cap in order.  The whole is handed to
:func:`x3dtrace.geometry.meshes.indexed_face_set` with ``ccw``, ``convex`` (concave
caps are ear-clipped when FALSE), ``creaseAngle`` and ``solid``: smoothing
works across every edge, including the seam of a closed cross-section and of
a closed spine whose last ring coincides with its first (those rings share
vertex indices).  Zero-area triangles (coincident spine points, scale 0) are
dropped.  Fewer than 2 spine or cross-section points give an empty mesh.

**Texture coordinates** (clause 13.3.5.3): on the body u runs 0 → 1 along
the crossSection and v 0 → 1 along the spine, both by accumulated length
(Coin's reading of "along the curve"; X_ITE uses the point index instead,
which is the same for evenly spaced points); index-based if a curve has no
length.  The caps map the cross-section uniformly scaled so that its larger
extent (x or z) spans 0 → 1: s = (x − x_min)/d, t = (z − z_min)/d.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.geometry import meshes
from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError

__all__ = ["extrusion", "extrusion_points", "rotation_matrices", "spine_frames"]

# A vector is "undefined" when shorter than this, relative to the spine's size.
_EPS = 1e-10


def _unit(v: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit rows of (n,3) ``v`` and a mask of the rows longer than _EPS·size."""
    n = np.linalg.norm(v, axis=-1)
    ok = n > _EPS * size
    return v / np.where(ok, n, 1.0)[..., None], ok


def _fill(v: np.ndarray, ok: np.ndarray, default) -> np.ndarray:
    """Rows where ``ok`` is False take the previous ok row (the first ok row before it)."""
    if not ok.any():
        return np.broadcast_to(np.asarray(default, np.float64), v.shape).copy()
    idx = np.where(ok, np.arange(len(ok)), 0)
    np.maximum.accumulate(idx, out=idx)
    idx[: int(np.argmax(ok))] = int(np.argmax(ok))
    return v[idx]


def rotation_matrices(rotations) -> np.ndarray:
    """(n,3,3) matrices of axis-angle rotations (n,4) (x y z angle); zero axis = identity."""
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 4)
    axis, angle = r[:, :3], r[:, 3]
    length = np.linalg.norm(axis, axis=1)
    ok = length > 0
    axis = np.where(ok[:, None], axis / np.where(ok, length, 1.0)[:, None], [0.0, 0.0, 1.0])
    angle = np.where(ok, angle, 0.0)
    x, y, z = axis.T
    c, s = np.cos(angle), np.sin(angle)
    t = 1 - c
    return np.stack([
        np.stack([t * x * x + c, t * x * y - s * z, t * x * z + s * y], axis=1),
        np.stack([t * x * y + s * z, t * y * y + c, t * y * z - s * x], axis=1),
        np.stack([t * x * z - s * y, t * y * z + s * x, t * z * z + c], axis=1)], axis=1)


def _from_y(direction: np.ndarray) -> np.ndarray:
    """3×3 rotation taking +Y to unit ``direction`` (the half turn about +Z for −Y)."""
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(y, direction)
    s, c = np.linalg.norm(axis), float(np.dot(y, direction))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([-1.0, -1.0, 1.0])
    return rotation_matrices(np.append(axis / s, np.arctan2(s, c)))[0]


def spine_frames(spine) -> np.ndarray:
    """(n,3,3) SCP of each spine point: columns X, Y, Z (module docstring).

    spine (n,3) float64, n ≥ 2.
    """
    p = np.asarray(spine, dtype=np.float64).reshape(-1, 3)
    n = len(p)
    size = max(float(np.ptp(p, axis=0).max()), 1e-300)
    closed = n > 2 and np.linalg.norm(p[-1] - p[0]) <= _EPS * size

    # Y: the approximate tangent.
    y_raw = np.empty((n, 3))
    y_raw[1:-1] = p[2:] - p[:-2]
    if closed:
        y_raw[0] = y_raw[-1] = p[1] - p[-2]
    else:
        y_raw[0], y_raw[-1] = p[1] - p[0], p[-1] - p[-2]
    # Z: normal of the spine's plane at each point.
    z_raw = np.zeros((n, 3))
    if n > 2:
        z_raw[1:-1] = np.cross(p[2:] - p[1:-1], p[:-2] - p[1:-1])
        if closed:
            z_raw[0] = z_raw[-1] = np.cross(p[1] - p[0], p[-2] - p[0])
        else:
            z_raw[0], z_raw[-1] = z_raw[1], z_raw[-2]
    y, y_ok = _unit(y_raw, size)
    z, z_ok = _unit(z_raw, size * size)

    if not z_ok.any():
        # The whole spine is collinear: one SCP, +Y turned onto the spine's direction.
        seg, seg_ok = _unit(np.diff(p, axis=0), size)
        if not seg_ok.any():
            return np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        frame = _from_y(seg[int(np.argmax(seg_ok))])
        return np.broadcast_to(frame, (n, 3, 3)).copy()

    y = _fill(y, y_ok, (0.0, 1.0, 0.0))
    z = _fill(z, z_ok, (0.0, 0.0, 1.0))
    # Flip Z where it turns against the previous (already flipped) Z.
    sign = np.ones(n)
    sign[1:] = np.where(np.einsum("ij,ij->i", z[1:], z[:-1]) < 0, -1.0, 1.0)
    z = z * np.cumprod(sign)[:, None]
    if closed:
        y[-1], z[-1] = y[0], z[0]
    # Orthonormal frame: Z ⟂ Y, X = Y × Z.
    z = z - np.einsum("ij,ij->i", z, y)[:, None] * y
    z, ok = _unit(z, 1.0)
    if not ok.all():
        z = _fill(z, ok, (0.0, 0.0, 1.0))
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=2)


def _per_spine(values, n: int, width: int, default) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    arr = np.asarray(default, np.float64).reshape(1, width) if arr.size == 0 else \
        arr.reshape(-1, width)
    return arr[np.minimum(np.arange(n), len(arr) - 1)]


def extrusion_points(cross_section, spine, scale=((1, 1),),
                     orientation=((0, 0, 1, 0),)) -> np.ndarray:
    """(n_spine, n_cross, 3) float64 positions P[i, k] (module docstring)."""
    cs = np.asarray(cross_section, dtype=np.float64).reshape(-1, 2)
    sp = np.asarray(spine, dtype=np.float64).reshape(-1, 3)
    n = len(sp)
    frames = spine_frames(sp)
    s = _per_spine(scale, n, 2, (1.0, 1.0))
    rot = rotation_matrices(_per_spine(orientation, n, 4, (0.0, 0.0, 1.0, 0.0)))
    local = np.zeros((n, len(cs), 3))
    local[:, :, 0] = s[:, :1] * cs[None, :, 0]
    local[:, :, 2] = s[:, 1:] * cs[None, :, 1]
    m = frames @ rot                                   # (n,3,3): SCP after the orientation
    return sp[:, None, :] + np.einsum("nij,nkj->nki", m, local)


def _arc_parameter(points: np.ndarray) -> np.ndarray:
    """0 → 1 by accumulated length along (m,d) points (by index if the length is 0)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = float(steps.sum())
    if not total > 0:
        return np.linspace(0.0, 1.0, len(points))
    return np.concatenate([[0.0], np.cumsum(steps) / total])


def extrusion(cross_section, spine, scale=((1, 1),), orientation=((0, 0, 1, 0),), *,
              begin_cap=True, end_cap=True, ccw=True, convex=True, crease_angle=0.0,
              solid=True) -> LocalMesh:
    """Extrusion to LocalMesh (module docstring).

    cross_section (c,2), spine (n,3), scale (s,2), orientation (o,4) float64.
    Raises GeometryError for non-finite values.
    """
    cs = np.asarray(cross_section, dtype=np.float64).reshape(-1, 2)
    sp = np.asarray(spine, dtype=np.float64).reshape(-1, 3)
    for arr, field in ((cs, "crossSection"), (sp, "spine"),
                       (np.asarray(scale, np.float64), "scale"),
                       (np.asarray(orientation, np.float64), "orientation")):
        if not np.isfinite(arr).all():
            raise GeometryError(field, "has NaN or infinite values")
    if len(cs) < 2 or len(sp) < 2:
        return LocalMesh.empty(bool(solid))
    nc, ns = len(cs), len(sp)
    points = extrusion_points(cs, sp, scale, orientation)          # (ns, nc, 3)
    size = max(float(np.ptp(points.reshape(-1, 3), axis=0).max()), 1e-300)
    cs_closed = np.linalg.norm(cs[-1] - cs[0]) <= _EPS * max(float(np.ptp(cs, axis=0).max()),
                                                              1e-300)
    ring_closed = ns > 2 and np.abs(points[-1] - points[0]).max() <= _EPS * size

    # Vertex numbers: a closed cross-section's last point and a closed spine's last ring
    # reuse the first ones, so that creaseAngle smooths across the seams.
    vid = np.arange(ns * nc, dtype=np.int64).reshape(ns, nc)
    if cs_closed:
        vid[:, -1] = vid[:, 0]
    if ring_closed:
        vid[-1] = vid[0]
    # Texture coordinates: the body grid, then each cap's points.
    u, v = _arc_parameter(cs), _arc_parameter(sp)
    uu, vv = np.meshgrid(u, v, indexing="xy")                      # (ns, nc)
    body_uv = np.stack([uu.ravel(), vv.ravel()], axis=1)
    tid = np.arange(ns * nc, dtype=np.int64).reshape(ns, nc)

    # Body: one quad per (spine segment i, cross-section segment k).
    i, k = np.meshgrid(np.arange(ns - 1), np.arange(nc - 1), indexing="ij")
    i, k = i.ravel(), k.ravel()
    corners = [(i, k), (i, k + 1), (i + 1, k + 1), (i + 1, k)]
    quad_v = np.stack([vid[a, b] for a, b in corners], axis=1)
    quad_t = np.stack([tid[a, b] for a, b in corners], axis=1)
    sep = np.full((len(i), 1), -1, np.int64)
    coord_index = [np.concatenate([quad_v, sep], axis=1).ravel()]
    tex_index = [np.concatenate([quad_t, sep], axis=1).ravel()]
    uv = [body_uv]

    # Caps: polygons of the first (reversed) and last rings.
    n_cap = nc - 1 if cs_closed else nc
    extent = np.ptp(cs, axis=0)
    d = float(extent.max())
    if n_cap >= 3 and d > 0:
        cap_uv = (cs[:n_cap] - cs.min(axis=0)) / d
        for wanted, ring, order in ((begin_cap, 0, np.arange(n_cap)[::-1]),
                                    (end_cap, ns - 1, np.arange(n_cap))):
            if not wanted:
                continue
            base = sum(len(a) for a in uv)
            uv.append(cap_uv)
            coord_index.append(np.append(vid[ring, order], -1))
            tex_index.append(np.append(base + order, -1))

    return meshes.indexed_face_set(
        points.reshape(-1, 3), np.concatenate(coord_index), ccw=ccw, convex=convex,
        crease_angle=crease_angle, solid=solid, texcoords=np.concatenate(uv),
        tex_coord_index=np.concatenate(tex_index))
