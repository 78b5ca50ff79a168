"""Front faces lying exactly on a culled back face.

Exporters write two-sided geometry as a face and its reverse (solid TRUE), and a
solid squashed flat has its top on its bottom.  A ray then meets two triangles at
the same t; Embree returns one of them, and when that is the back face the
tracer culls it and restarts just past it, skipping the front face lying exactly
there.  :class:`CoplanarIndex` answers "which triangle of the opposite plane
contains this point?" for such hits, so the tracer can take that face instead.

Triangles are grouped by plane (unit normal and offset, the offset relative to
the mesh's extent, rounded to 1e-6).  A query casts a short ray segment through
the point into an Embree scene of the opposite plane's triangles only (built on
first use per plane, once per world mesh), so large coplanar groups (a
squashed sphere's 130,000 triangles) cost a BVH lookup, not a scan.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.trace.accel import Accelerator

_ROUND = 1e6


def _keys(normals: np.ndarray, offsets: np.ndarray, scale: float) -> np.ndarray:
    """(n,) void keys of planes (unit normal, offset / scale), rounded."""
    q = np.column_stack([np.rint(normals * _ROUND), np.rint(offsets / scale * _ROUND)])
    q = np.ascontiguousarray(q.astype(np.int64) + 0)          # + 0: no −0 in the bytes
    return q.view(np.dtype((np.void, q.dtype.itemsize * 4))).ravel()


class CoplanarIndex:
    """Triangles grouped by plane, for :meth:`front_twin` queries.

    positions : (nv, 3) float64; triangles : (nt, 3) int; origin : (3,) the camera
    position the per-plane Embree scenes are centred on.
    """

    def __init__(self, positions: np.ndarray, triangles: np.ndarray, origin: np.ndarray):
        self.positions, self.triangles = positions, triangles
        self.origin = np.asarray(origin, dtype=np.float64)
        p = positions[triangles]                                     # (nt, 3, 3)
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(n, axis=1)
        ok = length > 0
        self.unit = np.where(ok[:, None], n / np.where(ok, length, 1.0)[:, None], 0.0)
        self.offset = np.einsum("ij,ij->i", self.unit, p[:, 0])
        extent = float(np.ptp(positions, axis=0).max()) if len(positions) else 1.0
        self.scale = extent if extent > 0 else 1.0
        keys = _keys(self.unit, self.offset, self.scale)
        self.order = np.argsort(keys, kind="stable")
        self.sorted_keys = keys[self.order]
        self._scenes: dict[int, object] = {}        # group start → Accelerator

    def _scene(self, lo: int, hi: int):
        scene = self._scenes.get(lo)
        if scene is None:
            members = self.order[lo:hi]
            scene = Accelerator(self.positions, self.triangles[members], self.origin)
            self._scenes[lo] = scene
        return scene

    def front_twin(self, tri: np.ndarray, points: np.ndarray, directions: np.ndarray,
                   reach: np.ndarray):
        """For back-face hits on triangles ``tri`` (k,) at world ``points`` (k, 3) of
        rays along ``directions`` (k, 3): the triangle of the opposite plane that the
        ray meets within ``reach`` (k,) of the point (−1 if none), and its
        barycentrics (u, v) and geometric normal, as (k,), (k,), (k,), (k, 3)."""
        k = len(tri)
        found = np.full(k, -1, np.int64)
        u, v, ng = np.zeros(k), np.zeros(k), np.zeros((k, 3))
        if k == 0:
            return found, u, v, ng
        keys = _keys(-self.unit[tri], -self.offset[tri], self.scale)
        lo = np.searchsorted(self.sorted_keys, keys, side="left")
        hi = np.searchsorted(self.sorted_keys, keys, side="right")
        unit = directions / np.maximum(np.linalg.norm(directions, axis=1), 1e-300)[:, None]
        for start in np.unique(lo[hi > lo]):
            sel = np.flatnonzero((lo == start) & (hi > lo))
            scene = self._scene(int(start), int(hi[sel[0]]))
            back = reach[sel][:, None] * unit[sel]
            h = scene.intersect(unit[sel], points[sel] - back, 2.0 * reach[sel])
            rows = sel[h.ray]
            found[rows] = self.order[start + h.tri]
            u[rows], v[rows], ng[rows] = h.u, h.v, h.ng
        return found, u, v, ng


def coplanar_index(accel, positions: np.ndarray, triangles: np.ndarray) -> CoplanarIndex:
    """The :class:`CoplanarIndex` of the triangles ``accel`` was built from, built on
    first use (only frames where a ray meets a culled back face need it) and kept with
    that Embree scene, centred on the same origin."""
    index = accel.derived.get("coplanar")
    if index is None:
        index = accel.derived["coplanar"] = CoplanarIndex(positions, triangles, accel.origin)
    return index
