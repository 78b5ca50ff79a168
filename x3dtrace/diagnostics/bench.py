"""Benchmark a render stage by stage, against a bare embreex cast of the same rays.

``bench(scene, width, height)`` returns medians over repetitions of: load,
evaluate, flatten (tessellation), build (Embree), cast and shade (summed over
worker threads), write (PNG), the render's wall time, and the same primary
rays cast by :func:`x3dtrace.trace.accel.bare_cast` (plain ``EmbreeScene.run`` on
two threads) in the same process, with their ratio.  Each repetition renders
and then casts bare, side by side, and the ratios are medians of those pairs:
on a shared machine the load then moves both halves of a pair alike.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from x3dtrace.output.image import save_png
from x3dtrace.render import sample_offsets
from x3dtrace.scene import Scene, load
from x3dtrace.trace import accel


def _median(values):
    return float(statistics.median(values))


def bench(scene: Scene | str | Path, width: int, height: int, spp: int = 1,
          repeats: int = 5, time_s: float = 0.0, **options) -> dict:
    """Stage timings (seconds, medians of ``repeats``) and ratios, as a JSON-ready dict."""
    load_times = []
    if not isinstance(scene, Scene):
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            loaded = load(scene)
            load_times.append(time.perf_counter() - t0)
        scene = loaded
    warm = scene.render_result(width, height, spp=spp, time=time_s, **options)  # warm caches
    frame = warm.frame
    # The same primary rays, for the bare baseline (float32, camera-relative).
    _, directions = frame.camera.primary_rows(0, height, width, height, sample_offsets(spp))
    directions32 = np.ascontiguousarray(directions, dtype=np.float32)
    positions = frame.mesh.positions - frame.camera.position
    runs, writes, bare = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            result = scene.render_result(width, height, spp=spp, time=time_s, **options)
            runs.append(result.timings)
            t0 = time.perf_counter()
            save_png(result.color, Path(tmp) / "bench.png")
            writes.append(time.perf_counter() - t0)
            bare.append(accel.bare_cast(positions, frame.mesh.triangles, directions32))
    bare_build = _median(b[0] for b in bare)
    bare_cast = _median(b[1] for b in bare)
    render_over_cast = _median(r["total"] / b[1] for r, b in zip(runs, bare))
    render_over_build_cast = _median(r["total"] / (b[0] + b[1]) for r, b in zip(runs, bare))
    stage = {k: _median(r[k] for r in runs) for k in runs[0]}
    n_rays = len(directions32)
    return {
        "scene": scene.path, "size": [width, height], "spp": spp, "repeats": repeats,
        "triangles": frame.mesh.n_triangles,
        "shapes": [{"path": "/".join(s.path), "geometry": s.geometry.type_name,
                    "segments": s.segments, "triangles": s.n_triangles} for s in frame.shapes],
        "load_s": _median(load_times) if load_times else None,
        "stages_s": stage, "write_s": _median(writes),
        "bare_build_s": bare_build, "bare_cast_s": bare_cast,
        "rays": n_rays, "rays_per_s": n_rays / stage["trace_wall"],
        "bare_rays_per_s": n_rays / bare_cast,
        "render_over_bare_cast": render_over_cast,
        "build_and_render_over_bare_build_and_cast": render_over_build_cast,
    }
