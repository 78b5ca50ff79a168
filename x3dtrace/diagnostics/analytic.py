"""Analytic ground truth for scenes of X3D primitives (Box, Sphere, Cone, Cylinder).

The renderer cuts curved primitives into triangles; this module intersects
the same camera rays with the exact surfaces instead, in float64, and shades
the hits with the renderer's own lighting code (:func:`x3dtrace.shading.equation.shade`
on a :class:`x3dtrace.shading.surface.Surface`).  The two images are therefore
pixel-comparable, and every difference between them is tessellation (or
float32 inside Embree).  It is ground truth for tools and tests
(``tools/chart_speed_accuracy.py``, ``tests/reference``), not a rendering mode.

Per shape instance, each ray is taken into the primitive's local frame with
the inverse of ``world_from_local`` (t is unchanged by an affine map), solved
there in closed form (X3D-NOTES section 2: +Y is the axis, sizes and radii
as in the standard), and the local outward normal is brought back by the
inverse-transpose.  As in :mod:`x3dtrace.shading.integrator`: hits nearer than the
near plane or beyond the far plane are passed, back-face hits of ``solid
TRUE`` shapes are skipped (the ray goes on), on ``solid FALSE`` shapes the
normal is turned toward the viewer; translucent surfaces are composited
front to back, lights with ``shadows`` get (exact) shadow rays, and fog
applies.  Textured shapes are rejected: exact texture coordinates are not
implemented.

    color, coverage, shape = render_analytic(scene, 512, 512, spp=4)
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from x3dtrace.frame.lights import toward_light
from x3dtrace.frame.types import FrameScene, ShapeInstance
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import X3DError
from x3dtrace.model.nodes import SceneGraph
from x3dtrace.render import RenderOptions, prepare_frame, run_tiles, sample_offsets, tile_bounds
from x3dtrace.shading.background import background_color
from x3dtrace.shading.equation import apply_fog, shade
from x3dtrace.shading.integrator import (
    MIN_TRANSMITTANCE,
    offset_distance,
    shadowing_lights,
)
from x3dtrace.shading.surface import Surface

#: The geometry nodes this reference can intersect exactly.
PRIMITIVES = ("Box", "Sphere", "Cone", "Cylinder")


class AnalyticImage(NamedTuple):
    """color : (h, w, 3) float64 linear, unclamped, the mean over samples;
    coverage : (h, w) float64 fraction of samples that hit a surface (0 or 1 at spp 1);
    shape : (h, w) int64 index into ``frame.shapes`` seen by each pixel's first
    sample (−1: background), as :attr:`RenderResult.tri` is for triangles."""

    color: np.ndarray
    coverage: np.ndarray
    shape: np.ndarray


@dataclasses.dataclass(frozen=True)
class RayHits:
    """The nearest visible exact hit of each of n rays.

    t : (n,) float64 (inf: no hit); shape : (n,) int64 (−1: no hit)
    normals : (n, 3) float64 unit world shading normals (facing the viewer on
    two-sided shapes; zero where no hit)
    """

    t: np.ndarray
    shape: np.ndarray
    normals: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.shape >= 0


# -- closed-form intersections in the local frame ---------------------------------------
def _quadratic(a, b, c):
    """Both roots of a·t² + 2b·t + c = 0 (NaN where there are none), in a stable form.

    Where a = 0 the equation is linear and its one root is returned twice.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = b * b - a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        q = -(b + np.copysign(sq, b))                 # no cancellation between b and √disc
        t1 = q / a
        t2 = c / q
        linear = a == 0
        if linear.any():
            t_lin = np.where(b != 0, -c / (2 * b), np.nan)
            t1 = np.where(linear, t_lin, t1)
            t2 = np.where(linear, t_lin, t2)
    return np.fmin(t1, t2), np.fmax(t1, t2)


def _box(o, d, size):
    """Entry and exit of the slab intersection: [(t, local normal), …]."""
    half = np.asarray(size, float) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    parallel = d == 0
    inside = np.abs(o) <= half
    lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.fmin(t1, t2))
    hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.fmax(t1, t2))
    axis_in, axis_out = lo.argmax(axis=1), hi.argmin(axis=1)
    rows = np.arange(len(o))
    t_in, t_out = lo[rows, axis_in], hi[rows, axis_out]
    hit = t_in <= t_out
    # Entry face: the slab entered last, facing against the ray; exit face: along it.
    n_in = np.zeros_like(o)
    n_in[rows, axis_in] = -np.sign(d[rows, axis_in])
    n_out = np.zeros_like(o)
    n_out[rows, axis_out] = np.sign(d[rows, axis_out])
    return [(np.where(hit, t_in, np.nan), n_in), (np.where(hit, t_out, np.nan), n_out)]


