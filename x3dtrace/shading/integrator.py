"""From rays to colours: visible surfaces, transparency, shadow rays, fog.

``shade_rays`` follows each ray through the scene layer by layer (a loop
over depth, not over rays): back faces of solid shapes and geometry nearer
than the near plane are passed through; translucent surfaces are composited
front to back in depth order, whatever the file order, until the ray is
opaque or ``max_layers`` surfaces were met (the documented depth limit).
Shadow rays are cast for lights with ``shadows TRUE`` (or every light with
``--shadows all``); translucent occluders let light through by their alpha.

Offsets that move a ray off a surface are scaled to the hit's distance from
the camera, ``4e-6·|P − eye|∞`` along the surface normal
(EMBREEX-NOTES section 6), so they work at every scene scale.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from x3dtrace.frame.lights import toward_light
from x3dtrace.frame.types import FrameScene
from x3dtrace.shading.background import background_color
from x3dtrace.shading.compiled import ShadingTables, shade_opaque, shade_primary, shade_surface
from x3dtrace.shading.compiled import shading_normals as fast_normals
from x3dtrace.shading.equation import apply_fog, shade, shade_physical_into
from x3dtrace.shading.surface import Differentials, alpha_at, surface
from x3dtrace.trace.accel import Accelerator
from x3dtrace.trace.coincident import coplanar_index

#: Relative offset of a restarted ray from the surface it leaves (× distance to the eye).
OFFSET = 4e-6
#: Rays whose remaining transmittance is below this stop (less than 1/4 of an 8-bit level).
MIN_TRANSMITTANCE = 1.0 / 1024


@dataclasses.dataclass(frozen=True)
class SurfaceHits:
    """The visible surface hit by each ray that hit one (k of n rays).

    ray : (k,) int64 ray index; tri : (k,) int64; u, v : (k,) float64
    points : (k, 3) float64 world hit points; ng : (k, 3) float64 geometric normals
    depth : (k,) float64 hit distance t in units of the ray direction's length
    """

    ray: np.ndarray
    tri: np.ndarray
    u: np.ndarray
    v: np.ndarray
    points: np.ndarray
    ng: np.ndarray
    depth: np.ndarray


def offset_distance(points: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(m,) how far a ray leaving a surface at ``points`` starts off it:
    ``OFFSET·|P − eye|∞`` — relative to the distance from the camera, where the
    float32 geometry is centred, with no absolute floor (scale-free)."""
    return OFFSET * np.maximum(np.abs(points - eye).max(axis=1), 1e-30)


def _beyond(points, ng, d, eye):
    """Restart points just past the surfaces at ``points``, on the far side along ``d``."""
    ng = ng / np.maximum(np.linalg.norm(ng, axis=1, keepdims=True), 1e-300)
    through = np.where((np.einsum("ij,ij->i", ng, d) > 0)[:, None], ng, -ng)
    return points + offset_distance(points, eye)[:, None] * through


class _Rays:
    """The live rays of a batch: where each restarts and how far it has come."""

    def __init__(self, origins, directions, eye):
        self.origins, self.directions, self.eye = origins, directions, eye
        self.cast_seconds = 0.0
        self.live = None            # None: every ray, from its origin
        self.start = None           # (m, 3) restart points of the live rays
        self.t0 = None              # (m,) t already travelled

    def cast(self, accel: Accelerator, t_far: float):
        t0 = time.perf_counter()
        if self.live is None:
            h = accel.intersect(self.directions, self.origins, t_far)
        else:
            h = accel.intersect(self.directions[self.live], self.start, t_far - self.t0)
        self.cast_seconds += time.perf_counter() - t0
        return h

    def hits(self, h):
        """(ray, d, points, t_total) of a cast's hits."""
        if self.live is None:
            ray = h.ray
            base = self.origins[ray] if self.origins is not None else self.eye
            t0 = 0.0
        else:
            ray = self.live[h.ray]
            base = self.start[h.ray]
            t0 = self.t0[h.ray]
        d = self.directions[ray]
        return ray, d, base + h.t[:, None] * d, t0 + h.t

    def starts(self, h) -> np.ndarray:
        """(k,) t at which each hit's ray segment began (0 for the first cast)."""
        return np.zeros(len(h.ray)) if self.live is None else self.t0[h.ray]

    def restart(self, ray, d, points, ng, t_total, near_mask, t_near):
        start = _beyond(points, ng, d, self.eye)
        if near_mask.any():                  # clipped rays restart on the near plane itself
            o = self.origins[ray] if self.origins is not None else self.eye
            start[near_mask] = (o + t_near * d)[near_mask]
        self.live, self.start = ray, start
        self.t0 = np.where(near_mask, np.maximum(t_total, t_near), t_total)


