"""Geometry2D (issue 8, X3D 19775-1 clause 14): filled nodes as meshes in z = 0
(areas against closed forms), line and point nodes as LineMesh."""

import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.values import FieldValues
from x3dtrace.geometry import geometry2d as g2
from x3dtrace.geometry import lines
from x3dtrace.model.nodes import REGISTRY

N = g2.DEFAULT_SEGMENTS


def area(mesh):
    p = mesh.positions[mesh.triangles]
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2].sum()


def test_disk_area_is_pi_r_squared():
    """A regular n-gon of circumradius r: n/2·r²·sin(2π/n), within 0.05 % of π r²."""
    mesh = g2.disk2d(0.0, 1.5)
    polygon = N / 2 * 1.5 ** 2 * math.sin(2 * math.pi / N)
    assert area(mesh) == pytest.approx(polygon, rel=1e-12)
    assert area(mesh) == pytest.approx(math.pi * 1.5 ** 2, rel=5e-4)


def test_annulus_area_and_ring_texture():
    mesh = g2.disk2d(0.5, 1.0)
    polygon = N / 2 * (1.0 - 0.25) * math.sin(2 * math.pi / N)
    assert area(mesh) == pytest.approx(polygon, rel=1e-12)
    # s = ½ + x/2r, t = ½ + y/2r on the square around the outer circle.
    p = mesh.positions[mesh.triangles]
    assert_allclose(mesh.texcoords, 0.5 + p[..., :2] / 2.0)


def test_every_2d_face_is_front_towards_plus_z_and_two_sided():
    """Clause 14.2.1: the front is the +z side, whatever the vertex order."""
    clockwise = [(0, 0), (0, 1), (1, 0), (2, 0), (3, 0), (2, 1)]
    for mesh in (g2.disk2d(), g2.arc_close2d(), g2.rectangle2d(),
                 g2.triangle_set2d(clockwise)):
        p = mesh.positions[mesh.triangles]
        assert (np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] > 0).all()
        assert_allclose(mesh.normals.reshape(-1, 3), np.broadcast_to((0, 0, 1),
                                                                     (3 * mesh.n_triangles, 3)))
        assert not mesh.solid
        assert_allclose(mesh.positions[:, 2], 0)


def test_arc_close_pie_and_chord_areas():
    """Quarter circle r = 2: PIE ≈ π r²/4, CHORD ≈ r²(θ − sin θ)/2 (as polygons of the
    arc's chords, exactly)."""
    k = math.ceil(N / 4)                       # segments of a quarter turn
    theta = math.pi / 2
    pie = g2.arc_close2d(2.0, 0.0, theta, "PIE")
    assert area(pie) == pytest.approx(k / 2 * 4 * math.sin(theta / k), rel=1e-12)
    chord = g2.arc_close2d(2.0, 0.0, theta, "CHORD")
    assert area(chord) == pytest.approx(k / 2 * 4 * math.sin(theta / k) - 0.5 * 4 * 1.0,
                                        rel=1e-12)
    assert area(pie) == pytest.approx(math.pi, rel=1e-3)
    assert area(chord) == pytest.approx(4 * (theta - 1) / 2, rel=2e-3)


def test_arc_runs_counter_clockwise_and_equal_angles_make_a_circle():
    assert g2.arc_sweep(1.0, 0.5) == pytest.approx(2 * math.pi - 0.5)
    assert g2.arc_sweep(0.3, 0.3) == pytest.approx(2 * math.pi)
    pts = g2.arc_points(1.0, -math.pi / 2, 0.0, 8)
    assert_allclose(pts[[0, -1]], [(0, -1), (1, 0)], atol=1e-15)


def test_rectangle_area_and_texture():
    mesh = g2.rectangle2d((3, 0.5))
    assert area(mesh) == pytest.approx(1.5)
    p = mesh.positions[mesh.triangles]
    assert_allclose(mesh.texcoords, 0.5 + p[..., :2] / [3, 0.5])


def test_bad_values_raise_naming_the_field():
    with pytest.raises(x3dtrace.X3DError, match="innerRadius"):
        x3dtrace.loads(x3d('<Shape><Disk2D innerRadius="2"/></Shape>')).render(8, 8)
    with pytest.raises(x3dtrace.X3DError, match="closureType"):
        x3dtrace.loads(x3d('<Shape><ArcClose2D closureType="SQUARE"/></Shape>')).render(8, 8)