def _sphere(o, d, radius):
    """|o + t·d|² = r², normal p/r."""
    a = np.einsum("ij,ij->i", d, d)
    b = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - radius * radius
    out = []
    for t in _quadratic(a, b, c):
        p = o + t[:, None] * d
        out.append((t, p / radius))
    return out


def _disk(o, d, radius, y, up):
    """The cap y = const, x² + z² ≤ r², normal ±Y."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (y - o[:, 1]) / d[:, 1]                 # ±inf or NaN for rays parallel to it
        x = o[:, 0] + t * d[:, 0]
        z = o[:, 2] + t * d[:, 2]
    t = np.where((d[:, 1] != 0) & (x * x + z * z <= radius * radius), t, np.nan)
    n = np.zeros_like(o)
    n[:, 1] = 1.0 if up else -1.0
    return (t, n)


def _cylinder(o, d, radius, height, side, top, bottom):
    """Side x² + z² = r² with |y| ≤ h/2 (normal (x, 0, z)/r), and the two caps."""
    half = height / 2
    out = []
    if side:
        a = d[:, 0] ** 2 + d[:, 2] ** 2
        b = o[:, 0] * d[:, 0] + o[:, 2] * d[:, 2]
        c = o[:, 0] ** 2 + o[:, 2] ** 2 - radius * radius
        for t in _quadratic(a, b, c):
            p = o + t[:, None] * d
            t = np.where(np.abs(p[:, 1]) <= half, t, np.nan)
            n = np.stack([p[:, 0] / radius, np.zeros(len(p)), p[:, 2] / radius], axis=1)
            out.append((t, n))
    if top:
        out.append(_disk(o, d, radius, half, up=True))
    if bottom:
        out.append(_disk(o, d, radius, -half, up=False))
    return out


def _cone(o, d, bottom_radius, height, side, bottom):
    """Side x² + z² = (k·w)², w = h/2 − y ∈ [0, h], k = r/h (apex at +h/2); the base cap.

    The outward normal is ∇ ∝ (x, k²·w, z), i.e. (sin φ, k, cos φ)/√(1+k²).
    """
    half = height / 2
    k = bottom_radius / height
    out = []
    if side:
        w0 = half - o[:, 1]
        a = d[:, 0] ** 2 + d[:, 2] ** 2 - k * k * d[:, 1] ** 2
        b = o[:, 0] * d[:, 0] + o[:, 2] * d[:, 2] + k * k * w0 * d[:, 1]
        c = o[:, 0] ** 2 + o[:, 2] ** 2 - k * k * w0 * w0
        for t in _quadratic(a, b, c):
            p = o + t[:, None] * d
            w = half - p[:, 1]
            t = np.where((w >= 0) & (w <= height), t, np.nan)   # not the upper nappe
            n = np.stack([p[:, 0], k * k * w, p[:, 2]], axis=1)
            out.append((t, tf.unitize(n)))
    if bottom:
        out.append(_disk(o, d, bottom_radius, -half, up=False))
    return out


def _candidates(inst: ShapeInstance, values, o_local, d_local):
    """[(t, local outward normal)] of every surface crossing of the shape's primitive."""
    g = inst.geometry
    get = lambda field: values.get(g, field)  # noqa: E731
    name = g.type_name
    if name == "Box":
        return _box(o_local, d_local, get("size"))
    if name == "Sphere":
        return _sphere(o_local, d_local, float(get("radius")))
    if name == "Cylinder":
        return _cylinder(o_local, d_local, float(get("radius")), float(get("height")),
                         get("side"), get("top"), get("bottom"))
    return _cone(o_local, d_local, float(get("bottomRadius")), float(get("height")),
                 get("side"), get("bottom"))


@dataclasses.dataclass(frozen=True)
class _Prepared:
    index: int
    inst: ShapeInstance
    local_from_world: np.ndarray     # (4, 4)
    normal_from_local: np.ndarray    # (3, 3) inverse-transpose of the linear part
    solid: bool
    center: np.ndarray               # (3,) world centre of a bounding sphere
    bound: float                     # its radius (world)


