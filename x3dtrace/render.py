"""The renderer: scene at time t → linear RGB image.  The pipeline reads top to bottom:

    prepare_frame:                         # shared with probe, passes, analytic
        values = evaluate(graph, t)            # animate: field values at t
        frame  = flatten(graph, values, size)  # world-space triangles, lights, camera
        accel  = Accelerator(frame.mesh, camera position)   # Embree build
    run_tiles, in a thread pool:  rays → integrator.shade_rays → average samples
    draw_lines                             # line and point geometry over the image

Tiles bound the memory (a tile's rays and hits, never the whole image's),
and each worker casts *and* shades its tile, since Embree and large numpy
operations release the GIL.

Memory: a frame runs inside one memory budget (:mod:`x3dtrace.model.memory`, the
``max_memory_bytes`` option): the image's planes and tiles (:func:`image_bytes`) are
charged first, then each texture and mesh as flattening meets it, each before it is
allocated, so a render that would not fit stops with an error naming what.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time as _time

import numpy as np

from x3dtrace.animation.values import FieldValues, evaluate
from x3dtrace.frame.flatten import flatten
from x3dtrace.frame.shapes import TessellationCache
from x3dtrace.frame.types import FlattenOptions, FrameScene
from x3dtrace.model import memory
from x3dtrace.model.errors import X3DError, warn
from x3dtrace.model.nodes import SceneGraph
from x3dtrace.options import MAX_PIXELS, MAX_SPP, RenderOptions, check_size  # noqa: F401
from x3dtrace.shading.background import background_color
from x3dtrace.shading.compiled import ShadingTables
from x3dtrace.shading.integrator import (
    differentials,
    opaque_and_plain,
    shade_plain_into,
    shade_rays,
)
from x3dtrace.shading.overlay import draw as draw_lines
from x3dtrace.trace.accel import MAX_REACH, Accelerator

_FLOAT32_MAX = float(np.finfo(np.float32).max)

# MAX_PIXELS and MAX_SPP, the limits that keep a render's time and memory bounded
# (docs/limits.md), and check_size, which holds a render to them, are declared in
# x3dtrace.options, where the commands check them before reading a scene; imported here
# under their old names.

#: Bytes per pixel of the planes :func:`render_frame` fills: colour (3 float32), alpha
#: (float32) and the triangle seen (int32).
PLANE_BYTES_PER_PIXEL = 20
#: Bytes per pixel of the depth plane (float64) of a frame with line or point geometry.
DEPTH_BYTES_PER_PIXEL = 8
#: Bytes per pixel that writing the image adds: its 8-bit planes and the encoder's
#: buffers (6 measured writing a 4096² PNG: tools/memory_4096.py --trace).
WRITE_BYTES_PER_PIXEL = 8
#: Bytes per ray of a tile being traced and shaded: its rays, hits, differentials and
#: the shading's temporaries (56 to 642 measured at spp 1 to 16 on the course scenes and
#: on 20 transparent, textured layers under 8 shadow-casting lights in fog).
RAY_BYTES = 1024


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


def rays_in_flight(width: int, height: int, spp: int, options: RenderOptions) -> int:
    """Rays of the tiles the worker threads hold at once: the largest tile
    (:func:`tile_bounds`; at least one image row of ``width × spp`` rays) times the
    threads that have one."""
    rows = max(1, options.tile_rays // (spp * width))
    tiles = -(-height // rows)
    return min(max(1, options.threads), tiles) * min(rows, height) * width * spp


def image_bytes(width: int, height: int, spp: int, options: RenderOptions) -> int:
    """Bytes a ``width`` × ``height`` render at ``spp`` takes besides its scene: the
    output planes and writing them (:data:`PLANE_BYTES_PER_PIXEL`,
    :data:`WRITE_BYTES_PER_PIXEL`) and the tiles in flight (:data:`RAY_BYTES` per ray);
    the depth plane of a frame with lines is charged once it is known."""
    return (width * height * (PLANE_BYTES_PER_PIXEL + WRITE_BYTES_PER_PIXEL)
            + rays_in_flight(width, height, spp, options) * RAY_BYTES)


def charge_image(width: int, height: int, spp: int, options: RenderOptions) -> None:
    """Charge the active memory budget with :func:`image_bytes` (an X3DError naming the
    image size when it is over)."""
    memory.charge("image", image_bytes(width, height, spp, options),
                  f"a {width}x{height} image at spp {spp} (its planes and "
                  f"{rays_in_flight(width, height, spp, options)} rays in flight)")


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


class AcceleratorCache:
    """The Embree scene of the last frame, owned by whoever renders a sequence of
    frames (a :class:`~x3dtrace.scene.Scene`).

    It is reused when the next frame's world mesh is the same object (the
    tessellation cache returns the same :class:`~x3dtrace.frame.types.WorldMesh` when
    nothing moved) and the camera did not move (geometry is re-centred on the camera).
    """

    def __init__(self):
        self._last = None          # (WorldMesh, camera position, Accelerator)

    def get(self, frame: FrameScene) -> Accelerator:
        last = self._last
        if (last is not None and last[0] is frame.mesh
                and np.array_equal(last[1], frame.camera.position)):
            return last[2]
        accel = build_accelerator(frame)
        self._last = (frame.mesh, frame.camera.position.copy(), accel)
        return accel


def build_accelerator(frame: FrameScene) -> Accelerator:
    """The Embree scene of the frame's world mesh, centred on the camera; warns for
    triangles too far for single-precision ray tracing."""
    accel = Accelerator(frame.mesh.positions, frame.mesh.triangles, frame.camera.position)
    if accel.dropped.any():
        for shape in np.unique(frame.mesh.tri_shape[accel.dropped]):
            geometry = frame.shapes[shape].geometry
            count = int(np.sum(accel.dropped & (frame.mesh.tri_shape == shape)))
            warn(f"{count} triangle(s) reach more than {MAX_REACH:g} from the camera (or are "
                 "not finite), beyond single-precision ray tracing; not drawn", geometry.loc,
                 geometry.label())
    return accel


@dataclasses.dataclass(frozen=True)
class PreparedFrame:
    """One frame made ready for casting: the objects every consumer of the pipeline
    shares (the render, ``probe``, the passes and the analytic reference).

    values : field values at ``time``; frame : the flattened world at (width, height);
    accel : the Embree scene re-centred on the camera (None when not asked for);
    tables : the compiled kernel's tables (None when ``options.kernel`` is "numpy");
    cache : the tessellation cache ``frame`` was built with (it answers per-shape mesh
    questions cheaply); timings : seconds of evaluate, flatten and build.
    """

    graph: SceneGraph
    values: FieldValues
    frame: FrameScene
    accel: Accelerator | None
    tables: ShadingTables | None
    width: int
    height: int
    time: float
    options: RenderOptions
    cache: TessellationCache
    timings: dict


def prepare_frame(graph: SceneGraph, width: int, height: int, time: float = 0.0,
                  options: RenderOptions = RenderOptions(),
                  cache: TessellationCache | None = None, texture_cache=None,
                  accel_cache: AcceleratorCache | None = None, *,
                  flatten_options: FlattenOptions | None = None,
                  accelerate: bool = True) -> PreparedFrame:
    """The first half of the pipeline: animate, flatten, build the Embree scene.

    flatten_options : instead of ``options.flatten_options()`` (the analytic
    reference flattens coarsely: it does not trace the triangles); accelerate : build
    the Embree scene (and the kernel tables).
    """
    check_size(width, height, options.spp)
    cache = TessellationCache() if cache is None else cache
    with memory.budget(options.max_memory_bytes):        # textures and meshes are charged
        t0 = _time.perf_counter()
        values = evaluate(graph, time, options.seed_splines)                # animate
        t1 = _time.perf_counter()
        fopts = options.flatten_options() if flatten_options is None else flatten_options
        frame = flatten(graph, values, (width, height), fopts, cache, texture_cache)  # flatten
        t2 = _time.perf_counter()
        accel = tables = None
        if accelerate:                                                      # build
            accel = (accel_cache.get(frame) if accel_cache is not None
                     else build_accelerator(frame))
            tables = ShadingTables.of(frame) if options.kernel == "compiled" else None
        t3 = _time.perf_counter()
    return PreparedFrame(graph, values, frame, accel, tables, width, height, float(time),
                         options, cache, {"evaluate": t1 - t0, "flatten": t2 - t1,
                                          "build": t3 - t2})


def tile_bounds(width: int, height: int, rays_per_pixel: int, tile_rays: int) -> list:
    """[(row0, row1), …]: image rows cut into tiles of about ``tile_rays`` rays."""
    rows_per_tile = max(1, tile_rays // (rays_per_pixel * width))
    bounds = list(range(0, height, rows_per_tile)) + [height]
    return list(zip(bounds[:-1], bounds[1:]))


def run_tiles(tile, bounds, threads: int) -> list:
    """The one tile loop: ``tile(row0, row1)`` for every tile, on ``threads`` worker
    threads (Embree, the kernels and large numpy operations release the GIL), each
    taking the next tile when it is free; the results in tile order.  The first
    exception (Ctrl-C included) stops the tiles not yet started and is raised here."""
    bounds = list(bounds)
    workers = max(1, min(int(threads), len(bounds)))
    if workers == 1:
        return [tile(a, b) for a, b in bounds]
    results: list = [None] * len(bounds)
    errors: list = []
    claim = iter(range(len(bounds)))               # next() on it is atomic under the GIL
    stop = threading.Event()

    def work() -> None:
        for i in claim:
            if stop.is_set():
                return
            try:
                results[i] = tile(*bounds[i])
            except BaseException as error:         # noqa: BLE001 - raised by the caller
                errors.append(error)
                stop.set()
                return

    pool = [threading.Thread(target=work, daemon=True) for _ in range(workers)]
    for thread in pool:
        thread.start()
    try:
        for thread in pool:
            while thread.is_alive():
                thread.join(0.1)                   # wakes for Ctrl-C
    except BaseException:
        stop.set()
        for thread in pool:
            thread.join()
        raise
    if errors:
        raise errors[0]
    return results


def render_frame(graph: SceneGraph, width: int, height: int, time: float = 0.0,
                 options: RenderOptions = RenderOptions(),
                 cache: TessellationCache | None = None, texture_cache=None,
                 accel_cache: AcceleratorCache | None = None) -> RenderResult:
    """Render ``graph`` at ``time`` seconds: the whole pipeline, top to bottom, inside
    one memory budget (``options.max_memory_bytes``), the image charged first."""
    check_size(width, height, options.spp)
    with memory.budget(options.max_memory_bytes) as budget:
        charge_image(width, height, options.spp, options)
        t0 = _time.perf_counter()
        prepared = prepare_frame(graph, width, height, time, options, cache, texture_cache,
                                 accel_cache)                   # animate, flatten, build
        frame, accel, tables = prepared.frame, prepared.accel, prepared.tables
        t3 = _time.perf_counter()

        offsets = sample_offsets(options.spp)                   # trace and shade, per tile
        n_pixels = width * height
        lines = frame.lines
        has_lines = lines is not None and not lines.is_empty
        if has_lines:
            budget.charge("depth plane", n_pixels * DEPTH_BYTES_PER_PIXEL,
                          f"the depth plane of a {width}x{height} image with lines or points")
        color = np.empty((n_pixels, 3), np.float32)
        alpha = np.empty(n_pixels, np.float32)
        tri = np.empty(n_pixels, np.int32)
        depth = np.empty(n_pixels) if has_lines else None
        tile_times = run_tiles(
            lambda a, b: _render_tile(frame, accel, tables, width, height, offsets, a, b,
                                      options, color, alpha, tri, depth),
            tile_bounds(width, height, options.spp, options.tile_rays), options.threads)
        if depth is not None:                                   # lines and points over it
            draw_lines(lines, frame.camera, width, height, color, alpha, depth)
    t4 = _time.perf_counter()
    timings = dict(prepared.timings)
    for key in ("rays", "cast", "shade"):
        timings[key] = sum(t[key] for t in tile_times)
    timings["trace_wall"] = t4 - t3
    timings["total"] = t4 - t0
    if not np.all(np.isfinite(color)):
        _non_finite(color, tri, frame, graph)
    return RenderResult(color.reshape(height, width, 3), alpha.reshape(height, width),
                        tri.reshape(height, width), frame, timings)


def _non_finite(color: np.ndarray, tri: np.ndarray, frame: FrameScene, graph: SceneGraph):
    """Never let a NaN reach a pixel: it means a bug upstream.  Raise an X3DError naming
    the geometry most of the bad pixels show (color : (n, 3) float32, tri : (n,) int32)."""
    bad = ~np.isfinite(color).all(axis=1)
    seen = tri[bad]
    seen = seen[seen >= 0]
    count = int(bad.sum())
    if seen.size:
        shapes = frame.mesh.tri_shape[seen]
        shape = int(np.bincount(shapes).argmax())
        geometry = frame.shapes[shape].geometry
        raise X3DError(f"internal error: {count} pixel(s) came out NaN or infinite, "
                       f"{int(np.sum(shapes == shape))} of them on this shape (please report "
                       "this scene)", geometry.loc, geometry.label())
    raise X3DError(f"internal error: {count} pixel(s) of the background came out NaN or "
                   "infinite (please report this scene)", None, graph.path)


def background_image(frame: FrameScene, width: int, height: int) -> np.ndarray:
    """(h, w, 3) float64: the background alone, through each pixel centre."""
    j, i = np.mgrid[0:height, 0:width]
    _, directions = frame.camera.rays(i.ravel() + 0.5, j.ravel() + 0.5, width, height)
    return background_color(frame.background, directions).reshape(height, width, 3)
