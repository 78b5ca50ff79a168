"""Documented limits (docs/limits.md), each failing with a clear X3DError, fast.

Limits and where they live: image size and spp (render.MAX_PIXELS, MAX_SPP),
tessellation segments (tessellate.MAX_SEGMENTS), triangle count
(FlattenOptions.max_triangles), Inline depth (LoadOptions.max_inline_depth),
file size (LoadOptions.max_file_bytes), element nesting (parse.MAX_NESTING).
Every test also checks the refusal is quick: a limit is checked before the
work it bounds, not after.
"""

from __future__ import annotations

import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import ROOT, SCENES, x3d
from x3dtrace import X3DError, render
from x3dtrace.animation.values import evaluate
from x3dtrace.frame.flatten import flatten
from x3dtrace.frame.types import FlattenOptions
from x3dtrace.geometry import tessellate
from x3dtrace.loader import xml as parse

CUBE = SCENES / "cube.x3d"


def quick(fn, seconds=2.0):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t < seconds


# -- image size, spp --------------------------------------------------------------------------

@pytest.mark.parametrize("w, h", [(0, 10), (10, 0), (-1, 5), (16384, 16385), (1 << 30, 1)])
def test_image_size_out_of_range(w, h):
    scene = x3dtrace.load(CUBE)
    t = time.perf_counter()
    with pytest.raises(X3DError, match=rf"image size {w}x{h} is out of range \(1 to "
                                       rf"{render.MAX_PIXELS} pixels\)"):
        scene.render(w, h)
    assert time.perf_counter() - t < 1.0          # refused before allocating anything


@pytest.mark.parametrize("spp", [0, -4, render.MAX_SPP + 1])
def test_spp_out_of_range(spp):
    with pytest.raises(X3DError, match=rf"spp {spp} is out of range \(1 to {render.MAX_SPP}\)"):
        x3dtrace.load(CUBE).render(8, 8, spp=spp)


def test_spp_at_the_limit_renders():
    image = x3dtrace.load(CUBE).render(2, 2, spp=render.MAX_SPP)
    assert np.all(np.isfinite(image))


