"""Extrusion (issue 8): the standard's spine-aligned cross-section planes (SCP,
X3D 19775-1 13.3.5), caps, creaseAngle and texture coordinates.

Reference values are worked out by hand from the clause's formulas (noted at
each test) or are closed-form solids (a box, a polygonal torus, a prism)."""

import math
import warnings

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.geometry.extrusion import extrusion, extrusion_points, spine_frames

SQUARE = [(1, 1), (1, -1), (-1, -1), (-1, 1), (1, 1)]     # the default crossSection


def solid(mesh):
    return trimesh.Trimesh(mesh.positions, mesh.triangles, process=True)


def test_square_along_straight_spine_is_the_box():
    """crossSection ±1 along spine (0,−1,0)→(0,1,0) is Box size 2 2 2: volume 8, area 24."""
    mesh = extrusion(SQUARE, [(0, -1, 0), (0, 1, 0)])
    t = solid(mesh)
    assert t.is_watertight
    assert_allclose([t.volume, t.area], [8.0, 24.0], rtol=1e-12)
    assert_allclose(t.bounds, [[-1, -1, -1], [1, 1, 1]], atol=1e-12)


def test_default_extrusion_is_a_2x1x2_box_from_y0():
    """All defaults (crossSection above, spine (0,0,0)→(0,1,0)): 2 × 1 × 2, y ∈ [0, 1]."""
    scene = x3dtrace.loads(x3d("<Shape><Extrusion/></Shape>"))
    result = scene.render_result(8, 8)
    mesh = result.frame.mesh
    assert_allclose(mesh.positions.min(axis=0), [-1, 0, -1])
    assert_allclose(mesh.positions.max(axis=0), [1, 1, 1])
    assert trimesh.Trimesh(mesh.positions, mesh.triangles).volume == pytest.approx(4.0)


def _scene(geometry):
    return x3d('<Viewpoint position="3 2.5 4" orientation="-0.6 0.75 0.2 0.75"/>'
               '<DirectionalLight direction="-0.3 -0.5 -1"/><Shape><Appearance>'
               '<Material diffuseColor="0.8 0.5 0.3" specularColor="0.5 0.5 0.5"/>'
               f"</Appearance>{geometry}</Shape>")


def test_rendered_extrusion_equals_the_rendered_box():
    """Same faces, same flat normals: the 8-bit images agree within 1 level everywhere."""
    box = x3dtrace.to_8bit(x3dtrace.loads(_scene("<Box/>")).render(96, 72)).astype(int)
    ext = x3dtrace.to_8bit(x3dtrace.loads(
        _scene('<Extrusion spine="0 -1 0 0 1 0"/>')).render(96, 72)).astype(int)
    assert (box.sum(axis=-1) > 0).sum() > 1000                  # the box fills the view
    assert np.abs(box - ext).max() <= 1


def test_scp_of_a_bent_spine_by_hand():
    """Spine (0,0,0) (0,1,0) (1,1,0).  Middle: Y ∥ p2 − p0 = (1,1,0),
    Z = (p2 − p1) × (p0 − p1) = (1,0,0) × (0,−1,0) = (0,0,−1), X = Y × Z.
    Ends: Y along their segment, Z of the neighbour."""
    frames = spine_frames([(0, 0, 0), (0, 1, 0), (1, 1, 0)])
    r = 1 / math.sqrt(2)
    expected_x = [(-1, 0, 0), (-r, r, 0), (0, 1, 0)]
    expected_y = [(0, 1, 0), (r, r, 0), (1, 0, 0)]
    for i in range(3):
        assert_allclose(frames[i][:, 0], expected_x[i], atol=1e-12)
        assert_allclose(frames[i][:, 1], expected_y[i], atol=1e-12)
        assert_allclose(frames[i][:, 2], (0, 0, -1), atol=1e-12)


def test_collinear_spine_rotates_plus_y_onto_the_spine():
    """Collinear spine along +X: the SCP is the rotation +Y → +X (−90° about Z), so
    X → (0,−1,0), Z stays (0,0,1); cross-section point (x, z) = (1, 0) lands at −Y."""
    frames = spine_frames([(0, 0, 0), (1, 0, 0), (3, 0, 0)])
    assert_allclose(frames, np.broadcast_to([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], (3, 3, 3)),
                    atol=1e-12)
    points = extrusion_points([(1, 0), (0, 1)], [(0, 0, 0), (2, 0, 0)])
    assert_allclose(points[1], [(2, -1, 0), (2, 0, 1)], atol=1e-12)


def test_z_flips_to_follow_the_previous_z():
    """An S-shaped planar spine: the raw Z of the second bend points the other way;
    clause 13.3.5.2 flips it, so every SCP has the same Z."""
    frames = spine_frames([(0, 0, 0), (0, 1, 0), (1, 2, 0), (1, 3, 0), (0, 4, 0)])
    assert_allclose(frames[:, :, 2], np.broadcast_to((0, 0, -1), (5, 3)), atol=1e-12)