def clipped(frame: FrameScene, tri: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(m,) bool: hits at world ``points`` on triangles ``tri`` that a ClipPlane of
    their shape removes (n·p + d < 0)."""
    planes = frame.clip_planes
    if len(planes) == 0 or len(tri) == 0:
        return np.zeros(len(tri), bool)
    side = points @ planes[:, :3].T + planes[:, 3]                  # (m, k)
    return ((side < 0) & frame.shape_clip[frame.mesh.tri_shape[tri]]).any(axis=1)


def _classify(frame, accel, h, d, t_total, t_near, points, t_start):
    """(culled, near, h, points, t_total): hits to pass through (near plane, back faces
    of solid shapes, geometry a ClipPlane removes), and the hits, where a culled back
    face was not what the ray should have met replaced:

    * a front face lying exactly on it (:mod:`x3dtrace.trace.coincident`);
    * the front surface the ray slipped through at a shared vertex (Embree's robust
      mode still leaks there, issues #181/#381/#387): a ray moved sideways by the
      surface offset finds it nearer than the back face, and its hit is taken.

    t_start : (k,) t at which each hit's ray segment began (a replacement must lie
    on this segment, beyond the near plane, and not be clipped away).
    """
    near = t_total < t_near
    back = np.einsum("ij,ij->i", h.ng, d) > 0
    back_solid = back & frame.materials.solid[frame.mesh.tri_shape[h.tri]] & ~near
    if back_solid.any():
        h, points, t_total = _leaked_front(frame, accel, h, d, t_total, points, back_solid,
                                           np.maximum(t_start, t_near))
        back = np.einsum("ij,ij->i", h.ng, d) > 0
        back_solid = back & frame.materials.solid[frame.mesh.tri_shape[h.tri]] & ~near
    if back_solid.any():
        idx = np.flatnonzero(back_solid)
        eye = frame.camera.position
        index = coplanar_index(accel, frame.mesh.positions, frame.mesh.triangles)
        twin, u, v, twin_ng = index.front_twin(
            h.tri[idx], points[idx], d[idx], 2.0 * offset_distance(points[idx], eye))
        ok = twin >= 0
        if ok.any():
            sel = idx[ok]
            tri, hu, hv, ng = h.tri.copy(), h.u.copy(), h.v.copy(), h.ng.copy()
            tri[sel], hu[sel], hv[sel], ng[sel] = twin[ok], u[ok], v[ok], twin_ng[ok]
            h = dataclasses.replace(h, tri=tri, u=hu, v=hv, ng=ng)
            back_solid[sel] = False
    culled = near | back_solid
    return culled | clipped(frame, h.tri, points), near, h, points, t_total


def _leaked_front(frame, accel, h, d, t_total, points, back_solid, t_from):
    """Re-cast the rays that met a solid back face, moved sideways by the surface offset;
    where the moved ray meets a front face nearer than that back face, the ray had
    slipped through the front surface at a vertex: take the moved ray's hit."""
    idx = np.flatnonzero(back_solid)
    dd = d[idx]
    length = np.linalg.norm(dd, axis=1)
    origin = points[idx] - t_total[idx, None] * dd                 # where the ray began
    # A unit vector across the ray (never parallel to it).
    helper = np.where((np.abs(dd[:, 0]) < 0.9 * length)[:, None], [1.0, 0.0, 0.0],
                      [0.0, 1.0, 0.0])
    side = np.cross(dd, helper)
    side /= np.maximum(np.linalg.norm(side, axis=1), 1e-300)[:, None]
    moved = origin + offset_distance(points[idx], frame.camera.position)[:, None] * side
    hm = accel.intersect(dd, moved, t_total[idx])
    if len(hm.ray) == 0:
        return h, points, t_total
    front = np.einsum("ij,ij->i", hm.ng, dd[hm.ray]) < 0
    nearer = (hm.t < t_total[idx[hm.ray]] * (1.0 - 1e-9)) & (hm.t > t_from[idx[hm.ray]])
    at = moved[hm.ray] + hm.t[:, None] * dd[hm.ray]
    take = front & nearer & ~clipped(frame, hm.tri, at)
    if not take.any():
        return h, points, t_total
    rows, src = idx[hm.ray[take]], np.flatnonzero(take)
    tri, hu, hv, ng = h.tri.copy(), h.u.copy(), h.v.copy(), h.ng.copy()
    tri[rows], hu[rows], hv[rows], ng[rows] = hm.tri[src], hm.u[src], hm.v[src], hm.ng[src]
    points, t_total = points.copy(), t_total.copy()
    points[rows] = at[src]
    t_total[rows] = hm.t[src]
    return dataclasses.replace(h, tri=tri, u=hu, v=hv, ng=ng), points, t_total


def trace(frame: FrameScene, accel: Accelerator, origins, directions, t_near: float,
          t_far: float, max_layers: int = 16) -> SurfaceHits:
    """Closest visible hit of each ray between ``t_near`` and ``t_far`` (no compositing).

    origins : (n, 3) float64 world or None (all from the camera position);
    directions : (n, 3) with t in units of their length.
    """
    rays = _Rays(origins, directions, accel.origin)
    parts = []
    h = rays.cast(accel, t_far)
    for layer in range(max_layers):
        ray, d, points, t_total = rays.hits(h)
        culled, near, h, points, t_total = _classify(frame, accel, h, d, t_total, t_near,
                                                     points, rays.starts(h))
        keep = ~culled
        parts.append((ray[keep], h.tri[keep], h.u[keep], h.v[keep], points[keep], h.ng[keep],
                      t_total[keep]))
        if not culled.any() or layer == max_layers - 1:
            break
        rays.restart(ray[culled], d[culled], points[culled], h.ng[culled], t_total[culled],
                     near[culled], t_near)
        h = rays.cast(accel, t_far)
    if len(parts) == 1:
        return SurfaceHits(*parts[0])
    return SurfaceHits(*(np.concatenate(c) for c in zip(*parts)))


def shadowing_lights(frame: FrameScene, shape: np.ndarray):
    """Yield (j, light, sel): each shadow-casting light whose scope holds some of the
    points of shapes ``shape`` (k,), and the indices ``sel`` of those points."""
    for j, light in enumerate(frame.lights):
        if light.shadows:
            sel = np.flatnonzero(frame.light_scope[shape, j])
            if len(sel):
                yield j, light, sel


def shadow_visibility(frame: FrameScene, accel: Accelerator, points, ng, d, shape,
                      max_layers: int = 16) -> np.ndarray | None:
    """(k, n_lights) fraction of each shadowing light that reaches each hit (None: no shadows).

    Shadow rays start just off the surface on the viewer's side; an occluder
    with alpha < 1 lets (1 − alpha) through, castShadow FALSE shapes none block.
    """
    lights = frame.lights
    if not any(light.shadows for light in lights) or len(points) == 0:
        return None
    mat = frame.materials
    vis = np.ones((len(points), len(lights)))
    origin = _beyond(points, ng, -d, accel.origin)          # the side the ray came from
    simple = not (mat.translucent.any() or (~mat.cast_shadow).any() or len(frame.clip_planes))
    for j, light, sel in shadowing_lights(frame, shape):
        o = origin[sel]
        to_light, distance = toward_light(light, o)
        # Stop just short of a point light (Embree does not promise hits at tfar).
        t_max = np.where(np.isfinite(distance), distance * (1.0 - 1e-5), 1e30)
        if simple:
            vis[sel, j] = 1.0 - accel.occluded(o, to_light, t_max)
        else:
            vis[sel, j] = _transmittance(frame, accel, o, to_light, t_max,
                                         max_layers)
    return vis


def _transmittance(frame, accel, origins, directions, t_max, max_layers):
    """(m,) light passing translucent occluders along shadow rays."""
    mat = frame.materials
    trans = np.ones(len(origins))
    live = np.arange(len(origins))
    o, far = origins, t_max
    for _ in range(max_layers):
        h = accel.intersect(directions[live], o, far)
        if len(h.ray) == 0:
            break
        ray = live[h.ray]
        shape = frame.mesh.tri_shape[h.tri]
        a = np.where(mat.cast_shadow[shape], alpha_at(frame, h.tri, h.u, h.v), 0.0)
        if len(frame.clip_planes):              # clipped-away geometry casts no shadow
            a = np.where(clipped(frame, h.tri, o[h.ray] + h.t[:, None] * directions[ray]),
                         0.0, a)
        trans[ray] *= 1.0 - a
        go = trans[ray] > MIN_TRANSMITTANCE
        if not go.any():
            break
        d = directions[ray[go]]
        p = o[h.ray[go]] + h.t[go][:, None] * d
        o = _beyond(p, h.ng[go], d, accel.origin)
        far = far[h.ray[go]] - h.t[go]
        live = ray[go]
    return trans


def differentials(frame: FrameScene, width: int, height: int, spp: int) -> Differentials:
    """Primary-ray differentials per pixel (shrunk by √spp for supersampled pixels)."""
    camera = frame.camera
    hx, hy = camera.half_extents(width, height)
    right, up = camera.basis[:, 0], camera.basis[:, 1]
    dx = (2 * hx / width) * right / np.sqrt(spp)
    dy = -(2 * hy / height) * up / np.sqrt(spp)
    zero = np.zeros(3)
    if camera.ortho is not None:
        return Differentials(dx, dy, zero, zero)
    return Differentials(zero, zero, dx, dy)


def shade_rays(frame: FrameScene, accel: Accelerator, tables: ShadingTables | None, origins,
               directions, diff: Differentials, max_layers: int = 16, stats: dict | None = None):
    """Colours of n rays: ((n, 3) float64 colour including the background,
    (n,) float64 opacity of what they hit, (n,) int64 first visible triangle or −1,
    (n,) float64 t of that first visible hit, inf where none).

    tables : compiled-kernel tables, or None for the numpy reference path.
    stats : if given, receives "cast" (seconds in primary-ray Embree calls).
    """
    camera = frame.camera
    n = len(directions)
    if tables is not None and opaque_and_plain(frame):
        return _shade_plain(frame, accel, tables, origins, directions, max_layers, stats)
    rays = _Rays(origins, directions, accel.origin)
    color = np.zeros((n, 3))
    transmit = np.ones(n)
    first = np.full(n, -1, np.int64)
    first_t = np.full(n, np.inf)
    translucent = frame.materials.translucent
    h = rays.cast(accel, camera.far)
    for layer in range(max_layers):
        ray, d, points, t_total = rays.hits(h)
        culled, near, h, points, t_total = _classify(frame, accel, h, d, t_total,
                                                     camera.near, points, rays.starts(h))
        visible = np.flatnonzero(~culled)
        go_on = culled
        if len(visible):
            vr = ray[visible]
            c, alpha = _shade_hits(frame, accel, tables, vr, d[visible], points[visible],
                                   h.tri[visible], h.u[visible], h.v[visible], h.ng[visible],
                                   origins, diff, max_layers)
            weight = transmit[vr] * alpha
            color[vr] += weight[:, None] * c
            transmit[vr] *= 1.0 - alpha
            unset = first[vr] < 0
            first[vr[unset]] = h.tri[visible][unset]
            first_t[vr[unset]] = t_total[visible][unset]
            if translucent.any():
                go_on = culled.copy()
                go_on[visible] = transmit[vr] > MIN_TRANSMITTANCE
        if not go_on.any() or layer == max_layers - 1:
            break
        rays.restart(ray[go_on], d[go_on], points[go_on], h.ng[go_on], t_total[go_on],
                     near[go_on], camera.near)
        h = rays.cast(accel, camera.far)
    if stats is not None:
        stats["cast"] = stats.get("cast", 0.0) + rays.cast_seconds
    seen = transmit > 0
    if seen.any():
        color[seen] += transmit[seen, None] * _background(frame, directions[seen])
    return color, 1.0 - transmit, first, first_t


def opaque_and_plain(frame: FrameScene) -> bool:
    """No textures, translucency, shadow-casting lights or fog: one visible surface
    per ray, shaded from per-shape values alone (the compiled fast path)."""
    mat = frame.materials
    return (not mat.translucent.any() and not (mat.texture >= 0).any() and frame.fog is None
            and not any(fog is not None for fog in frame.local_fogs)
            and not mat.physical.any() and len(frame.clip_planes) == 0
            and not mat.has_back.any()
            and not any(light.shadows for light in frame.lights))


def shade_plain_into(frame: FrameScene, accel: Accelerator, tables: ShadingTables, origins,
                     directions, max_layers: int, offset: int, out_color, out_alpha, out_tri,
                     out_depth, stats: dict | None = None) -> None:
    """:func:`shade_rays` for one sample per pixel of an :func:`_opaque_and_plain` frame,
    written straight into the image arrays at ``offset`` (the compiled fast path).

    One kernel classifies and shades the first hits; rays whose first hit must be
    passed through (near plane, solid back face) go through :func:`trace`.
    """
    n = len(directions)
    bg = frame.background
    if bg.uniform:
        sky = bg.sky_color[0]                       # a uniform sky: the kernel writes it
    else:
        sky = None
        out_color[offset:offset + n] = _background(frame, directions)
    t0 = time.perf_counter()
    hits = accel.intersect_dense(directions, origins, frame.camera.far)
    t1 = time.perf_counter()
    again = shade_primary(frame, tables, hits, directions, origins, offset, out_color,
                          out_alpha, out_tri, out_depth, sky)
    cast = t1 - t0
    if len(again):                                   # rays to trace past the culled face
        t2 = time.perf_counter()
        sub = trace(frame, accel, origins[again] if origins is not None else None,
                    directions[again], frame.camera.near, frame.camera.far, max_layers)
        cast += time.perf_counter() - t2
        if len(sub.ray):
            shaded = np.empty((len(sub.ray), 3))
            shade_opaque(frame, tables, sub.points, directions[again[sub.ray]], sub.tri, sub.u,
                         sub.v, sub.ng, shaded)
            k = offset + again[sub.ray]
            out_color[k] = np.clip(shaded, -3.4e38, 3.4e38)
            out_alpha[k] = 1.0
            out_tri[k] = sub.tri
            if out_depth is not None:
                out_depth[k] = sub.depth
    if stats is not None:
        stats["cast"] = stats.get("cast", 0.0) + cast


def _shade_plain(frame, accel, tables, origins, directions, max_layers, stats):
    """:func:`shade_rays` for :func:`opaque_and_plain` frames, through the same
    kernel as :func:`shade_plain_into` (so ``probe`` and supersampled renders agree
    with the image bit for bit), into float64 arrays."""
    n = len(directions)
    color = np.empty((n, 3))
    alpha = np.empty(n)
    first = np.empty(n, np.int64)
    first_t = np.empty(n)
    shade_plain_into(frame, accel, tables, origins, directions, max_layers, 0, color, alpha,
                     first, first_t, stats)
    return color, alpha, first, first_t


def _shade_hits(frame, accel, tables, ray, d, points, tri, u, v, ng, origins, diff, max_layers):
    """(colour (k, 3), alpha (k,)) of visible hits: surface, lights, shadows, fog."""
    unit = d.astype(np.float64)
    unit /= np.sqrt(np.einsum("ij,ij->i", unit, unit))[:, None]
    normals = (fast_normals(frame, unit, tri, u, v, ng) if tables is not None else None)
    ray_origins = (origins[ray] if origins is not None
                   else np.broadcast_to(frame.camera.position, points.shape))
    s = surface(frame, points, unit, tri, u, v, ng, normals=normals, origins=ray_origins,
                raw_directions=d, diff=diff, compiled=tables is not None)
    visibility = shadow_visibility(frame, accel, points, ng, unit, s.shape, max_layers)
    c = shade_physical_into(frame, s, shade_surface(frame, tables, s, visibility),
                            visibility) if tables is not None else shade(frame, s, visibility)
    return apply_fog(frame, c, points, s.shape), s.alpha


def _background(frame: FrameScene, directions: np.ndarray) -> np.ndarray:
    """(n, 3) float64 background colours (a constant fill for a uniform sky)."""
    bg = frame.background
    n = len(directions)
    if bg.uniform:
        color = np.empty((n, 3))
        color[:] = bg.sky_color[0]
        return color
    unit = directions.astype(np.float64)
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    return background_color(bg, unit)