def _local_bound(g, values) -> float:
    """Radius of a sphere about the local origin that holds the primitive."""
    get = lambda field: values.get(g, field)  # noqa: E731
    if g.type_name == "Box":
        return float(np.linalg.norm(np.asarray(get("size"), float))) / 2
    if g.type_name == "Sphere":
        return float(get("radius"))
    radius = float(get("bottomRadius" if g.type_name == "Cone" else "radius"))
    return math.hypot(radius, float(get("height")) / 2)


def _prepare(frame: FrameScene, values) -> list[_Prepared]:
    """Check that every shape is an untextured primitive; invert each transform once."""
    out = []
    textured = getattr(frame.materials, "texture", None)
    for index, inst in enumerate(frame.shapes):
        g = inst.geometry
        if g.type_name not in PRIMITIVES:
            raise X3DError(f"the analytic reference intersects only {', '.join(PRIMITIVES)}, "
                           f"not {g.type_name}", g.loc, g.label())
        if textured is not None and np.any(textured[index] >= 0):
            raise X3DError("the analytic reference does not texture (exact texture "
                           "coordinates are not implemented)", inst.shape.loc,
                           inst.shape.label())
        m = inst.world_from_local
        if not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:3, :3])) < 1e-300:
            continue            # a zero scale: nothing to see (the tracer's triangles degenerate)
        inv = np.linalg.inv(m)
        # The node's own solid field (Box and Sphere have one too; X3D-NOTES section 2).
        solid = bool(values.get(g, "solid"))
        scale = float(np.linalg.svd(m[:3, :3], compute_uv=False)[0])
        out.append(_Prepared(index, inst, inv, inv[:3, :3].T, solid, m[:3, 3].copy(),
                             _local_bound(g, values) * scale * (1 + 1e-9)))
    return out


def _may_hit(p: _Prepared, o, d, dd, t_min, t_max):
    """Indices of the rays that pass through the shape's bounding sphere within (t_min, t_max)."""
    oc = o - p.center
    if oc.ndim == 1:                      # one origin (the eye): b is one mat-vec product
        b = d @ oc
        disc = b * b - dd * float(oc @ oc - p.bound * p.bound)
    else:
        b = np.einsum("ij,ij->i", oc, d)
        disc = b * b - dd * (np.einsum("ij,ij->i", oc, oc) - p.bound * p.bound)
    rows = np.flatnonzero(disc >= 0)
    b, sq, dd = b[rows], np.sqrt(disc[rows]), dd[rows]
    # the far side is ahead of t_min, and the near side before t_max
    ok = ((-b + sq) / dd > t_min[rows]) & ((-b - sq) / dd <= t_max[rows])
    return rows[ok]


def _nearest(prepared, values, o, d, t_min, t_max):
    """Nearest visible crossing of each ray with t_min < t ≤ t_max ((n,) or scalars).

    o : (3,) or (n, 3); d : (n, 3) float64.  Back faces of solid shapes are
    skipped and two-sided normals turned toward the viewer.
    Returns (t (n,) inf = none, shape (n,) −1 = none, normals (n, 3) unit world).
    """
    n = len(d)
    dd = np.einsum("ij,ij->i", d, d)
    t_min = np.broadcast_to(np.asarray(t_min, float), (n,))
    t_max = np.broadcast_to(np.asarray(t_max, float), (n,))
    best_t = np.full(n, np.inf)
    best_shape = np.full(n, -1, np.int64)
    best_n = np.zeros((n, 3))
    for p in prepared:
        rows = _may_hit(p, o, d, dd, t_min, t_max)
        if len(rows) == 0:
            continue
        m = p.local_from_world
        ds = d[rows]
        os_ = o[rows] if o.ndim == 2 else o
        o_local = np.broadcast_to(os_ @ m[:3, :3].T + m[:3, 3], ds.shape)
        d_local = ds @ m[:3, :3].T
        for t, n_local in _candidates(p.inst, values, o_local, d_local):
            ok = (np.isfinite(t) & (t > t_min[rows]) & (t <= t_max[rows])
                  & (t < best_t[rows]))
            if not ok.any():
                continue
            # World normal by the inverse-transpose; back face when it points along the ray.
            nw = tf.unitize(n_local[ok] @ p.normal_from_local.T)
            sub = rows[ok]
            tk = t[ok]
            back = np.einsum("ij,ij->i", nw, d[sub]) > 0
            if p.solid:
                sub, tk, nw = sub[~back], tk[~back], nw[~back]       # culled: the ray goes on
            else:
                nw = np.where(back[:, None], -nw, nw)               # two-sided: face the viewer
            best_t[sub] = tk
            best_shape[sub] = p.index
            best_n[sub] = nw
    return best_t, best_shape, best_n