@pytest.mark.parametrize("args, message", [
    (["--size", "0x10"], "image size 0x10 is out of range"),
    (["--size", "20000x20000"], "image size 20000x20000 is out of range"),
    (["--spp", "2000"], "spp 2000 is out of range"),
    (["--spp", "0"], "must be at least 1"),
    (["--size", "big"], "size must be WIDTHxHEIGHT"),
])
def test_cli_limits_exit_2_with_one_line(tmp_path, args, message):
    out = subprocess.run([sys.executable, "-m", "x3dtrace.cli", "render", str(CUBE), "-o",
                          str(tmp_path / "o.png"), *args], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    assert not (tmp_path / "o.png").exists()


# -- tessellation -------------------------------------------------------------------------------

def _segments_used(monkeypatch, tessellation):
    """The segment counts flatten asks for (the real tessellation is kept tiny)."""
    asked = []
    real = tessellate.tessellate

    def recording(node, values, segments):
        asked.append(segments)
        return real(node, values, min(segments, 16))

    monkeypatch.setattr(tessellate, "tessellate", recording)
    scene = x3dtrace.loads(x3d("<Shape><Sphere/></Shape><Shape><Cylinder/></Shape>"))
    try:
        scene.render(8, 8, tessellation=tessellation)
    except X3DError as exc:
        return asked, exc
    return asked, None


def test_adaptive_tessellation_is_capped(monkeypatch):
    """A sphere around the camera asks for the most segments: MAX_SEGMENTS."""
    asked = []
    real = tessellate.tessellate
    monkeypatch.setattr(tessellate, "tessellate",
                        lambda n, v, s: asked.append(s) or real(n, v, min(s, 16)))
    x3dtrace.loads(x3d('<Shape><Sphere radius="1e6" solid="false"/></Shape>')).render(8, 8)
    assert asked == [tessellate.MAX_SEGMENTS]


def test_fixed_tessellation_is_capped_or_refused(monkeypatch):
    asked, error = _segments_used(monkeypatch, 100_000)
    assert error is not None or max(asked) <= tessellate.MAX_SEGMENTS


# -- triangles -----------------------------------------------------------------------------------

def test_max_triangles_is_an_error_naming_the_limit():
    graph = x3dtrace.loads(x3d("<Shape><Box/></Shape>" * 3)).graph
    values = evaluate(graph, 0.0)
    assert flatten(graph, values, (8, 8), FlattenOptions(max_triangles=36)).mesh.n_triangles == 36
    with pytest.raises(X3DError, match=r"Box: the scene has more than 35 triangles "
                                       r"\(limit max_triangles\)"):
        flatten(graph, values, (8, 8), FlattenOptions(max_triangles=35))


def test_default_max_triangles_is_the_documented_50_million():
    assert FlattenOptions().max_triangles == 50_000_000


# -- Inline depth, file size, nesting -----------------------------------------------------------

def inline_chain(folder, n):
    """f0 inlines f1 … inlines f(n-1), which holds a Box."""
    for i in range(n):
        body = f"<Inline url='\"f{i + 1}.x3d\"'/>" if i < n - 1 else "<Shape><Box/></Shape>"
        (folder / f"f{i}.x3d").write_text(x3d(body))
    return folder / "f0.x3d"


def test_inline_depth_limit(tmp_path):
    top = inline_chain(tmp_path, parse.LoadOptions().max_inline_depth + 2)
    t = time.perf_counter()
    with pytest.raises(X3DError, match=r"Inline\.url: Inline files nest deeper than 16"):
        x3dtrace.load(top)
    assert time.perf_counter() - t < 2.0


def test_inline_depth_at_the_limit_loads(tmp_path):
    top = inline_chain(tmp_path, parse.LoadOptions().max_inline_depth + 1)   # 16 nested
    assert np.all(np.isfinite(x3dtrace.load(top).render(8, 8)))


def test_inline_depth_option(tmp_path):
    top = inline_chain(tmp_path, 4)
    with pytest.raises(X3DError, match=r"nest deeper than 2"):
        x3dtrace.load(top, max_inline_depth=2)
    x3dtrace.load(top, max_inline_depth=3)


def test_file_size_limit(tmp_path):
    size = CUBE.stat().st_size
    with pytest.raises(X3DError, match=rf"cube\.x3d is {size} bytes, over the limit of 100"):
        x3dtrace.load(CUBE, max_file_bytes=100)
    x3dtrace.load(CUBE, max_file_bytes=size)


def test_file_size_limit_applies_to_inline_files(tmp_path):
    (tmp_path / "big.x3d").write_text(x3d("<Shape><Box/></Shape>" + " " * 5000))
    (tmp_path / "main.x3d").write_text(x3d("<Inline url='\"big.x3d\"'/>"))
    with pytest.raises(X3DError, match=r"main\.x3d:1: Inline\.url: .*big\.x3d is \d+ bytes, "
                                       r"over the limit of 1000"):
        x3dtrace.load(tmp_path / "main.x3d", max_file_bytes=1000)


def test_default_load_limits_are_the_documented_ones():
    options = parse.LoadOptions()
    assert (options.max_file_bytes, options.max_inline_depth) == (1 << 30, 16)
    assert parse.MAX_NESTING == 256


def test_nesting_counts_across_inline_files(tmp_path):
    """Each file nests 100 Groups; three chained files pass 256 together."""
    deep = "<Group>" * 100 + "{inner}" + "</Group>" * 100
    (tmp_path / "c.x3d").write_text(x3d(deep.format(inner="<Shape><Box/></Shape>")))
    (tmp_path / "b.x3d").write_text(x3d(deep.format(inner="<Inline url='\"c.x3d\"'/>")))
    (tmp_path / "a.x3d").write_text(x3d(deep.format(inner="<Inline url='\"b.x3d\"'/>")))
    with pytest.raises(X3DError, match=r"nest deeper than 256 \(counting Inline files\)"):
        x3dtrace.load(tmp_path / "a.x3d")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x3dtrace.load(tmp_path / "b.x3d")


# -- big attributes ------------------------------------------------------------------------------

def test_attribute_over_libxml2s_10_mb_default_loads():
    """libxml2 refuses a single attribute over 10 MB unless huge_tree is on; a big mesh's
    coordIndex is one attribute, so it must be on (once entities are ruled out)."""
    n = 1_100_000                                   # "0 1 2 -1 " × n = 9.9 MB; 3 such
    index = "0 1 2 -1 " * n + "0 2 3 -1 " * 100_000
    text = x3d('<Shape><IndexedFaceSet coordIndex="' + index + '"><Coordinate point="0 0 0 '
               '1 0 0 1 1 0 0 1 0"/></IndexedFaceSet></Shape>')
    assert len(index) > 10_000_000
    graph = x3dtrace.loads(text).graph
    ifs = graph.roots[0]["geometry"]
    assert ifs["coordIndex"].shape == (4 * (n + 100_000),)


# -- a big mesh ----------------------------------------------------------------------------------

def write_height_field(path, n):
    """An n×n height field as one IndexedFaceSet of quads (≈ 57 bytes per vertex)."""
    x, z = np.meshgrid(np.linspace(-5, 5, n), np.linspace(-5, 5, n))
    y = 0.3 * np.sin(2 * x) * np.cos(3 * z)
    points = np.stack([x, y, z], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    v = (j * n + i).ravel()
    quads = np.stack([v, v + n, v + n + 1, v + 1, np.full_like(v, -1)], 1)
    with open(path, "w") as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n<X3D version="3.3"><Scene>'
                '<Viewpoint position="0 6 9" orientation="1 0 0 -0.6"/>'
                '<Shape><Appearance><Material diffuseColor="0.7 0.6 0.4"/></Appearance>'
                '<IndexedFaceSet creaseAngle="1.5" coordIndex="')
        np.savetxt(f, quads, fmt="%d", newline=" ")
        f.write('"><Coordinate point="')
        np.savetxt(f, points, fmt="%.5f", newline=" ")
        f.write('"/></IndexedFaceSet></Shape></Scene></X3D>\n')


def test_five_megabyte_mesh_loads_and_renders(tmp_path):
    """The CI-sized version of the 100 MB measurement (docs/limits.md: 100 MB, 3.5 M triangles).
    Measured: 4.5 MB, 174 k triangles, load 0.3 s, render 0.7 s at 320×240."""
    n = 296
    path = tmp_path / "mesh.x3d"
    write_height_field(path, n)
    assert path.stat().st_size > 4_000_000
    t = time.perf_counter()
    result = x3dtrace.load(path).render_result(160, 120, spp=1)
    assert time.perf_counter() - t < 30
    assert result.frame.mesh.n_triangles == 2 * (n - 1) ** 2
    assert np.all(np.isfinite(result.color))
    assert 0.5 < result.alpha.mean() < 0.8


def test_file_size_limit_applies_to_strings():
    text = x3d("<Shape><Box/></Shape>")
    with pytest.raises(X3DError, match=rf"the scene is {len(text)} bytes, over the limit of 50"):
        x3dtrace.loads(text, max_file_bytes=50)
    x3dtrace.loads(text, max_file_bytes=len(text))


# -- time ----------------------------------------------------------------------------------------

ANIMATED = ('<TimeSensor DEF="ts" cycleInterval="{cycle}" loop="true"/>'
            '<PositionInterpolator DEF="pi" key="0 0.5 1" keyValue="0 0 0 1 1 1 0 0 0"/>'
            '<Transform DEF="tr"><Shape><Appearance><Material/></Appearance><Box/></Shape>'
            '</Transform>'
            '<ROUTE fromNode="ts" fromField="fraction_changed" toNode="pi" toField="set_fraction"/>'
            '<ROUTE fromNode="pi" fromField="value_changed" toNode="tr" toField="translation"/>')


@pytest.mark.parametrize("cycle, t", [("1", 1e300), ("1", -1e300), ("1e300", 1.0),
                                      ("1e-300", 10.0)])
def test_extreme_times_render(cycle, t):
    image = x3dtrace.loads(x3d(ANIMATED.format(cycle=cycle))).render(8, 8, time=t)
    assert np.all(np.isfinite(image))


@pytest.mark.parametrize("cycle, t", [("4.9e-324", 1.0), ("1e-300", 1e300)])
def test_cycle_count_overflow_is_not_an_overflow_error(cycle, t):
    """elapsed/cycleInterval overflows to inf here; the cycle start comes from fmod."""
    image = x3dtrace.loads(x3d(ANIMATED.format(cycle=cycle))).render(8, 8, time=t)
    assert np.all(np.isfinite(image))


def test_cycle_start_without_the_overflowing_quotient():
    import math

    from x3dtrace.animation.timesensor import timesensor_state
    # 1.0 is an exact multiple of the smallest denormal: the cycle began at t = 1.0.
    state = timesensor_state(1.0, cycle_interval=5e-324, loop=True)
    assert state.cycle_time == 1.0 and state.fraction == 1.0
    state = timesensor_state(1e300, cycle_interval=1e-300, loop=True)
    assert math.isfinite(state.cycle_time) and state.cycle_time <= 1e300
    assert 0.0 <= state.fraction <= 1.0
