"""The one wrapper around embreex (Embree 4): build a scene, cast rays.

Only this module imports embreex and converts to float32.  Geometry is
re-centred on a float64 ``origin`` (the camera) before the float32 cast, so
precision follows the distance from the camera, not from the world origin;
hit distances come back as float64 and hit points are rebuilt by the caller
as ``o + t·d`` in float64 (EMBREEX-NOTES section 6).

embreex checks no array lengths (EMBREEX-NOTES section 2): every call here
passes arrays of equal length, C-contiguous float32, and a fresh ``dists``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from embreex import rtcore, rtcore_scene
from embreex.mesh_construction import TriangleMesh

#: Hit distances at or above this are misses (embreex's default tfar is 1e37).
MISS_T = 1e36


@functools.cache
def _device() -> "rtcore.EmbreeDevice":
    """One Embree device (one TBB pool) for the process; created on first use."""
    return rtcore.EmbreeDevice()


@dataclasses.dataclass(frozen=True)
class Hits:
    """The rays of a batch that hit something, and where (compact: k hits of n rays).

    ray : (k,) int64 index of each hitting ray in the batch
    t : (k,) float64 distance along each ray in units of its direction's length
    tri : (k,) int64 triangle index
    u, v : (k,) float64 barycentrics: P = (1−u−v)·p0 + u·p1 + v·p2
    ng : (k, 3) float64 unnormalised geometric normal (p1−p0)×(p2−p0)
    """

    ray: np.ndarray
    t: np.ndarray
    tri: np.ndarray
    u: np.ndarray
    v: np.ndarray
    ng: np.ndarray

    @staticmethod
    def none() -> "Hits":
        z = np.zeros(0)
        return Hits(np.zeros(0, np.int64), z, np.zeros(0, np.int64), z, z, np.zeros((0, 3)))


#: Farthest a vertex may lie from the camera: beyond about 1e19 Embree's float32
#: products overflow and a triangle is silently never hit (measured), so such
#: triangles are left out and the renderer says so.
MAX_REACH = 1e18


class Accelerator:
    """An Embree scene of one triangle mesh, re-centred on ``origin``.

    positions : (nv, 3) float64 world; triangles : (nt, 3) int; origin : (3,) float64
    """

    def __init__(self, positions: np.ndarray, triangles: np.ndarray, origin: np.ndarray):
        self.origin = np.asarray(origin, dtype=np.float64)
        self.n_triangles = int(len(triangles))
        self._scene = rtcore_scene.EmbreeScene(_device(), robust=True)
        #: (nt,) bool: triangles left out because a vertex lies beyond MAX_REACH of the
        #: origin (or is not finite), where Embree's float32 arithmetic overflows.
        self.dropped = np.zeros(self.n_triangles, bool)
        #: Structures derived from the same triangles, built on first use by the trace
        #: stage (:func:`x3dtrace.trace.coincident.coplanar_index`); they live and die
        #: with this scene, as the triangles they describe do not change.
        self.derived: dict = {}
        if self.n_triangles:
            relative = np.asarray(positions, dtype=np.float64) - self.origin
            far = ~(np.abs(relative).max(axis=1) <= MAX_REACH)        # NaN counts as far
            indices = np.ascontiguousarray(triangles, dtype=np.int32)
            if far.any():
                relative = np.where(far[:, None], 0.0, relative)
                self.dropped = far[indices].any(axis=1)
                indices = np.where(self.dropped[:, None], 0, indices).astype(np.int32)
            vertices = np.ascontiguousarray(relative, dtype=np.float32)
            TriangleMesh(self._scene, vertices, np.ascontiguousarray(indices))
        # Commit now (one dummy ray), so the build is not charged to the first cast.
        self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))

    def _rays(self, directions, origins):
        d = np.ascontiguousarray(directions, dtype=np.float32)
        if origins is None:
            o = np.zeros(d.shape, np.float32)         # every ray starts at ``origin``
        else:
            o = np.ascontiguousarray(origins - self.origin, dtype=np.float32)
        if o.shape != d.shape or d.ndim != 2 or d.shape[1] != 3:
            raise ValueError(f"origins {o.shape} and directions {d.shape} must both be (n, 3)")
        return o, d

    def intersect(self, directions: np.ndarray, origins: np.ndarray | None = None,
                  t_far: np.ndarray | float | None = None) -> Hits:
        """Closest hits.

        directions : (n, 3) float, any length (t is in units of it)
        origins : (n, 3) float64 world, or None for rays from ``origin``
        t_far : (n,) or scalar upper bound on t (None: unbounded)
        """
        n = len(directions)
        if n == 0 or self.n_triangles == 0:
            return Hits.none()
        o, d = self._rays(directions, origins)
        if t_far is None or np.isscalar(t_far):
            far = 1e37 if t_far is None else float(min(t_far, 1e37))
            dists = np.full(n, far, np.float32)
        else:
            dists = np.ascontiguousarray(np.minimum(t_far, 1e37), dtype=np.float32)
            if dists.shape != (n,):
                raise ValueError(f"t_far {dists.shape} must be ({n},)")
        out = self._scene.run(o, d, dists=dists, output=1)    # writes into dists: our own array
        ray = np.flatnonzero(out["geomID"] >= 0)
        return Hits(ray, out["tfar"][ray].astype(np.float64), out["primID"][ray].astype(np.int64),
                    out["u"][ray].astype(np.float64), out["v"][ray].astype(np.float64),
                    out["Ng"][ray].astype(np.float64))

    def intersect_dense(self, directions: np.ndarray, origins: np.ndarray | None = None,
                        t_far: float | None = None):
        """:meth:`intersect` of every ray, as Embree returns it, for the compiled fast path.

        Returns (t (n,) float32, tri (n,) int32, geom (n,) int32 (−1: miss), u, v (n,)
        float32, ng (n, 3) float32); t, tri, u, v and ng mean nothing where geom < 0.
        """
        n = len(directions)
        if n == 0 or self.n_triangles == 0:
            z = np.zeros(n, np.float32)
            return (z, np.zeros(n, np.int32), np.full(n, -1, np.int32), z, z,
                    np.zeros((n, 3), np.float32))
        o, d = self._rays(directions, origins)
        far = 1e37 if t_far is None else float(min(t_far, 1e37))
        out = self._scene.run(o, d, dists=np.full(n, far, np.float32), output=1)
        return out["tfar"], out["primID"], out["geomID"], out["u"], out["v"], out["Ng"]

    def occluded(self, origins: np.ndarray, directions: np.ndarray,
                 t_max: np.ndarray) -> np.ndarray:
        """(n,) bool: is anything between each origin and ``t_max`` along its direction?"""
        n = len(origins)
        if n == 0 or self.n_triangles == 0:
            return np.zeros(n, bool)
        o, d = self._rays(directions, origins)
        dists = np.ascontiguousarray(t_max, dtype=np.float32).copy()
        # Never output=1 with OCCLUDED (uninitialised arrays, EMBREEX-NOTES section 2.2).
        result = self._scene.run(o, d, dists=dists, query="OCCLUDED")
        return result == 0


def bare_cast(positions: np.ndarray, triangles: np.ndarray, directions32: np.ndarray,
              threads: int = 2, chunks: int = 8):
    """Baseline for benchmarks: the fastest plain use of embreex on the same rays.

    A fresh robust scene of the (already re-centred) float32 geometry, and
    ``EmbreeScene.run(output=1)`` over ``chunks`` slices on a thread pool
    (EMBREEX-NOTES section 7).  Returns (build seconds, cast seconds).
    """
    import time
    from concurrent.futures import ThreadPoolExecutor

    t0 = time.perf_counter()
    scene = rtcore_scene.EmbreeScene(_device(), robust=True)
    TriangleMesh(scene, np.ascontiguousarray(positions, np.float32),
                 np.ascontiguousarray(triangles, np.int32))
    scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))
    t1 = time.perf_counter()
    origins32 = np.zeros_like(directions32)
    edges = np.linspace(0, len(directions32), chunks + 1).astype(int)
    with ThreadPoolExecutor(threads) as pool:
        t2 = time.perf_counter()
        list(pool.map(lambda a, b: scene.run(origins32[a:b], directions32[a:b], output=1),
                      edges[:-1], edges[1:]))
        t3 = time.perf_counter()
    return t1 - t0, t3 - t2
