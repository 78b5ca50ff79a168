"""The renderer: scene at time t → linear RGB image.  The pipeline reads top to bottom:

    values = evaluate(graph, t)            # animate: field values at t
    frame  = flatten(graph, values, size)  # world-space triangles, lights, camera
    accel  = Accelerator(frame.mesh, camera position)   # Embree build
    per tile, in a thread pool:  rays → integrator.shade_rays → average samples

Tiles bound the memory (a tile's rays and hits, never the whole image's),
and each worker casts *and* shades its tile, since Embree and large numpy
operations release the GIL.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from x3dtrace.animation.values import evaluate
from x3dtrace.frame.flatten import TessellationCache, flatten
from x3dtrace.frame.types import DEFAULT_TOLERANCE_PX, FlattenOptions, FrameScene
from x3dtrace.model.errors import X3DError, warn
from x3dtrace.model.nodes import SceneGraph
from x3dtrace.shading.background import background_color
from x3dtrace.shading.integrator import (
    differentials,
    opaque_and_plain,
    shade_plain_into,
    shade_rays,
)
from x3dtrace.shading.kernels import ShadingTables
from x3dtrace.shading.overlay import draw as draw_lines
from x3dtrace.trace.accel import MAX_REACH, Accelerator

_FLOAT32_MAX = float(np.finfo(np.float32).max)

#: Limits that keep a render's time and memory bounded (README "Limits").
MAX_PIXELS = 16384 * 16384
MAX_SPP = 1024


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """How to render.

    spp : samples per pixel (1 = one ray through each pixel centre; k² = a k×k grid)
    viewpoint : DEF name or description of the viewpoint (None: the first bound)
    tessellation : fixed segments for Sphere/Cone/Cylinder (None: chosen per shape
        from its size on screen so the silhouette is within ``tolerance_px``)
    threads : worker threads; tile_rays : rays per tile
    max_layers : surfaces a ray may pass (culled back faces) before it stops
    seed_splines : spline interpolators in the course seed's form (no F± factors)
    straighten_horizon : remove the viewpoint's roll (X_ITE's default behaviour)
    kernel : "compiled" (numba, :mod:`x3dtrace.shading.kernels`) or "numpy" (the term-by-term
        reference in :mod:`x3dtrace.shading.equation`); both give the same values
    flat_normals : face normals instead of interpolated ones (speed/accuracy studies)
    texture_mode : "modulate" (X3D 4, default) or "replace" (the X3D 3 colour tables)
    texture_filter : "trilinear" (default) or "xite" (X_ITE's reference renders'
        filter, for comparisons; it aliases: :mod:`x3dtrace.textures.texture`)
    shadows : "x3d" (lights with shadows TRUE cast them), "all" or "none"
    resource_roots : folders texture files may be read from (set by :class:`Scene`)
    """

    spp: int = 1
    viewpoint: str | None = None
    tessellation: int | None = None
    tolerance_px: float = DEFAULT_TOLERANCE_PX
    threads: int = 2
    tile_rays: int = 1 << 16
    max_layers: int = 16
    seed_splines: bool = False
    straighten_horizon: bool = False
    kernel: str = "compiled"
    flat_normals: bool = False
    texture_mode: str = "modulate"
    texture_filter: str = "trilinear"
    shadows: str = "x3d"
    resource_roots: tuple = ()

    def flatten_options(self) -> FlattenOptions:
        from x3dtrace.textures.texture import FILTERS
        for name, value, allowed in (("texture_mode", self.texture_mode, ("modulate", "replace")),
                                     ("texture_filter", self.texture_filter, FILTERS),
                                     ("shadows", self.shadows, ("x3d", "all", "none")),
                                     ("kernel", self.kernel, ("compiled", "numpy"))):
            if value not in allowed:
                raise X3DError(f"{name} must be one of {', '.join(allowed)}, not {value!r}")
        return FlattenOptions(self.viewpoint, self.tessellation, self.tolerance_px,
                              straighten_horizon=self.straighten_horizon,
                              flat_normals=self.flat_normals,
                              resource_roots=self.resource_roots,
                              texture_mode=self.texture_mode,
                              texture_filter=self.texture_filter, shadows=self.shadows)


@dataclasses.dataclass
class RenderResult:
    """color : (h, w, 3) float32 linear, unclamped; alpha : (h, w) float32 coverage;
    tri : (h, w) int32 triangle seen by each pixel's first sample (−1: background);
    timings : seconds per stage (cast and shade summed over workers)."""

    color: np.ndarray
    alpha: np.ndarray
    tri: np.ndarray
    frame: FrameScene
    timings: dict


def sample_offsets(spp: int) -> np.ndarray:
    """(spp, 2) float64 sub-pixel positions in [0, 1)².

    spp = 1: the centre.  A square k²: the centres of a k×k grid.  Otherwise
    N-rooks strata (x_k = (k+½)/N, y_k = ((k·p mod N)+½)/N, p coprime to N near
    N·0.618), deterministic so renders are reproducible.
    """
    k = math.isqrt(spp)
    if k * k == spp:
        g = (np.arange(k) + 0.5) / k
        x, y = np.meshgrid(g, g)
        return np.stack([x.ravel(), y.ravel()], axis=1)
    p = max(1, round(spp * 0.618))
    while math.gcd(p, spp) != 1:
        p += 1
    idx = np.arange(spp)
    return np.stack([(idx + 0.5) / spp, ((idx * p) % spp + 0.5) / spp], axis=1)


def check_size(width: int, height: int, spp: int) -> None:
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise X3DError(f"image size {width}x{height} is out of range (1 to {MAX_PIXELS} pixels)")
    if not 1 <= spp <= MAX_SPP:
        raise X3DError(f"spp {spp} is out of range (1 to {MAX_SPP})")


def _render_tile(frame, accel, tables, width, height, offsets, row0, row1, options, out_color,
                 out_alpha, out_tri, out_depth):
    """Cast and shade image rows ``row0:row1`` into the output arrays (one worker)."""
    t0 = _time.perf_counter()
    origins, directions = frame.camera.primary_rows(row0, row1, width, height, offsets)
    t1 = _time.perf_counter()
    stats = {}
    if len(offsets) == 1 and tables is not None and opaque_and_plain(frame):
        shade_plain_into(frame, accel, tables, origins, directions, options.max_layers,
                         row0 * width, out_color, out_alpha, out_tri, out_depth, stats)
        t2 = _time.perf_counter()
        return {"rays": t1 - t0, "cast": stats["cast"], "shade": t2 - t1 - stats["cast"]}
    diff = differentials(frame, width, height, len(offsets))
    color, alpha, first, first_t = shade_rays(frame, accel, tables, origins, directions, diff,
                                              options.max_layers, stats)
    spp = len(offsets)
    a, b = row0 * width, row1 * width
    np.clip(color, -_FLOAT32_MAX, _FLOAT32_MAX, out=color)     # inf only from > 3.4e38
    if spp == 1:
        out_color[a:b] = color
        out_alpha[a:b] = alpha
        out_tri[a:b] = first
        if out_depth is not None:
            out_depth[a:b] = first_t
    else:
        out_color[a:b] = color.reshape(-1, spp, 3).mean(axis=1)
        out_alpha[a:b] = alpha.reshape(-1, spp).mean(axis=1)
        out_tri[a:b] = first.reshape(-1, spp)[:, 0]
        if out_depth is not None:
            out_depth[a:b] = first_t.reshape(-1, spp)[:, 0]
    t2 = _time.perf_counter()
    return {"rays": t1 - t0, "cast": stats["cast"], "shade": t2 - t1 - stats["cast"]}


def _accelerator(frame: FrameScene, cache) -> Accelerator:
    """The Embree scene of the frame: the previous frame's when the world mesh is the
    same object and the camera did not move (geometry is re-centred on the camera)."""
    last = getattr(cache, "last_accel", None)
    if last is not None and last[0] is frame.mesh and np.array_equal(last[1],
                                                                        frame.camera.position):
        return last[2]
    accel = Accelerator(frame.mesh.positions, frame.mesh.triangles, frame.camera.position)
    if accel.dropped.any():
        for shape in np.unique(frame.mesh.tri_shape[accel.dropped]):
            geometry = frame.shapes[shape].geometry
            count = int(np.sum(accel.dropped & (frame.mesh.tri_shape == shape)))
            warn(f"{count} triangle(s) reach more than {MAX_REACH:g} from the camera (or are "
                 "not finite), beyond single-precision ray tracing; not drawn", geometry.loc,
                 geometry.label())
    if cache is not None:
        cache.last_accel = (frame.mesh, frame.camera.position.copy(), accel)
    return accel


def render_frame(graph: SceneGraph, width: int, height: int, time: float = 0.0,
                 options: RenderOptions = RenderOptions(),
                 cache: TessellationCache | None = None, texture_cache=None) -> RenderResult:
    """Render ``graph`` at ``time`` seconds: the whole pipeline, top to bottom."""
    check_size(width, height, options.spp)
    timings = {}
    t0 = _time.perf_counter()
    values = evaluate(graph, time, options.seed_splines)
    t1 = _time.perf_counter()
    frame = flatten(graph, values, (width, height), options.flatten_options(), cache,
                    texture_cache)
    t2 = _time.perf_counter()
    accel = _accelerator(frame, cache)
    t3 = _time.perf_counter()
    tables = ShadingTables.of(frame) if options.kernel == "compiled" else None
    timings.update(evaluate=t1 - t0, flatten=t2 - t1, build=t3 - t2)

    offsets = sample_offsets(options.spp)
    n_pixels = width * height
    color = np.empty((n_pixels, 3), np.float32)
    alpha = np.empty(n_pixels, np.float32)
    tri = np.empty(n_pixels, np.int32)
    lines = frame.lines
    depth = np.empty(n_pixels) if lines is not None and not lines.is_empty else None
    rows_per_tile = max(1, options.tile_rays // (options.spp * width))
    bounds = list(range(0, height, rows_per_tile)) + [height]
    pool = ThreadPoolExecutor(max(1, options.threads))
    try:
        futures = [pool.submit(_render_tile, frame, accel, tables, width, height, offsets, a, b,
                               options, color, alpha, tri, depth)
                   for a, b in zip(bounds[:-1], bounds[1:])]
        tile_times = [f.result() for f in futures]
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)   # Ctrl-C: drop the queued tiles
        raise
    pool.shutdown(wait=True)
    if depth is not None:
        draw_lines(lines, frame.camera, width, height, color, alpha, depth)
    t4 = _time.perf_counter()
    for key in ("rays", "cast", "shade"):
        timings[key] = sum(t[key] for t in tile_times)
    timings["trace_wall"] = t4 - t3
    timings["total"] = t4 - t0
    if not np.all(np.isfinite(color)):
        # Never let a NaN reach a pixel: it would mean a bug upstream; name it.
        raise X3DError("internal error: non-finite pixel values (please report this scene)",
                       None, graph.path)
    return RenderResult(color.reshape(height, width, 3), alpha.reshape(height, width),
                        tri.reshape(height, width), frame, timings)


def background_image(frame: FrameScene, width: int, height: int) -> np.ndarray:
    """(h, w, 3) float64: the background alone, through each pixel centre."""
    j, i = np.mgrid[0:height, 0:width]
    _, directions = frame.camera.rays(i.ravel() + 0.5, j.ravel() + 0.5, width, height)
    return background_color(frame.background, directions).reshape(height, width, 3)