def test_scale_and_orientation_per_spine_point():
    """Scale (2, 0.5) then orientation 90° about the SCP's Y, then the SCP (identity
    for a spine along +Y): (x, z) = (1, 0) → (2, 0, 0) → rotated to (0, 0, −2)."""
    points = extrusion_points([(1, 0)], [(0, 0, 0), (0, 1, 0)], scale=[(1, 1), (2, 0.5)],
                              orientation=[(0, 1, 0, 0), (0, 1, 0, math.pi / 2)])
    assert_allclose(points[:, 0], [(1, 0, 0), (0, 1, -2)], atol=1e-12)


def test_closed_spine_torus_volume_and_seam():
    """A square 1 × 1 section around a closed 16-gon spine of radius 2: each SCP lies
    in a radial plane, so the solid is the prism over the polygonal annulus
    r ∈ [1.5, 2.5]: V = n/2·(2.5² − 1.5²)·sin(2π/n)·1; watertight (shared seam)."""
    n = 16
    a = np.linspace(0, 2 * np.pi, n + 1)
    spine = np.stack([2 * np.cos(a), 0 * a, 2 * np.sin(a)], axis=1)
    spine[-1] = spine[0]
    half = [(0.5, 0.5), (0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)]
    mesh = extrusion(half, spine, begin_cap=False, end_cap=False)
    frames = spine_frames(spine)
    assert_allclose(frames[0], frames[-1])
    t = solid(mesh)
    assert t.is_watertight
    expected = n / 2 * (2.5 ** 2 - 1.5 ** 2) * math.sin(2 * math.pi / n)
    assert abs(t.volume) == pytest.approx(expected, rel=1e-12)


def test_concave_cap_is_ear_clipped_when_convex_false():
    """An L-shaped section (area 3) extruded by 2: volume exactly 6 with convex FALSE."""
    ell = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2), (0, 0)]
    # The L listed counter-clockwise in (x, z) is clockwise seen from +Y: ccw FALSE.
    mesh = extrusion(ell, [(0, 0, 0), (0, 2, 0)], convex=False, ccw=False)
    t = solid(mesh)
    assert t.is_watertight
    assert t.volume == pytest.approx(6.0, rel=1e-12)


def test_body_texture_coordinates_follow_length():
    """u along the crossSection by accumulated length (points at 0, 1, 3 → 0, ⅓, 1),
    v along the spine the same way; caps (x − x_min)/d with d the larger extent."""
    cs = [(0, 0), (1, 0), (3, 0)]
    mesh = extrusion(cs, [(0, 0, 0), (0, 1, 0), (0, 4, 0)], begin_cap=False, end_cap=False)
    uv = mesh.texcoords.reshape(-1, 2)
    assert sorted(set(np.round(uv[:, 0], 12))) == pytest.approx([0, 1 / 3, 1])
    assert sorted(set(np.round(uv[:, 1], 12))) == pytest.approx([0, 0.25, 1])
    cap = extrusion([(0, 0), (4, 0), (4, 2), (0, 2), (0, 0)], [(0, 0, 0), (0, 1, 0)])
    up = cap.normals[:, 0, 1] > 0.99                                # the end cap
    corners = cap.texcoords[up].reshape(-1, 2)
    assert_allclose(sorted(set(map(tuple, np.round(corners, 12)))),
                    [(0, 0), (0, 0.5), (1, 0), (1, 0.5)])


def test_crease_angle_smooths_a_round_tube():
    """A 32-gon section with creaseAngle 1 (> 2π/32): body normals at a vertex are the
    average of its two faces, i.e. radial and horizontal."""
    a = np.linspace(0, 2 * np.pi, 33)
    cs = np.stack([np.cos(a), np.sin(a)], axis=1)
    cs[-1] = cs[0]
    mesh = extrusion(cs, [(0, 0, 0), (0, 2, 0)], crease_angle=1.0, begin_cap=False,
                     end_cap=False, ccw=False)
    p = mesh.positions[mesh.triangles]
    radial = p * [1, 0, 1]
    radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
    assert_allclose(mesh.normals, radial, atol=1e-12)


def test_ccw_false_turns_the_box_inside_out():
    mesh = extrusion(SQUARE, [(0, -1, 0), (0, 1, 0)], ccw=False)
    assert solid(mesh).volume == pytest.approx(-8.0)


def test_animated_spine_follows_set_spine():
    """set_spine is the inputOnly alias of spine: a ROUTE into it validates."""
    scene = x3dtrace.loads(x3d(
        '<Shape><Extrusion DEF="E"/></Shape>'
        '<TimeSensor DEF="T" loop="true"/>'
        '<CoordinateInterpolator DEF="C" key="0 1" keyValue="0 0 0 0 1 0 0 0 0 0 3 0"/>'
        '<ROUTE fromNode="T" fromField="fraction_changed" toNode="C" toField="set_fraction"/>'
        '<ROUTE fromNode="C" fromField="value_changed" toNode="E" toField="set_spine"/>'))
    top = scene.render_result(8, 8, time=0.5).frame.mesh.positions[:, 1].max()
    assert top == pytest.approx(2.0)


def test_too_few_points_give_an_empty_shape():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = x3dtrace.loads(x3d('<Shape><Extrusion spine="0 0 0"/></Shape>'))
        assert scene.render_result(8, 8).frame.mesh.n_triangles == 0
