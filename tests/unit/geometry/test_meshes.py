"""Unit tests for x3dtrace.geometry.meshes (X3D mesh fields -> LocalMesh).

Reference values are worked out by hand from the X3D rules in
X3D-NOTES.md section 2; each test says where its numbers come from.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from x3dtrace.geometry.meshes import (
    bbox_texcoords,
    indexed_face_set,
    indexed_triangle_fan_set,
    indexed_triangle_set,
    indexed_triangle_strip_set,
    triangle_fan_set,
    triangle_set,
    triangle_strip_set,
)
from x3dtrace.model.errors import GeometryError

TOL = dict(rtol=0, atol=1e-12)
S2 = math.sqrt(2.0)
S3 = math.sqrt(3.0)


def tri_cross(mesh):
    """Geometric (unnormalised) normal of each output triangle, (T,3)."""
    p = mesh.positions[mesh.triangles]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def tri_area(mesh):
    return 0.5 * np.linalg.norm(tri_cross(mesh), axis=1)


def assert_front_facing(mesh):
    """Every triangle is ccw seen from the side its corner normals point to."""
    c = tri_cross(mesh)
    assert np.all(np.einsum("tj,tkj->tk", c, mesh.normals) > 0)


def assert_unit_normals(mesh):
    assert np.all(np.isfinite(mesh.normals))
    assert_allclose(np.linalg.norm(mesh.normals, axis=2), 1.0, rtol=0, atol=1e-12)


# A tilted quad: edges (2,0,0) and (0,1,1) from point 0, so the Newell normal
# is (2,0,0) x (0,1,1) = (0,-2,2) -> (0,-1,1)/sqrt2 (by hand).
QUAD = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 1], [0, 1, 1]], float)


# ---------------------------------------------------------------- IndexedFaceSet


def test_quad_splits_into_two_ccw_triangles_with_newell_normal():
    m = indexed_face_set(QUAD, [0, 1, 2, 3, -1])
    # fan from the first vertex: (0,1,2), (0,2,3)
    assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3]])
    assert m.triangles.dtype == np.int64
    assert m.normals.shape == (2, 3, 3)
    assert_allclose(m.normals, np.broadcast_to([0, -1 / S2, 1 / S2], (2, 3, 3)), **TOL)
    assert_front_facing(m)
    # each triangle is half of the 2 x sqrt2 rectangle
    assert_allclose(tri_area(m), [S2, S2], **TOL)
    assert m.colors is None and m.texcoords is None
    assert m.solid


def test_last_separator_is_optional_and_short_faces_are_skipped():
    a = indexed_face_set(QUAD, [0, 1, 2, 3, -1])
    b = indexed_face_set(QUAD, [0, 1, -1, 3, -1, -1, 0, 1, 2, 3])
    assert_array_equal(a.triangles, b.triangles)
    assert_allclose(a.normals, b.normals, **TOL)


@pytest.mark.parametrize("faces", [[[0, 1, 2], [0, 2, 3]], [[0, 1, 2, 3], [3, 2, 1, 0]]])
@pytest.mark.parametrize("trailing", [True, False])
def test_uniform_layouts_match_the_general_path(faces, trailing):
    # all-triangle / all-quad coordIndex layouts take a fast path; an extra
    # empty face (-1 -1) forces the general one: same mesh either way
    pts = QUAD
    fast = [i for f in faces for i in f + [-1]]
    general = [-1] + fast
    if not trailing:
        fast = fast[:-1]
    tc = np.arange(8.0).reshape(4, 2)
    tci_fast = [3 - i if i >= 0 else -1 for i in fast]
    tci_general = [3 - i if i >= 0 else -1 for i in general]
    a = indexed_face_set(pts, fast, texcoords=tc, tex_coord_index=tci_fast, crease_angle=0.3)
    b = indexed_face_set(pts, general, texcoords=tc, tex_coord_index=tci_general,
                         crease_angle=0.3)
    assert_array_equal(a.triangles, b.triangles)
    assert_allclose(a.normals, b.normals, **TOL)
    assert_allclose(a.texcoords, b.texcoords, **TOL)
    assert_allclose(a.texcoords, tc[3 - a.triangles], **TOL)


def test_ccw_false_reverses_winding_and_normals():
    m = indexed_face_set(QUAD, [0, 1, 2, 3, -1], ccw=False, solid=False)
    assert_array_equal(m.triangles, [[0, 2, 1], [0, 3, 2]])
    # the front is now the other side: -(0,-1,1)/sqrt2
    assert_allclose(m.normals, np.broadcast_to([0, 1 / S2, -1 / S2], (2, 3, 3)), **TOL)
    assert_front_facing(m)
    assert not m.solid


def test_input_arrays_are_not_frozen_or_aliased():
    pts = QUAD.copy()
    m = indexed_face_set(pts, np.array([0, 1, 2, 3]))
    pts[0, 0] = 99.0  # still writeable, and the mesh kept its own copy
    assert m.positions[0, 0] == 0.0


# L-shaped hexagon: the 2x2 square minus its top-right 1x1 square; shoelace
# area = 4 - 1 = 3.  Listed starting at the vertex (2,1), which cannot see
# (0,2): the segment between them passes through (1.5,1.25), outside the L,
# so a fan from the first vertex would leave the polygon.
L_2D = np.array([[2, 1], [1, 1], [1, 2], [0, 2], [0, 0], [2, 0]], float)


def in_l(xy):
    x, y = xy[..., 0], xy[..., 1]
    inside_square = (x >= -1e-12) & (x <= 2 + 1e-12) & (y >= -1e-12) & (y <= 2 + 1e-12)
    in_notch = (x > 1 + 1e-12) & (y > 1 + 1e-12)
    return inside_square & ~in_notch


def interior_samples(p):
    """Barycentric sample points strictly inside each triangle, (T,k,dim)."""
    w = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [2, 2, 1], [2, 1, 2], [1, 2, 2],
                  [10, 1, 1], [1, 10, 1], [1, 1, 10]], float)
    w /= w.sum(axis=1, keepdims=True)
    return np.einsum("kc,tcd->tkd", w, p)


def shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_concave_polygon_with_convex_false(plane):
    assert shoelace(L_2D) == pytest.approx(3.0, abs=1e-12)  # the hand value
    if plane == "xy":
        pts = np.column_stack([L_2D, np.full(6, 0.5)])
        to2d, normal = (lambda p: p[..., :2]), np.array([0, 0, 1.0])
    else:  # (u, v) -> (u, 0.5, -v): ccw about +z becomes ccw about +y
        pts = np.column_stack([L_2D[:, 0], np.full(6, 0.5), -L_2D[:, 1]])
        to2d, normal = (lambda p: np.stack([p[..., 0], -p[..., 2]], -1)), np.array([0, 1, 0.0])
    m = indexed_face_set(pts, np.arange(6), convex=False)
    assert m.n_triangles == 4  # n - 2 ears
    assert_allclose(tri_area(m).sum(), 3.0, rtol=0, atol=1e-12)
    p2 = to2d(m.positions[m.triangles])
    assert np.all(in_l(interior_samples(p2)))
    assert_allclose(m.normals, np.broadcast_to(normal, m.normals.shape), **TOL)
    assert_front_facing(m)
    # the same polygon fan-triangulated (convex TRUE) does leave the L
    fan = indexed_face_set(pts, np.arange(6))
    assert not np.all(in_l(interior_samples(to2d(fan.positions[fan.triangles]))))


def test_concave_polygon_convex_false_ccw_false():
    pts = np.column_stack([L_2D, np.zeros(6)])
    m = indexed_face_set(pts, np.arange(6), convex=False, ccw=False)
    assert_allclose(tri_area(m).sum(), 3.0, rtol=0, atol=1e-12)
    assert_allclose(m.normals, np.broadcast_to([0, 0, -1.0], m.normals.shape), **TOL)
    assert_front_facing(m)


def test_concave_quad_convex_false_splits_at_the_reflex_vertex():
    # dart a(0,0) b(2,0) c(0,2) d(.5,.5), reflex at d.  Shoelace by hand:
    # 0 + (2*2 - 0) + (0*.5 - .5*2) + 0 = 3 -> area 1.5.  The diagonal b-d
    # gives (a,b,d) area .5 and (b,c,d) area 1.
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0.5, 0.5, 0]], float)
    m = indexed_face_set(pts, [0, 1, 2, 3], convex=False)
    assert_array_equal(m.triangles, [[0, 1, 3], [1, 2, 3]])
    assert_allclose(tri_area(m), [0.5, 1.0], **TOL)
    assert_front_facing(m)
    # rotate the start so the reflex vertex is 'c' (index 2 of the face): diagonal a-c
    m = indexed_face_set(pts, [1, 2, 3, 0], convex=False)
    assert_allclose(tri_area(m).sum(), 1.5, **TOL)
    assert_front_facing(m)
    assert sorted(map(tuple, np.sort(m.triangles, axis=1))) == [(0, 1, 3), (1, 2, 3)]


# Unit cube, faces ccw seen from outside (normals checked by hand: e.g. face
# 0,3,2,1: (0,1,0) x (1,1,0) = (0,0,-1)).
CUBE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                 [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
CUBE_FACES = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [3, 7, 6, 2], [0, 4, 7, 3], [1, 2, 6, 5]]
CUBE_NORMALS = [[0, 0, -1], [0, 0, 1], [0, -1, 0], [0, 1, 0], [-1, 0, 0], [1, 0, 0]]
CUBE_INDEX = np.array([i for f in CUBE_FACES for i in f + [-1]])


@pytest.mark.parametrize("crease", [0.0, 1.5])
def test_cube_corner_below_crease_is_flat(crease):
    # 1.5 rad < 90 deg: every cube edge stays sharp
    m = indexed_face_set(CUBE, CUBE_INDEX, crease_angle=crease)
    assert m.n_triangles == 12
    expected = np.repeat(np.repeat(np.array(CUBE_NORMALS, float), 2, axis=0)[:, None], 3, axis=1)
    assert_allclose(m.normals, expected, **TOL)


@pytest.mark.parametrize("crease", [1.6, 4.0])
def test_cube_corner_above_crease_is_averaged(crease):
    # 1.6 rad > 90 deg (edge-linked path) and 4.0 > pi (plain per-vertex
    # average): three faces meet at each corner, each with a 90 degree
    # interior angle, so the angle-weighted average is the sum of three axis
    # normals: (+-1,+-1,+-1)/sqrt3, pointing away from the cube's centre.
    m = indexed_face_set(CUBE, CUBE_INDEX, crease_angle=crease)
    corner = m.positions[m.triangles] - 0.5          # (+-.5, +-.5, +-.5)
    assert_allclose(m.normals, np.sign(corner) / S3, **TOL)
    # ccw FALSE with the faces listed the other way round gives the same normals
    rev = np.array([i for f in CUBE_FACES for i in f[::-1] + [-1]])
    m2 = indexed_face_set(CUBE, rev, crease_angle=crease, ccw=False)
    assert_allclose(m2.normals, np.sign(m2.positions[m2.triangles] - 0.5) / S3, **TOL)
    assert_front_facing(m2)


def test_vertex_normals_are_angle_weighted_not_area_weighted():
    # A 1 x 2 x 3 box: at each corner three faces of areas 2, 3 and 6 meet,
    # each with a 90 degree corner angle.  Angle weights give (+-1,+-1,+-1)/sqrt3
    # as for the cube; area weights would tilt it towards the big faces.
    m = indexed_face_set(CUBE * [1, 2, 3], CUBE_INDEX, crease_angle=1.6)
    assert_allclose(m.normals, np.sign(CUBE[m.triangles] - 0.5) / S3, **TOL)


def test_vertex_normals_average_unit_face_normals():
    # Roof with ridge 0-1: face A (0,2,1) has unit normal (0,-1,1)/sqrt2 (90 deg
    # corner at vertex 0), face B (0,1,3), 3 = (sqrt2,1,-1), has (0,1,1)/sqrt2
    # (45 deg corner).  Each face counts once (X_ITE's refineNormals; the
    # standard's "average"): (0,-1,1)/sqrt2 + (0,1,1)/sqrt2 -> (0, 0, 1), not the
    # angle-weighted (0,-1,3)/sqrt10.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, -1, -1], [S2, 1, -1]], float)
    m = indexed_triangle_set(pts, [0, 2, 1, 0, 1, 3])
    assert_allclose(m.normals[m.triangles == 0], [[0, 0, 1]] * 2, **TOL)
    m = indexed_face_set(pts, [0, 2, 1, -1, 0, 1, 3], crease_angle=2.0)  # faces 90 deg apart
    assert_allclose(m.normals[m.triangles == 0], [[0, 0, 1]] * 2, **TOL)


def test_big_and_small_faces_count_the_same():
    # The L hexagon in z = 0 (normal +z) and a quad hinged on its edge (2,1)-(1,1),
    # rising 20 deg into the notch with normal (0,-s,c).  With crease 1 rad the edge
    # is smooth and the normal at (1,1) is normalise((0,0,1) + (0,-s,c)): the
    # hexagon's 270 deg corner and larger area give it no extra weight.
    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    pts = np.vstack([np.column_stack([L_2D, np.zeros(6)]), [[2, 1 + c, s], [1, 1 + c, s]]])
    ci = [0, 1, 2, 3, 4, 5, -1, 1, 0, 6, 7, -1]
    m = indexed_face_set(pts, ci, crease_angle=1.0, convex=False)
    expected = np.array([0, -s, 1 + c]) / math.hypot(s, 1 + c)
    at = m.normals[m.triangles == 1]
    assert at.shape[0] >= 2
    assert_allclose(at, np.broadcast_to(expected, at.shape), rtol=0, atol=1e-12)


def prism(n_sides):
    """Closed n-sided prism around +Y: rim points (cos t, +-1, sin t), t = 2 pi i / n."""
    t = 2 * np.pi * np.arange(n_sides) / n_sides
    bottom = np.column_stack([np.cos(t), -np.ones(n_sides), np.sin(t)])
    top = np.column_stack([np.cos(t), np.ones(n_sides), np.sin(t)])
    pts = np.vstack([bottom, top])
    faces = []
    for i in range(n_sides):
        j = (i + 1) % n_sides
        faces.append([i, n_sides + i, n_sides + j, j])   # outward (checked below)
    faces.append(list(range(2 * n_sides - 1, n_sides - 1, -1)))  # top, ccw from above
    faces.append(list(range(n_sides)))                            # bottom, ccw from below
    return pts, np.array([i for f in faces for i in f + [-1]])


@pytest.mark.parametrize("n_sides, crease, smooth_sides", [
    (16, 0.5, True),    # 22.5 deg = 0.393 rad between side normals < 0.5: smooth
    (12, 0.6, True),    # 30 deg = 0.5236 rad < 0.6: smooth
    (12, 0.5, False),   # 30 deg = 0.5236 rad is NOT less than 0.5: sharp
])
def test_prism_keeps_90_degree_rim_sharp_and_smooths_side_edges(n_sides, crease, smooth_sides):
    pts, index = prism(n_sides)
    flat = indexed_face_set(pts, index)
    # set-up check: side face i has the outward normal at angle (i + 1/2) step
    step = 2 * np.pi / n_sides
    mid = step * (np.arange(n_sides) + 0.5)
    side_n = np.column_stack([np.cos(mid), np.zeros(n_sides), np.sin(mid)])
    assert_allclose(flat.normals[: 2 * n_sides: 2, 0], side_n, rtol=0, atol=1e-12)

    m = indexed_face_set(pts, index, crease_angle=crease)
    assert_unit_normals(m)
    nt_side = 2 * n_sides
    side_pos = m.positions[m.triangles[:nt_side]]        # (2n,3,3) corner positions
    if smooth_sides:
        # a rim vertex at angle t is shared by two side quads whose normals are
        # at t -+ step/2 with equal (90 deg) corner angles: the bisector (cos t, 0, sin t)
        radial = side_pos * [1, 0, 1]
        assert_allclose(m.normals[:nt_side], radial, rtol=0, atol=1e-12)
    else:
        assert_allclose(m.normals[:nt_side], flat.normals[:nt_side], rtol=0, atol=1e-12)
    # caps stay flat: the rim edge is 90 degrees
    caps = m.normals[nt_side:]
    cap_y = np.sign(m.positions[m.triangles[nt_side:], 1])
    assert_allclose(caps, np.stack([0 * cap_y, cap_y, 0 * cap_y], -1), rtol=0, atol=1e-12)


def test_crease_links_faces_through_shared_edges():
    # Three triangles fanned around O = origin with rim points
    # A_k = (cos 30k, sin 30k, 1): adjacent face normals are 21.5 deg apart,
    # the outer two 42.2 deg (premise checked below).  With crease 0.5 rad
    # (28.6 deg) both shared edges O-A1 and O-A2 are smooth, so all three
    # corners at O get one normal: the angle-weighted mean; the three angles
    # at O are equal (rotational symmetry about z), so it is the plain mean of
    # the three unit face normals.  (Comparing each face only with its own
    # normal would give the outer corners mean(n0, n1) instead.)
    a = [np.array([math.cos(math.radians(30 * k)), math.sin(math.radians(30 * k)), 1.0])
         for k in range(4)]
    pts = np.array([[0.0, 0, 0]] + a)
    n = [np.cross(a[k], a[k + 1]) for k in range(3)]
    n = [v / np.linalg.norm(v) for v in n]
    assert math.degrees(math.acos(n[0] @ n[1])) < math.degrees(0.5) < math.degrees(
        math.acos(n[0] @ n[2]))
    m = indexed_face_set(pts, [0, 1, 2, -1, 0, 2, 3, -1, 0, 3, 4], crease_angle=0.5)
    at_o = m.normals[m.triangles == 0]
    expected = (n[0] + n[1] + n[2]) / np.linalg.norm(n[0] + n[1] + n[2])
    assert_allclose(at_o, np.broadcast_to(expected, (3, 3)), rtol=0, atol=1e-12)


def test_faces_touching_only_at_a_vertex_are_not_smoothed_below_pi():
    # two coplanar-ish triangles meeting only at vertex 0 (no shared edge)
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.1], [-1, 0, 0], [-1, -1, 0.1]], float)
    m = indexed_face_set(pts, [0, 1, 2, -1, 0, 3, 4], crease_angle=3.0)
    flat = indexed_face_set(pts, [0, 1, 2, -1, 0, 3, 4])
    assert_allclose(m.normals, flat.normals, **TOL)


def test_given_normals_per_vertex_and_per_face():
    normals = np.array([[0, 0, 2.0], [0, 3.0, 0], [1, 0, 0], [0, 0, 0]])  # normalised on use
    ci = [0, 1, 2, -1, 0, 2, 3, -1]
    # per vertex, normalIndex mirrors coordIndex
    m = indexed_face_set(QUAD, ci, normals=normals, normal_index=[0, 1, 2, -1, 2, 1, 0, -1])
    assert_allclose(m.normals[0], [[0, 0, 1], [0, 1, 0], [1, 0, 0]], **TOL)
    assert_allclose(m.normals[1], [[1, 0, 0], [0, 1, 0], [0, 0, 1]], **TOL)
    # per vertex, no normalIndex: coordIndex itself; normal 3 is zero -> face normal
    m = indexed_face_set(QUAD, ci, normals=normals)
    assert_allclose(m.normals[1, 2], [0, -1 / S2, 1 / S2], **TOL)
    assert_allclose(m.normals[1, :2], [[0, 0, 1], [1, 0, 0]], **TOL)
    # per face with and without normalIndex
    m = indexed_face_set(QUAD, ci, normals=normals, normal_per_vertex=False)
    assert_allclose(m.normals, [[[0, 0, 1]] * 3, [[0, 1, 0]] * 3], **TOL)
    m = indexed_face_set(QUAD, ci, normals=normals, normal_per_vertex=False, normal_index=[2, 0])
    assert_allclose(m.normals, [[[1, 0, 0]] * 3, [[0, 0, 1]] * 3], **TOL)


def test_normal_per_vertex_false_without_normals_is_flat_even_with_crease():
    m = indexed_face_set(CUBE, CUBE_INDEX, crease_angle=3.0, normal_per_vertex=False)
    expected = np.repeat(np.repeat(np.array(CUBE_NORMALS, float), 2, axis=0)[:, None], 3, axis=1)
    assert_allclose(m.normals, expected, **TOL)


TWO_TRIS = [0, 1, 2, -1, 0, 2, 3, -1]   # the quad as two explicit triangles
RGB = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], float)


def test_colors_per_face():
    # no colorIndex: colour f for face f; Color gives alpha 1
    m = indexed_face_set(QUAD, TWO_TRIS, colors=RGB, color_per_vertex=False)
    assert m.colors.shape == (2, 3, 4)
    assert_allclose(m.colors, [[[1, 0, 0, 1]] * 3, [[0, 1, 0, 1]] * 3], **TOL)
    m = indexed_face_set(QUAD, TWO_TRIS, colors=RGB, color_per_vertex=False, color_index=[3, 2])
    assert_allclose(m.colors, [[[1, 1, 0, 1]] * 3, [[0, 0, 1, 1]] * 3], **TOL)
    # both triangles of a quad face get the face's colour; skipped short faces keep numbers
    m = indexed_face_set(QUAD, [0, 1, -1, 0, 1, 2, 3], colors=RGB, color_per_vertex=False)
    assert_allclose(m.colors, [[[0, 1, 0, 1]] * 3] * 2, **TOL)


def test_colors_per_vertex():
    rgba = np.column_stack([RGB, [0.1, 0.2, 0.3, 0.4]])
    # no colorIndex: colour of the coordinate index; ColorRGBA alpha kept
    m = indexed_face_set(QUAD, TWO_TRIS, colors=rgba)
    assert_allclose(m.colors, rgba[[[0, 1, 2], [0, 2, 3]]], **TOL)
    # colorIndex mirroring coordIndex
    m = indexed_face_set(QUAD, TWO_TRIS, colors=RGB, color_index=[3, 3, 3, -1, 0, 1, 2, -1])
    assert_allclose(m.colors[0], [[1, 1, 0, 1]] * 3, **TOL)
    assert_allclose(m.colors[1], [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]], **TOL)
    # ccw FALSE reverses corner order: attributes follow their corners
    m = indexed_face_set(QUAD, TWO_TRIS, colors=RGB, ccw=False)
    assert_array_equal(m.triangles, [[0, 2, 1], [0, 3, 2]])
    assert_allclose(m.colors[..., :3], RGB[m.triangles], **TOL)


def test_texcoords_follow_tex_coord_index():
    tc = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    m = indexed_face_set(QUAD, TWO_TRIS, texcoords=tc)
    assert_allclose(m.texcoords, tc[[[0, 1, 2], [0, 2, 3]]], **TOL)
    m = indexed_face_set(QUAD, TWO_TRIS, texcoords=tc, tex_coord_index=[3, 2, 1, -1, 0, 0, 0])
    assert_allclose(m.texcoords[0], tc[[3, 2, 1]], **TOL)
    assert_allclose(m.texcoords[1], tc[[0, 0, 0]], **TOL)


def test_bbox_texcoords():
    # box 4 x 2 x 1: S = x / 4, T = y / 4 (second longest / longest = 0.5 at the top)
    pts = np.array([[0, 0, 0], [4, 2, 1], [1, 1, 0.5]], float)
    assert_allclose(bbox_texcoords(pts), [[0, 0], [1, 0.5], [0.25, 0.25]], **TOL)
    # longest Y (3), then Z (2): S = y / 3, T = z / 3
    pts = np.array([[0, 0, 0], [1, 3, 2], [0.5, 1.5, 1]], float)
    assert_allclose(bbox_texcoords(pts), [[0, 0], [1, 2 / 3], [0.5, 1 / 3]], **TOL)
    # tie 2 x 2 x 2: X before Y before Z
    pts = np.array([[-1, -1, -1], [1, 1, 1], [1, -1, 0]], float)
    assert_allclose(bbox_texcoords(pts), [[0, 0], [1, 1], [1, 0]], **TOL)
    # tie Y = Z longest: Y is S, Z is T
    pts = np.array([[0, 0, 0], [1, 2, 2], [0, 1, 0]], float)
    assert_allclose(bbox_texcoords(pts), [[0, 0], [1, 1], [0.5, 0]], **TOL)
    assert bbox_texcoords(np.zeros((0, 3))).shape == (0, 2)
    assert_allclose(bbox_texcoords(np.ones((2, 3))), np.zeros((2, 2)), **TOL)


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize("kwargs, field, words", [
    (dict(coord_index=[0, 1, 4]), "coordIndex", ["4", "4 points"]),
    (dict(coord_index=[0, 1, -2, 3]), "coordIndex", ["-2", "negative"]),
    (dict(colors=RGB[:3], color_index=[0, 1, 7, -1, 0, 1, 2, -1]), "colorIndex", ["7", "3 colours"]),
    (dict(colors=RGB[:3]), "color", ["3 colours", "3"]),      # coordIndex 3 used as colour index
    (dict(colors=RGB[:1], color_per_vertex=False), "color", ["2 faces", "1 colour"]),
    (dict(colors=RGB, color_per_vertex=False, color_index=[0]), "colorIndex", ["2 faces"]),
    (dict(colors=RGB, color_per_vertex=False, color_index=[0, 4]), "colorIndex", ["4", "face 1"]),
    (dict(colors=RGB, color_index=[0, 1, 2, 0, 2, 3, -1]), "colorIndex", ["mirror"]),
    (dict(normals=RGB, normal_index=[0, 1, 2, -1, 0, 2, 9, -1]), "normalIndex", ["9", "4 normals"]),
    (dict(normals=RGB[:1], normal_per_vertex=False), "normal", ["2 faces", "1 normal"]),
    (dict(texcoords=np.zeros((4, 2)), tex_coord_index=[0, 1, 2, -1, 5, 1, 2]), "texCoordIndex",
     ["5", "4 texture coordinates"]),
    (dict(texcoords=np.zeros((2, 2))), "texCoord", ["2 texture coordinates"]),
])
def test_bad_indices_raise_naming_the_field(kwargs, field, words):
    kwargs.setdefault("coord_index", TWO_TRIS)
    with pytest.raises(GeometryError) as info:
        indexed_face_set(QUAD, **kwargs)
    assert info.value.field == field
    for w in words:
        assert w in info.value.reason


def test_nan_coordinates_raise_with_count():
    pts = QUAD.copy()
    pts[1, 2] = np.nan
    pts[3, 0] = np.inf
    with pytest.raises(GeometryError) as info:
        indexed_face_set(pts, TWO_TRIS)
    assert info.value.field == "coord"
    assert "2 of 4 points" in info.value.reason
    with pytest.raises(GeometryError, match="1 of 3 points"):
        triangle_set(np.array([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]]))


@pytest.mark.parametrize("build, field", [
    (lambda: indexed_triangle_set(QUAD, [0, 1, 4]), "index"),
    (lambda: indexed_triangle_set(QUAD, [0, 1, 2, 0, -1, 3]), "index"),  # no -1 in ITS
    (lambda: indexed_triangle_strip_set(QUAD, [0, 1, 2, -1, 3, 1, 5]), "index"),
    (lambda: indexed_triangle_fan_set(QUAD, [0, 1, 2, -3]), "index"),
    (lambda: triangle_strip_set(QUAD, [2]), "stripCount"),
    (lambda: triangle_strip_set(QUAD, [3, 3]), "stripCount"),            # 6 > 4 points
    (lambda: triangle_fan_set(QUAD, [5]), "fanCount"),
    (lambda: triangle_fan_set(QUAD, [4, 1]), "fanCount"),
    (lambda: triangle_set(QUAD[:3], colors=RGB[:2]), "color"),
    (lambda: triangle_strip_set(QUAD, [4], colors=RGB[:1], color_per_vertex=False), "color"),
    (lambda: indexed_triangle_set(QUAD, [0, 1, 3], normals=RGB[:3]), "normal"),
])
def test_triangle_set_errors(build, field):
    with pytest.raises(GeometryError) as info:
        build()
    assert info.value.field == field


# ---------------------------------------------------------------- degenerate input


@pytest.mark.parametrize("crease", [0.0, 0.5, 4.0])
@pytest.mark.parametrize("convex", [True, False])
def test_zero_area_and_repeated_points_give_no_nan(crease, convex):
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 0], [5, 5, 5]], float)
    ci = [0, 0, 0, -1,            # one point three times
          0, 1, 2, -1,            # collinear
          0, 4, 1, -1,            # points 0 and 4 coincide
          5, 5, 5, 5, 5, -1,      # all the same, five times
          0, 1, 1, 3, 0, -1,      # repeated vertex and repeated closing vertex
          0, 1, 3]                # a real triangle
    m = indexed_face_set(pts, ci, crease_angle=crease, convex=convex)
    assert_unit_normals(m)
    # only the two real triangles survive: (0,1,3) from the 5-gon and the last face
    assert m.n_triangles == 2
    assert_allclose(tri_area(m), [0.5, 0.5], **TOL)
    assert_allclose(m.normals, np.broadcast_to([0, 0, 1.0], (2, 3, 3)), **TOL)


def test_all_degenerate_gives_empty_mesh():
    pts = np.zeros((3, 3))
    m = indexed_face_set(pts, [0, 1, 2], crease_angle=1.0,
                         colors=np.ones((3, 3)), texcoords=np.zeros((3, 2)))
    assert m.n_triangles == 0
    assert m.normals.shape == (0, 3, 3)
    assert m.colors.shape == (0, 3, 4) and m.texcoords.shape == (0, 3, 2)
    assert indexed_face_set(np.zeros((0, 3)), []).n_triangles == 0


def test_degenerate_triangle_sets_give_no_nan():
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    # strip 0,1,2 is collinear; the stitch 1,1 repeats a point
    m = indexed_triangle_strip_set(pts, [0, 1, 2, 3, -1, 1, 1, 3, 4])
    assert_unit_normals(m)
    assert np.all(tri_area(m) > 0)
    m = triangle_set(np.zeros((6, 3)))
    assert m.n_triangles == 0


# ---------------------------------------------------------------- triangle sets


# zigzag for strips: triangle 0 (0,1,2) = (1,0,0) x (0,1,0) -> +z by hand
ZIGZAG = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0]], float)


def test_strip_of_five_points_alternates_order():
    m = triangle_strip_set(ZIGZAG, [5], normal_per_vertex=False)
    # k = 0: (0,1,2); k = 1 (odd): (v2, v1, v3); k = 2: (2,3,4)
    assert_array_equal(m.triangles, [[0, 1, 2], [2, 1, 3], [2, 3, 4]])
    assert_allclose(m.normals, np.broadcast_to([0, 0, 1.0], (3, 3, 3)), **TOL)
    assert_front_facing(m)
    m = indexed_triangle_strip_set(ZIGZAG, [0, 1, 2, 3, -1, 2, 3, 4, -1])
    assert_array_equal(m.triangles, [[0, 1, 2], [2, 1, 3], [2, 3, 4]])
    m = indexed_triangle_strip_set(ZIGZAG, [4, 3, 2, 1, 0], ccw=False)
    # strip 4,3,2,1,0 gives (4,3,2), (2,3,1), (2,1,0), reversed for ccw FALSE
    assert_array_equal(m.triangles, [[4, 2, 3], [2, 1, 3], [2, 0, 1]])
    assert_allclose(m.normals, np.broadcast_to([0, 0, 1.0], (3, 3, 3)), **TOL)


def test_two_strips_and_short_indexed_strips():
    pts = np.vstack([ZIGZAG, ZIGZAG + [0, 0, 1]])
    m = triangle_strip_set(pts, [3, 5])   # points 0-2, then 3-7 (8, 9 unused)
    assert_array_equal(m.triangles, [[0, 1, 2], [3, 4, 5], [5, 4, 6], [5, 6, 7]])
    m = indexed_triangle_strip_set(pts, [0, 1, -1, 2, 3, 4, -1, 9])   # 2- and 1-long strips skipped
    assert_array_equal(m.triangles, [[2, 3, 4]])


def test_fans():
    # square fan around point 0: (0,1,2), (0,2,3), (0,3,4)
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [-1, 1, 0]], float)
    m = triangle_fan_set(pts, [5])
    assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [0, 3, 4]])
    assert_allclose(m.normals, np.broadcast_to([0, 0, 1.0], (3, 3, 3)), **TOL)
    m = triangle_fan_set(pts, [3])
    assert_array_equal(m.triangles, [[0, 1, 2]])
    # second fan: (4,3,2) is collinear (all at y = 1) and dropped, (4,2,1) stays
    m = indexed_triangle_fan_set(pts, [0, 1, 2, 3, -1, 4, 3, 2, 1])
    assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3], [4, 2, 1]])


def test_triangle_set_and_indexed_triangle_set():
    pts = np.vstack([QUAD[:3], QUAD[[0, 2, 3]], [[9, 9, 9]]])   # 7 points: 2 triangles + 1 extra
    m = triangle_set(pts)
    assert_array_equal(m.triangles, [[0, 1, 2], [3, 4, 5]])
    assert_allclose(m.normals, np.broadcast_to([0, -1 / S2, 1 / S2], (2, 3, 3)), **TOL)
    m = indexed_triangle_set(QUAD, [0, 1, 2, 0, 2, 3, 1])   # trailing 1 ignored
    assert_array_equal(m.triangles, [[0, 1, 2], [0, 2, 3]])


# Roof: ridge 0-1 along x, slopes with normals (0,-1,1)/sqrt2 and (0,1,1)/sqrt2
# (by hand: (0,-1,-1) x (1,0,0) = (0,-1,1); (1,0,0) x (0,1,-1) = (0,1,1)).
# The corner angles at each ridge vertex are equal in both triangles (90 deg
# at 0, acos(1/sqrt3) at 1), so the averaged ridge normal is (0,0,1).
ROOF = np.array([[0, 0, 0], [1, 0, 0], [0, -1, -1], [0, 1, -1]], float)
ROOF_INDEX = [0, 2, 1, 0, 1, 3]


def test_indexed_triangle_set_vertex_normals_average_shared_vertices():
    m = indexed_triangle_set(ROOF, ROOF_INDEX)
    a, b = [0, -1 / S2, 1 / S2], [0, 1 / S2, 1 / S2]
    assert_allclose(m.normals, [[[0, 0, 1], a, [0, 0, 1]], [[0, 0, 1], [0, 0, 1], b]], **TOL)
    m = indexed_triangle_set(ROOF, ROOF_INDEX, normal_per_vertex=False)
    assert_allclose(m.normals, [[a] * 3, [b] * 3], **TOL)
    m = indexed_triangle_set(ROOF, ROOF_INDEX, ccw=False)
    assert_array_equal(m.triangles, [[0, 1, 2], [0, 3, 1]])
    assert_allclose(m.normals[0], -np.array([[0, 0, 1], [0, 0, 1], a]), **TOL)
    # a TriangleSet never shares indices, so its vertex normals are flat
    m = triangle_set(ROOF[ROOF_INDEX])
    assert_allclose(m.normals, [[a] * 3, [b] * 3], **TOL)


def test_triangle_set_attributes():
    rgb = np.arange(12, dtype=float).reshape(4, 3) / 12
    m = indexed_triangle_set(ROOF, ROOF_INDEX, colors=rgb, texcoords=rgb[:, :2])
    assert_allclose(m.colors[..., :3], rgb[[[0, 2, 1], [0, 1, 3]]], **TOL)
    assert_allclose(m.colors[..., 3], 1.0, **TOL)
    assert_allclose(m.texcoords, rgb[[[0, 2, 1], [0, 1, 3]]][..., :2], **TOL)
    # per face: one colour per triangle, in order
    m = indexed_triangle_set(ROOF, ROOF_INDEX, colors=rgb, color_per_vertex=False)
    assert_allclose(m.colors[..., :3], np.repeat(rgb[:2, None], 3, axis=1), **TOL)
    # per face on a strip counts the dropped degenerate triangle
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0]], float)
    m = triangle_strip_set(pts, [4], colors=rgb[:2], color_per_vertex=False)
    assert m.n_triangles == 1   # (0,1,2) is collinear
    assert_allclose(m.colors[0, :, :3], np.repeat(rgb[1:2], 3, axis=0), **TOL)
    # given normals per vertex are indexed like the points, per face like triangles
    nrm = np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 0, 5.0]])
    m = indexed_triangle_set(ROOF, ROOF_INDEX, normals=nrm)
    assert_allclose(m.normals[1], [[0, 0, 1], [0, 1, 0], [0, 0, 1]], **TOL)
    m = indexed_triangle_set(ROOF, ROOF_INDEX, normals=nrm, normal_per_vertex=False)
    assert_allclose(m.normals[1], [[0, 1, 0]] * 3, **TOL)


# ---------------------------------------------------------------- properties


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.4, 1.2, 4.0]), st.booleans(),
       st.booleans())
def test_random_meshes_give_unit_front_facing_normals(seed, crease, ccw, convex):
    # random polygons over a small, repetitive point set (many shared and
    # coincident points): normals are always finite unit vectors, and flat
    # shading points to the side the triangle is ccw from
    rng = np.random.default_rng(seed)
    pts = rng.integers(-2, 3, size=(12, 3)).astype(float)
    sizes = rng.integers(1, 7, size=rng.integers(1, 8))
    ci = np.concatenate([np.append(rng.integers(0, 12, s), -1) for s in sizes])
    m = indexed_face_set(pts, ci, crease_angle=crease, ccw=ccw, convex=convex)
    assert_unit_normals(m)
    assert np.all(tri_area(m) > 0)
    if m.n_triangles:
        flat = indexed_face_set(pts, ci, ccw=ccw, convex=convex)
        assert_unit_normals(flat)
        triangles_of_faces = np.all(sizes == 3)
        if triangles_of_faces:
            assert_front_facing(flat)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 40).flatmap(
    lambda n: st.tuples(st.just(n), st.lists(st.tuples(st.integers(0, n - 1),
                                                       st.integers(0, n - 1)), max_size=60))))
def test_components_label_each_node_with_its_components_smallest_node(graph):
    # Reference by hand-rolled flood fill: the label of a node is the smallest node
    # reachable from it (crease smoothing numbers its corner groups by it).
    from x3dtrace.geometry.meshes import _components

    n, links = graph
    neighbours = [set() for _ in range(n)]
    for a, b in links:
        neighbours[a].add(b)
        neighbours[b].add(a)
    expected = np.empty(n, np.int64)
    for start in range(n):
        seen, todo = {start}, [start]
        while todo:
            for m in neighbours[todo.pop()] - seen:
                seen.add(m)
                todo.append(m)
        expected[start] = min(seen)
    i = np.array([a for a, _ in links], np.int64)
    j = np.array([b for _, b in links], np.int64)
    assert_array_equal(_components(n, i, j), expected)
