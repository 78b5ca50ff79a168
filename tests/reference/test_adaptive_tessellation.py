"""Acceptance 2: adaptive tessellation against the analytic silhouettes.

Scene: scenes/bench/spheres_sizes.x3d, twelve spheres of 1 to 400 pixels in
radius at 2048x1024 (a 1024x1024 view cannot hold a 400-pixel sphere and
eleven others without overlaps).  Reference: x3dtrace.diagnostics.analytic (exact
ray–sphere intersections through the renderer's own camera rays), so a
pixel's coverage differs only where the tessellated silhouette does.

Acceptance: coverage mismatch at most 0.1 % of the pixels, with at most half
the triangles of the smallest fixed level that reaches the same mismatch.
A fixed level n gives each sphere n·2·(n//2) − 2n triangles; that count
grows with n, so the acceptance holds when every level with fewer than twice
the adaptive count still mismatches more; the two even levels just under
that bound are rendered (mismatch falls with n, up to a few % of noise; the
chart tool scans every level).
Measured figures: tools/chart_speed_accuracy.py and the engineering report.
"""

import functools

import numpy as np

import x3dtrace
from tests.conftest import SCENES
from x3dtrace.animation.values import evaluate
from x3dtrace.diagnostics.analytic import render_analytic
from x3dtrace.frame.flatten import flatten
from x3dtrace.frame.types import FlattenOptions
from x3dtrace.geometry import tessellate

SCENE = SCENES / "bench" / "spheres_sizes.x3d"
W, H = 2048, 1024
BUDGET = 1e-3


@functools.cache
def scene():
    return x3dtrace.load(SCENE)


@functools.cache
def reference_coverage():
    return render_analytic(scene(), W, H).coverage > 0


@functools.cache
def render(tessellation=None, tolerance_px=None):
    kw = {} if tolerance_px is None else {"tolerance_px": tolerance_px}
    r = scene().render_result(W, H, tessellation=tessellation, **kw)
    mismatch = float(np.mean((r.alpha > 0) != reference_coverage()))
    return r.frame.mesh.n_triangles, mismatch, tuple(s.segments for s in r.frame.shapes)


def fixed_triangles(n: int, spheres: int = 12) -> int:
    return spheres * (2 * n * (n // 2) - 2 * n)


def frame(**options):
    graph = scene().graph
    return flatten(graph, evaluate(graph, 0.0), (W, H), FlattenOptions(**options))


def test_triangle_count_formula():
    assert frame(tessellation=40).mesh.n_triangles == fixed_triangles(40)
    assert frame(tessellation=41).mesh.n_triangles == fixed_triangles(41)


def test_segments_follow_the_size_on_screen():
    segments = [s.segments for s in frame().shapes]
    # The file lists the spheres from 400 down to 1 pixel.
    assert list(segments) == sorted(segments, reverse=True)
    assert segments[-1] == tessellate.MIN_SEGMENTS          # 1 pixel
    assert segments[0] > 4 * tessellate.MIN_SEGMENTS        # 400 pixels


def test_adaptive_silhouette_within_budget():
    triangles, mismatch, _ = render()
    assert mismatch <= BUDGET, f"{mismatch:.4%} of pixels, {triangles} triangles"


def check_half_the_triangles(tolerance_px):
    triangles, mismatch, segments = render(tolerance_px=tolerance_px)
    assert mismatch <= BUDGET
    # Largest fixed level with fewer than twice the adaptive triangles.
    n = tessellate.MIN_SEGMENTS
    while fixed_triangles(n + 1) < 2 * triangles:
        n += 1
    n -= n % 2
    for level in (n, n - 2):
        fixed, fixed_mismatch, _ = render(tessellation=level)
        assert fixed_mismatch > mismatch, (
            f"fixed {level} ({fixed} triangles) mismatches {fixed_mismatch:.4%} ≤ adaptive "
            f"{mismatch:.4%} with {triangles} triangles (segments {segments}): the adaptive "
            f"rule does not use half the triangles of the fixed level that matches it")


def test_adaptive_uses_half_the_triangles_default():
    """The default (0.1 px, off-axis sizes) meets acceptance 2."""
    check_half_the_triangles(None)


def test_adaptive_uses_half_the_triangles_at_a_tenth_of_a_pixel():
    """With a silhouette tolerance of 0.1 px the rule meets acceptance 2 (measured:
    66,120 triangles and 0.026 %; fixed 110, 142,560 triangles, is the first to match)."""
    check_half_the_triangles(0.1)
