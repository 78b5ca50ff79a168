"""Degenerate geometry: skipped (or warned about) or refused with an X3DError, never NaN.

References: a flat polygon lit by a directional light along its normal has the
exact colour OD·(N·L) = OD (X3D lighting equation, X3D-NOTES 1.1, ambient 0);
repeated or collinear points and zero-area triangles add nothing, so such a
polygon renders pixel-identical to the clean one; a concave polygon
(convex FALSE) covers exactly the pixels whose centres are inside it
(point-in-polygon in float64, pixels within 1 pixel of an edge left out).
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning

OD = np.array([0.25, 0.5, 0.75])
LIT = (f'<Appearance><Material diffuseColor="{OD[0]} {OD[1]} {OD[2]}" ambientIntensity="0"/>'
       "</Appearance>")
#: Orthographic view of the z = 0 plane, x and y in [-2, 2], light along −z.
ORTHO = ('<OrthoViewpoint position="0 0 5" fieldOfView="-2 -2 2 2"/>'
         '<NavigationInfo headlight="false"/><DirectionalLight direction="0 0 -1"/>')
SIZE = 64


def ifs(points, index, **attrs) -> str:
    extra = " ".join(f'{k}="{v}"' for k, v in attrs.items())
    pts = " ".join(str(float(c)) for p in points for c in p)
    idx = " ".join(map(str, index))
    return (f'<Shape>{LIT}<IndexedFaceSet coordIndex="{idx}" {extra}>'
            f'<Coordinate point="{pts}"/></IndexedFaceSet></Shape>')


def render(body, size=SIZE, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # any numpy RuntimeWarning is a finding
        warnings.simplefilter("default", X3DWarning)
        result = x3dtrace.loads(x3d(ORTHO + body)).render_result(size, size, spp=1, **kw)
    assert np.all(np.isfinite(result.color))
    return result


def pixel_centres(size=SIZE):
    c = -2 + (np.arange(size) + 0.5) * 4 / size
    x, y = np.meshgrid(c, -c)                      # row 0 is the top (y = +2)
    return x, y


def inside_polygon(poly, x, y):
    """Even–odd rule, float64."""
    inside = np.zeros(x.shape, bool)
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i][:2], poly[(i + 1) % n][:2]
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xi)
    return inside


def near_edges(poly, x, y, distance):
    near = np.zeros(x.shape, bool)
    n = len(poly)
    for i in range(n):
        a, b = np.array(poly[i][:2], float), np.array(poly[(i + 1) % n][:2], float)
        ab = b - a
        t = np.clip(((x - a[0]) * ab[0] + (y - a[1]) * ab[1]) / (ab @ ab), 0, 1)
        near |= np.hypot(x - a[0] - t * ab[0], y - a[1] - t * ab[1]) < distance
    return near


SQUARE = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]


def test_clean_square_has_the_exact_colour():
    result = render(ifs(SQUARE, [0, 1, 2, 3, -1]))
    x, y = pixel_centres()
    inside = (np.abs(x) < 0.95) & (np.abs(y) < 0.95)
    assert_allclose(result.color[inside], np.broadcast_to(OD, (inside.sum(), 3)), rtol=0,
                    atol=1e-6)


@pytest.mark.parametrize("points, index", [
    # zero-area triangles beside the square: repeated index, collinear corners
    (SQUARE + [(3, 3, 0), (4, 4, 0), (5, 5, 0)], [0, 1, 2, 3, -1, 4, 4, 5, -1, 4, 5, 6, -1]),
    # a repeated point inside the polygon
    (SQUARE, [0, 1, 1, 2, 3, -1]),
    # a repeated point closing the polygon
    (SQUARE, [0, 1, 2, 3, 0, -1]),
    # a collinear point on an edge, and the same point twice
    (SQUARE + [(0, -1, 0)], [0, 4, 1, 2, 3, -1]),
    (SQUARE + [(0, -1, 0)], [0, 4, 4, 1, 2, 3, -1]),
    # two coincident points (same position, different indices)
    (SQUARE + [(1, -1, 0)], [0, 1, 4, 2, 3, -1]),
])
@pytest.mark.parametrize("convex", ["true", "false"])
def test_repeated_and_collinear_points_change_nothing(points, index, convex):
    clean = x3dtrace.to_8bit(render(ifs(SQUARE, [0, 1, 2, 3, -1])).color)
    dirty = render(ifs(points, index, convex=convex))
    assert np.array_equal(x3dtrace.to_8bit(dirty.color), clean)
    assert np.all(np.isfinite(dirty.frame.mesh.normals))


@pytest.mark.parametrize("points, index", [
    ([(0, 0, 0), (1, 0, 0), (2, 0, 0)], [0, 1, 2, -1]),                  # collinear
    ([(1, 1, 1)], [0, 0, 0, -1, 0, 0, 0, 0, -1]),                        # one point
    ([(0, 0, 0), (1e-30, 0, 0), (0, 1e-30, 0)], [0, 1, 2, -1]),           # 1e-30 wide
    ([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), (4, 0, 0)], [0, 1, 2, 3, 4, -1]),
])
@pytest.mark.parametrize("convex", ["true", "false"])
def test_all_degenerate_faces_give_an_empty_shape(points, index, convex):
    result = render(ifs(points, index, convex=convex))
    assert result.alpha.max() == 0


L_SHAPE = [(-1.5, -1.5, 0), (1.5, -1.5, 0), (1.5, -0.5, 0), (-0.5, -0.5, 0), (-0.5, 1.5, 0),
           (-1.5, 1.5, 0)]
ARROW = [(-1.5, -1.5, 0), (0, -0.2, 0), (1.5, -1.5, 0), (0, 1.6, 0)]
COMB = [(-1.8, -1.5, 0), (1.8, -1.5, 0), (1.8, 1.5, 0), (1.0, 1.5, 0), (1.0, -0.5, 0),
        (0.4, -0.5, 0), (0.4, 1.5, 0), (-0.4, 1.5, 0), (-0.4, -0.5, 0), (-1.0, -0.5, 0),
        (-1.0, 1.5, 0), (-1.8, 1.5, 0)]


@pytest.mark.parametrize("poly", [L_SHAPE, ARROW, COMB], ids=["L", "arrow", "comb"])
@pytest.mark.parametrize("ccw", ["true", "false"])
def test_concave_polygon_with_convex_false_covers_exactly_its_inside(poly, ccw):
    order = list(range(len(poly))) if ccw == "true" else list(range(len(poly)))[::-1]
    result = render(ifs(poly, order + [-1], convex="false", ccw=ccw, solid="false"))
    x, y = pixel_centres()
    inside = inside_polygon(poly, x, y)
    clear = ~near_edges(poly, x, y, 4 / SIZE)
    assert (result.alpha[inside & clear] == 1).all()
    assert (result.alpha[~inside & clear] == 0).all()
    assert_allclose(result.color[inside & clear], np.broadcast_to(OD, ((inside & clear).sum(),
                                                                      3)), rtol=0, atol=1e-6)


@pytest.mark.parametrize("poly", [L_SHAPE, COMB], ids=["L", "comb"])
def test_concave_polygon_declared_convex_renders_without_nan(poly):
    """convex TRUE on a concave polygon: the standard leaves the result undefined;
    x3dtrace fans it. Defined values, no error."""
    render(ifs(poly, list(range(len(poly))) + [-1], solid="false"))


@pytest.mark.parametrize("convex", ["true", "false"])
@pytest.mark.parametrize("points", [
    [(-1, -1, 0), (1, -1, 1), (1, 1, 0), (0, 1.5, -1), (-1, 1, 0.5)],    # non-planar
    [(-1, -1, 0), (1, 1, 0), (1, -1, 0), (-1, 1, 0)],                    # bow-tie
    [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (0, 0, 2)],          # spike
], ids=["non-planar", "bow-tie", "spike"])
def test_non_planar_and_self_intersecting_polygons(points, convex):
    result = render(ifs(points, list(range(len(points))) + [-1], convex=convex, solid="false"))
    assert result.alpha.max() == 1
    normals = result.frame.mesh.normals.reshape(-1, 3)
    assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-12)


# -- non-finite and out-of-range values ------------------------------------------------------

@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-Infinity", "1e39", "-3.5e38"])
@pytest.mark.parametrize("where", ["Coordinate.point", "Transform.scale", "Sphere.radius",
                                   "Normal.vector"])
def test_non_finite_values_are_an_x3derror_at_load(value, where):
    bodies = {
        "Coordinate.point": f'<Shape><IndexedFaceSet coordIndex="0 1 2 -1"><Coordinate '
                            f'point="0 0 0 1 0 0 0 {value} 0"/></IndexedFaceSet></Shape>',
        "Transform.scale": f'<Transform scale="1 {value} 1"><Shape><Box/></Shape></Transform>',
        "Sphere.radius": f'<Shape><Sphere radius="{value}"/></Shape>',
        "Normal.vector": f'<Shape><IndexedFaceSet coordIndex="0 1 2 -1"><Coordinate point="0 0 0'
                         f' 1 0 0 0 1 0"/><Normal vector="0 0 {value}"/></IndexedFaceSet>'
                         "</Shape>",
    }
    pattern = re.escape(where) + r": bad .*(NaN or infinite|single-precision range)"
    with pytest.raises(X3DError, match=pattern):
        x3dtrace.loads(x3d(bodies[where]))


def test_huge_but_single_precision_coordinates_render_without_nan():
    render(ifs([(-1e30, -1, 0), (1e30, -1, 0), (0, 1e30, 0)], [0, 1, 2, -1]))
    render('<Transform scale="1e30 1e30 1e30"><Shape><Box/></Shape></Transform>')


def test_double_coordinates_beyond_float32_are_warned_about():
    """Points beyond float32 (CoordinateDouble 1e300) are left out with a warning; they
    used to overflow in the float32 cast and vanish silently."""
    body = (f'<Shape>{LIT}<IndexedFaceSet coordIndex="0 1 2 -1 0 2 3 -1"><CoordinateDouble '
            'point="-1 -1 0 1 -1 0 1 1 0 1e300 1e300 0"/></IndexedFaceSet></Shape>')
    with warnings.catch_warnings(record=True) as caught:
        render(body)                                # (pytest.warns would hide the error)
    assert any(issubclass(w.category, X3DWarning) for w in caught)


def test_geometry_beyond_1e18_is_drawn_or_warned_about():
    """Embree's float32 products overflow from about 1e19 (measured: visible up to
    1e18): such triangles are left out, and a warning says so."""
    s = 1e19
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = x3dtrace.loads(x3d(ifs([(-s, -1, 0), (s, -1, 0), (0, s, 0)],
                                        [0, 1, 2, -1]))).render_result(8, 8)
    assert result.alpha.mean() > 0 or any(issubclass(w.category, X3DWarning) for w in caught)


# -- primitives ------------------------------------------------------------------------------

@pytest.mark.parametrize("geometry", ['<Sphere radius="1e-30"/>', '<Box size="1e-30 1 1"/>',
                                      '<Cone height="1e-30"/>', '<Cone bottomRadius="1e-30"/>',
                                      '<Cylinder radius="1e-30"/>', '<Cylinder height="1e-30"/>',
                                      '<Sphere radius="1e6"/>'])
def test_tiny_and_huge_primitives_render_without_nan(geometry):
    render(f"<Shape>{LIT}{geometry}</Shape>", size=16)


@pytest.mark.parametrize("geometry", ['<Cone bottomRadius="1e30"/>', '<Sphere radius="1e20"/>'])
def test_huge_primitive_under_an_ortho_viewpoint(geometry):
    x3dtrace.loads(x3d(f"<OrthoViewpoint/><Shape>{LIT}{geometry}</Shape>")).render(16, 16)


# -- coincident faces --------------------------------------------------------------------------

@pytest.mark.parametrize("index", [[0, 1, 2, 3, -1, 3, 2, 1, 0, -1],
                                   [3, 2, 1, 0, -1, 0, 1, 2, 3, -1]], ids=["front first",
                                                                            "back first"])
def test_double_sided_card_is_opaque_from_both_sides(index):
    """A quad and its reverse, solid TRUE, as exporters write two-sided geometry: the
    ray meets both at the same t, and when Embree returns the back face the tracer
    takes the front face lying on it (x3dtrace.trace.coincident) instead of skipping both.
    Seen from the default Viewpoint (z = 10, fieldOfView π/4) the 2×2 square spans
    ±1/(10·tan(π/8))·20.5 ≈ ±4.95 pixels around the centre of the 41×41 image."""
    text = x3d('<NavigationInfo headlight="false"/><DirectionalLight direction="0 0 -1"/>'
               + ifs(SQUARE, index, solid="true"))
    result = x3dtrace.loads(text).render_result(41, 41, spp=1)
    half = 20.5 / (10 * np.tan(np.pi / 8))
    inside = np.abs(np.arange(41) + 0.5 - 20.5) < half - 0.5
    middle = result.alpha[np.ix_(inside, inside)]
    assert inside.sum() == 9 and (middle == 1).all(), f"{(middle < 1).mean():.0%} holes"


# -- lines and points (overlay.py), found by tools/fuzz_long.py ------------------------------------

ARC = ('<Shape><Appearance><Material emissiveColor="1 1 0"/></Appearance><Arc2D/></Shape>')


def test_line_scaled_to_1e30_is_drawn_or_skipped():
    x3dtrace.loads(x3d(f'<Transform scale="0 1e30 0">{ARC}</Transform>')).render(16, 16)


def test_line_behind_the_camera_is_skipped():
    x3dtrace.loads(x3d(f'<Transform translation="0 0 1e6">{ARC}</Transform>')).render(16, 16)


def test_line_at_1e30_draws_without_warnings():
    render(f'<Transform translation="0 1e30 0">{ARC}</Transform>', size=16)