def test_rendered_disk_covers_pi_r_squared_pixels_from_both_sides():
    """OrthoViewpoint −1…1 on 200 px: a pixel is 0.01 wide, so Disk2D r = 0.8 covers
    π·80² ≈ 20106 pixel centres (within 1 %); solid FALSE: the same from behind."""
    def covered(position, orientation):
        scene = x3dtrace.loads(x3d(
            f'<OrthoViewpoint position="{position}" orientation="{orientation}" '
            'fieldOfView="-1 -1 1 1"/><Shape><Disk2D outerRadius="0.8"/></Shape>'))
        return int((scene.render_result(200, 200).alpha > 0).sum())
    front = covered("0 0 5", "0 0 1 0")
    back = covered("0 0 -5", "0 1 0 3.141592653589793")
    assert front == pytest.approx(math.pi * 80 ** 2, rel=0.01)
    assert back == front


# -- lines and points ---------------------------------------------------------------
def _node(body):
    scene = x3dtrace.loads(x3d(f"<Shape>{body}</Shape>"))
    return scene.graph.roots[0]["geometry"]


@pytest.fixture
def quiet_lines():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def test_circle_and_arc_line_meshes(quiet_lines):
    circle = lines.line_mesh(_node('<Circle2D radius="2"/>'), FieldValues())
    assert circle.n_segments == N
    assert_allclose(np.linalg.norm(circle.segments[..., :2], axis=-1), 2.0)
    assert_allclose(circle.segments[-1, 1], circle.segments[0, 0])      # closed
    arc = lines.line_mesh(_node('<Arc2D radius="1" startAngle="0" endAngle="1.5707963"/>'),
                          FieldValues())
    assert arc.n_segments == N // 4
    assert_allclose(arc.segments[0, 0], (1, 0, 0))
    ring = lines.line_mesh(_node('<Disk2D innerRadius="1" outerRadius="1"/>'), FieldValues())
    assert ring.n_segments == N
    assert lines.line_mesh(_node("<Disk2D/>"), FieldValues()) is None


def test_indexed_line_set_segments_and_colours(quiet_lines):
    node = _node('<IndexedLineSet coordIndex="0 1 2 -1 2 3" colorPerVertex="false">'
                 '<Coordinate point="0 0 0 1 0 0 1 1 0 0 1 0"/>'
                 '<Color color="1 0 0 0 0 1"/></IndexedLineSet>')
    mesh = lines.line_mesh(node, FieldValues())
    assert_allclose(mesh.segments, [[(0, 0, 0), (1, 0, 0)], [(1, 0, 0), (1, 1, 0)],
                                    [(1, 1, 0), (0, 1, 0)]])
    assert_allclose(mesh.segment_colors[:, 0, :3], [(1, 0, 0), (1, 0, 0), (0, 0, 1)])


def test_line_set_and_point_set(quiet_lines):
    node = _node('<LineSet vertexCount="3 2"><Coordinate point="0 0 0 1 0 0 2 0 0 5 5 5 6 6 6"/>'
                 '</LineSet>')
    mesh = lines.line_mesh(node, FieldValues())
    assert mesh.n_segments == 3
    assert_allclose(mesh.segments[2], [(5, 5, 5), (6, 6, 6)])
    node = _node('<PointSet><Coordinate point="0 0 0 1 2 3"/><Color color="1 1 0 0 1 1"/>'
                 '</PointSet>')
    mesh = lines.line_mesh(node, FieldValues())
    assert_allclose(mesh.points, [(0, 0, 0), (1, 2, 3)])
    assert_allclose(mesh.point_colors, [(1, 1, 0, 1), (0, 1, 1, 1)])
    pts = lines.line_mesh(_node('<Polypoint2D point="1 2 3 4"/>'), FieldValues())
    assert_allclose(pts.points, [(1, 2, 0), (3, 4, 0)])


def test_line_nodes_make_no_triangles_and_say_so_until_the_overlay_draws_them():
    from x3dtrace.model.nodes import LINES_DRAWN
    for name in ("IndexedLineSet", "LineSet", "PointSet", "Arc2D", "Circle2D", "Polyline2D",
                 "Polypoint2D"):
        assert "lines" in REGISTRY[name].roles
        assert REGISTRY[name].supported is LINES_DRAWN
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = x3dtrace.loads(x3d('<Shape><Circle2D/></Shape>'))
        assert scene.render_result(8, 8).frame.mesh.n_triangles == 0
    if not LINES_DRAWN:
        assert any("Circle2D is not rendered yet" in str(w.message) for w in caught)
