"""Quadrilateral meshes: ElevationGrid (clause 13.3.4) and QuadSet / IndexedQuadSet
(CADGeometry, clause 32), built on :func:`x3dtrace.geometry.meshes.indexed_face_set`.

Each quadrilateral becomes one four-corner face of an IndexedFaceSet, which
fans it from its first corner into two triangles (corners 0 1 2 and 0 2 3),
takes its Newell normal as the face normal, and resolves per-vertex and
per-face colours, normals and texture coordinates; so the rules of
:mod:`x3dtrace.geometry.meshes` (winding, ``ccw``, zero-area triangles, fallbacks) hold
here too.

**ElevationGrid.** Vertex (i, j), i < xDimension along x, j < zDimension
along z, is at (i·xSpacing, height[i + j·xDimension], j·zSpacing) and has
vertex number i + j·xDimension; quad (i, j) has face number
i + j·(xDimension − 1) and corners (i, j), (i, j+1), (i+1, j+1), (i+1, j), so
with ``ccw`` TRUE its front faces +y on a flat grid.  Per-vertex colours,
normals and texture coordinates are indexed by vertex number, per-face ones
by face number.  Without a Normal node, normals follow ``creaseAngle`` as for
IndexedFaceSet (vertex normal = average of the unit normals of the quads
around the vertex joined by edges sharper than creaseAngle; 0 = faceted).
Default texture coordinates: s = i/(xDimension − 1), t = j/(zDimension − 1).
A grid with fewer than 2 points along either side is empty.

**QuadSet / IndexedQuadSet.** Points (QuadSet) or ``index`` entries
(IndexedQuadSet) in groups of four, a partial last group ignored.  As for the
triangle sets: per-vertex attributes by vertex (point) index, per-face ones by
quad number; without normals, normalPerVertex TRUE averages the normals of all
quads sharing the vertex index, FALSE gives each quad its face normal.
"""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.geometry import meshes
from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError

__all__ = ["elevation_grid", "grid_points", "indexed_quad_set", "quad_set"]


def _rows(values) -> int:
    arr = np.asarray(values)
    return 0 if arr.size == 0 else (int(arr.shape[0]) if arr.ndim >= 2 else 1)


def _need(values, n: int, field: str, noun: str, why: str) -> None:
    if values is not None and _rows(values) < n:
        raise GeometryError(field, f"has {_rows(values)} {noun} but {why} needs {n}")


def grid_points(height, x_dimension: int, z_dimension: int, x_spacing: float = 1.0,
                z_spacing: float = 1.0) -> np.ndarray:
    """(xDimension·zDimension, 3) float64 vertex positions of an ElevationGrid (row j
    after row j−1, i fastest).  Raises GeometryError for negative dimensions,
    spacings ≤ 0 and too few heights (surplus heights are ignored)."""
    nx, nz = int(x_dimension), int(z_dimension)
    for value, field in ((nx, "xDimension"), (nz, "zDimension")):
        if value < 0:
            raise GeometryError(field, f"must be ≥ 0, got {value}")
    for value, field in ((x_spacing, "xSpacing"), (z_spacing, "zSpacing")):
        if not (float(value) > 0 and math.isfinite(float(value))):
            raise GeometryError(field, f"must be > 0, got {float(value):g}")
    h = np.asarray(height, dtype=np.float64).reshape(-1)
    if h.size < nx * nz:
        raise GeometryError("height", f"has {h.size} values but xDimension × zDimension = "
                                      f"{nx} × {nz} = {nx * nz}")
    if not np.isfinite(h[: nx * nz]).all():
        raise GeometryError("height", "has NaN or infinite values")
    i, j = np.meshgrid(np.arange(nx), np.arange(nz), indexing="xy")   # (nz, nx)
    return np.stack([i.ravel() * float(x_spacing), h[: nx * nz],
                     j.ravel() * float(z_spacing)], axis=1)