def intersect(frame: FrameScene, values, origins: np.ndarray | None,
              directions: np.ndarray, prepared: list[_Prepared] | None = None) -> RayHits:
    """Nearest visible exact hit of each ray (same conventions as :func:`render.trace`):
    between the near and far planes, back faces of solid shapes passed.

    origins : (n, 3) float64 world, or None (all from the camera position);
    directions : (n, 3) float (t in units of their length, so t is the depth
    for the camera's primary rays); ``values`` : the frame's FieldValues.
    """
    prepared = _prepare(frame, values) if prepared is None else prepared
    d = np.asarray(directions, np.float64)
    o = frame.camera.position if origins is None else np.asarray(origins, np.float64)
    near = np.nextafter(frame.camera.near, -np.inf)       # t ≥ near is visible
    t, shape, normals = _nearest(prepared, values, o, d, near, frame.camera.far)
    return RayHits(t, shape, normals)


def _visibility(frame, values, prepared, points, normals, unit, shape):
    """(k, n_lights) light reaching each hit through exact shadow rays (None: no shadows).

    As the tracer: rays leave just off the surface on the viewer's side; every
    crossing of a castShadow shape lets (1 − alpha) through.
    """
    lights = frame.lights
    if not any(light.shadows for light in lights) or len(points) == 0:
        return None
    mat = frame.materials
    eye = frame.camera.position
    # The tracer's offset rule, so both start their shadow rays at the same points.
    origin = points + offset_distance(points, eye)[:, None] * normals   # facing the viewer
    vis = np.ones((len(points), len(lights)))
    for j, light, sel in shadowing_lights(frame, shape):
        o = origin[sel]
        to_light, t_max = toward_light(light, o)          # exact geometry: the full distance
        # Every crossing counts (no culling), each shape's alpha once per crossing.
        trans = np.ones(len(sel))
        dd = np.ones(len(sel))
        for p in prepared:
            alpha = (1.0 - mat.transparency[p.index]) * bool(mat.cast_shadow[p.index])
            if alpha == 0:
                continue
            rows = _may_hit(p, o, to_light, dd, np.zeros(len(sel)), t_max)
            if len(rows) == 0:
                continue
            m = p.local_from_world
            o_local = o[rows] @ m[:3, :3].T + m[:3, 3]
            d_local = to_light[rows] @ m[:3, :3].T
            for t, _ in _candidates(p.inst, values, o_local, d_local):
                crossing = np.isfinite(t) & (t > 0) & (t < t_max[rows])
                trans[rows[crossing]] *= 1.0 - alpha
        vis[sel, j] = trans
    return vis


def _surface(frame, points, normals, unit, shape) -> Surface:
    """The renderer's :class:`Surface` of exact hits: per-shape material values."""
    mat = frame.materials
    m = len(shape)
    ambient = mat.ambient[shape]
    fields = {f.name for f in dataclasses.fields(Surface)}
    values = dict(points=points, normals=normals, view=-unit, shape=shape, lit=mat.lit[shape],
                  diffuse=mat.diffuse[shape], specular=mat.specular[shape],
                  emissive=mat.emissive[shape], shininess=mat.shininess[shape],
                  alpha=np.clip(1.0 - mat.transparency[shape], 0.0, 1.0),
                  ambient=np.repeat(ambient[:, None], 3, axis=1) if ambient.ndim == 1 else ambient,
                  occlusion=np.ones(m), physical=mat.physical[shape],
                  metallic=mat.metallic[shape], roughness=mat.roughness[shape])
    return Surface(**{k: v for k, v in values.items() if k in fields})