def elevation_grid(height, x_dimension: int, z_dimension: int, x_spacing: float = 1.0,
                   z_spacing: float = 1.0, *, ccw=True, solid=True, crease_angle=0.0,
                   normals=None, normal_per_vertex=True, colors=None, color_per_vertex=True,
                   texcoords=None) -> LocalMesh:
    """ElevationGrid to LocalMesh (module docstring for the layout).

    height (xDimension·zDimension,) float64; normals (m,3), colors (c,3)/(c,4),
    texcoords (t,2) float64 or None (None: the default grid coordinates).
    """
    nx, nz = int(x_dimension), int(z_dimension)
    points = grid_points(height, nx, nz, x_spacing, z_spacing)
    if nx < 2 or nz < 2:
        return LocalMesh.empty(bool(solid))
    n_vertices, n_faces = nx * nz, (nx - 1) * (nz - 1)
    why_v, why_f = f"a {nx} × {nz} grid", f"a {nx} × {nz} grid's {n_faces} quads"
    _need(colors, n_vertices if color_per_vertex else n_faces, "color", "colours",
          why_v if color_per_vertex else why_f)
    _need(normals, n_vertices if normal_per_vertex else n_faces, "normal", "normals",
          why_v if normal_per_vertex else why_f)
    _need(texcoords, n_vertices, "texCoord", "texture coordinates", why_v)
    # Quads (i, j) → corners (i, j), (i, j+1), (i+1, j+1), (i+1, j).
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(nz - 1), indexing="xy")
    v = (i + j * nx).ravel()
    coord_index = np.stack([v, v + nx, v + nx + 1, v + 1, np.full_like(v, -1)], axis=1).ravel()
    if texcoords is None:
        s = np.arange(nx) / (nx - 1)
        t = np.arange(nz) / (nz - 1)
        ss, tt = np.meshgrid(s, t, indexing="xy")
        texcoords = np.stack([ss.ravel(), tt.ravel()], axis=1)
    return meshes.indexed_face_set(
        points, coord_index, ccw=ccw, convex=True, crease_angle=crease_angle, solid=solid,
        normals=normals, normal_per_vertex=normal_per_vertex, colors=colors,
        color_per_vertex=color_per_vertex, texcoords=texcoords)


def _quads(points, quad_index, *, ccw, solid, normals, normal_per_vertex, colors,
           color_per_vertex, texcoords) -> LocalMesh:
    """Shared tail: quad_index (q,4) int64 vertex indices, already range-checked."""
    ci = np.concatenate([quad_index, np.full((len(quad_index), 1), -1, np.int64)], axis=1)
    return meshes.indexed_face_set(
        points, ci.ravel(), ccw=ccw, convex=True,
        crease_angle=math.inf if normal_per_vertex else 0.0, solid=solid, normals=normals,
        normal_per_vertex=normal_per_vertex, colors=colors, color_per_vertex=color_per_vertex,
        texcoords=texcoords)


def quad_set(points, *, ccw=True, solid=True, normals=None, normal_per_vertex=True,
             colors=None, color_per_vertex=True, texcoords=None) -> LocalMesh:
    """QuadSet to LocalMesh: points (n,3) float64 taken in groups of four."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    q = len(pts) // 4
    return _quads(pts, np.arange(4 * q, dtype=np.int64).reshape(-1, 4), ccw=ccw, solid=solid,
                  normals=normals, normal_per_vertex=normal_per_vertex, colors=colors,
                  color_per_vertex=color_per_vertex, texcoords=texcoords)


def indexed_quad_set(points, index, *, ccw=True, solid=True, normals=None,
                     normal_per_vertex=True, colors=None, color_per_vertex=True,
                     texcoords=None) -> LocalMesh:
    """IndexedQuadSet to LocalMesh: ``index`` (k,) int64 vertex indices in groups of
    four (no -1 separators)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(index)
    idx = np.zeros(0, np.int64) if idx.size == 0 else idx.astype(np.int64).reshape(-1)
    if idx.size and (int(idx.min()) < 0 or int(idx.max()) >= len(pts)):
        bad = int(np.argmax((idx < 0) | (idx >= len(pts))))
        raise GeometryError("index", f"value {int(idx[bad])} at position {bad} is outside "
                                     f"coord ({len(pts)} points)")
    q = idx.size // 4
    return _quads(pts, idx[: 4 * q].reshape(-1, 4), ccw=ccw, solid=solid, normals=normals,
                  normal_per_vertex=normal_per_vertex, colors=colors,
                  color_per_vertex=color_per_vertex, texcoords=texcoords)