def shade_rays(frame: FrameScene, values, origins, directions,
               prepared: list[_Prepared] | None = None, max_layers: int = 16):
    """Colours of rays, as :func:`x3dtrace.shading.integrator.shade_rays` computes them, exactly.

    Returns ((n, 3) float64 colour including the background, RayHits of the
    first visible surface).  Translucent surfaces are composited front to back
    (up to ``max_layers``), lights with shadows get exact shadow rays, fog applies.
    """
    prepared = _prepare(frame, values) if prepared is None else prepared
    d = np.asarray(directions, np.float64)
    n = len(d)
    unit = d / np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]
    o_all = frame.camera.position if origins is None else np.asarray(origins, np.float64)
    mat = frame.materials
    translucent = np.asarray(getattr(mat, "translucent", mat.transparency > 0), bool)
    color = np.zeros((n, 3))
    transmit = np.ones(n)
    live = np.arange(n)
    t_min = np.full(n, np.nextafter(frame.camera.near, -np.inf))
    first = None
    for layer in range(max_layers):
        o = o_all if o_all.ndim == 1 else o_all[live]
        t, shape, normals = _nearest(prepared, values, o, d[live], t_min[live], frame.camera.far)
        if first is None:
            first = RayHits(t, shape, normals)
        hit = np.flatnonzero(shape >= 0)
        if len(hit) == 0:
            break
        ray = live[hit]
        oh = o if o.ndim == 1 else o[hit]
        points = oh + t[hit, None] * d[ray]
        sh = shape[hit]
        s = _surface(frame, points, normals[hit], unit[ray], sh)
        visibility = _visibility(frame, values, prepared, points, normals[hit], unit[ray], sh)
        c = apply_fog(frame, shade(frame, s, visibility), points, s.shape)
        weight = transmit[ray] * s.alpha
        color[ray] += weight[:, None] * c
        transmit[ray] *= 1.0 - s.alpha
        go = translucent[sh] & (transmit[ray] > MIN_TRANSMITTANCE)
        if not go.any():
            break
        live = ray[go]
        t_min[live] = t[hit][go] * (1 + 1e-12)
    seen = transmit > 0
    if seen.any():
        color[seen] += transmit[seen, None] * background_color(frame.background, unit[seen])
    return color, first


def analytic_frame(graph: SceneGraph, width: int, height: int, time: float = 0.0,
                   options: RenderOptions = RenderOptions()):
    """(FrameScene, FieldValues) of ``graph`` as the renderer would flatten it.

    The frame supplies camera, lights, materials, background and the shape
    instances; its triangles are not used (tessellation is fixed at the
    minimum to make flattening cheap).
    """
    fopts = dataclasses.replace(options.flatten_options(), tessellation=8, flat_normals=False)
    prepared = prepare_frame(graph, width, height, time, options, flatten_options=fopts,
                             accelerate=False)
    return prepared.frame, prepared.values


def render_analytic(scene, width: int, height: int, spp: int = 1, time: float = 0.0,
                    **options) -> AnalyticImage:
    """The exact image of a scene of primitives, through the renderer's camera rays.

    scene : a :class:`x3dtrace.Scene`, a SceneGraph, or a path; ``options`` are
    :class:`RenderOptions` fields (viewpoint, straighten_horizon, seed_splines,
    threads, tile_rays; tessellation and flat_normals are ignored).  Samples
    are :func:`render.sample_offsets` (spp), averaged per pixel, so an spp-k
    render is compared with the exact image of the same k samples.
    Raises :class:`X3DError` if a shape's geometry is not Box, Sphere, Cone or Cylinder.
    """
    graph = _graph(scene)
    opts = RenderOptions(spp=spp, **options)
    frame, values = analytic_frame(graph, width, height, time, opts)
    prepared = _prepare(frame, values)
    offsets = sample_offsets(spp)
    color = np.empty((height * width, 3))
    coverage = np.empty(height * width)
    shape = np.empty(height * width, np.int64)

    def tile(row0, row1):
        origins, directions = frame.camera.primary_rows(row0, row1, width, height, offsets)
        c, hits = shade_rays(frame, values, origins, directions, prepared, opts.max_layers)
        a, b = row0 * width, row1 * width
        color[a:b] = c.reshape(-1, spp, 3).mean(axis=1)
        coverage[a:b] = hits.hit.reshape(-1, spp).mean(axis=1)
        shape[a:b] = hits.shape.reshape(-1, spp)[:, 0]

    run_tiles(tile, tile_bounds(width, height, spp, opts.tile_rays), opts.threads)
    if not np.all(np.isfinite(color)):
        raise X3DError("internal error: non-finite analytic pixel values", None, graph.path)
    return AnalyticImage(color.reshape(height, width, 3), coverage.reshape(height, width),
                         shape.reshape(height, width))


def _graph(scene) -> SceneGraph:
    if isinstance(scene, SceneGraph):
        return scene
    graph = getattr(scene, "graph", None)
    if isinstance(graph, SceneGraph):
        return graph
    from x3dtrace.scene import load
    return load(scene).graph


__all__ = ["PRIMITIVES", "AnalyticImage", "RayHits", "analytic_frame", "intersect",
           "render_analytic", "shade_rays"]
