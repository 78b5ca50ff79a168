"""QuadSet and IndexedQuadSet (issue 8, X3D 19775-1 CADGeometry 32.4.3/32.4.4):
quads split into two triangles with the triangle sets' colour, normal and
texture-coordinate rules."""

import math

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.geometry.elevation import indexed_quad_set, quad_set

CUBE = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
# Six outward faces (counter-clockwise seen from outside) of the unit cube.
FACES = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]


def test_indexed_quad_cube_is_the_unit_cube():
    mesh = indexed_quad_set(CUBE, np.ravel(FACES))
    assert mesh.n_triangles == 12
    t = trimesh.Trimesh(mesh.positions, mesh.triangles, process=True)
    assert t.is_watertight
    assert t.volume == pytest.approx(1.0)


def test_normals_per_vertex_average_the_quads_sharing_the_index():
    """normalPerVertex TRUE without Normal: a cube corner averages its three faces,
    (±1, ±1, ±1)/√3; FALSE: the quads' own axis-aligned normals."""
    smooth = indexed_quad_set(CUBE, np.ravel(FACES))
    corners = smooth.positions[smooth.triangles] - 0.5
    assert_allclose(smooth.normals, np.sign(corners) / math.sqrt(3), atol=1e-12)
    flat = indexed_quad_set(CUBE, np.ravel(FACES), normal_per_vertex=False)
    assert_allclose(np.abs(flat.normals).sum(axis=-1), 1.0)


def test_per_face_colours_are_per_quad():
    """colorPerVertex FALSE: both triangles of quad q take colour q."""
    points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
              (2, 0, 0), (3, 0, 0), (3, 1, 0), (2, 1, 0)]
    mesh = quad_set(points, colors=[(1, 0, 0), (0, 0, 1)], color_per_vertex=False)
    assert mesh.n_triangles == 4
    left = mesh.positions[mesh.triangles][:, :, 0].mean(axis=1) < 1.5
    assert_allclose(mesh.colors[left][..., :3], np.broadcast_to((1, 0, 0), (2, 3, 3)))
    assert_allclose(mesh.colors[~left][..., :3], np.broadcast_to((0, 0, 1), (2, 3, 3)))


def test_partial_last_group_is_ignored():
    """Seven points: one quad (two triangles); the last three make nothing."""
    points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (3, 0, 0), (3, 1, 0)]
    assert quad_set(points).n_triangles == 2


def _scene(geometry):
    return x3d('<Viewpoint position="2.5 2 3.5" orientation="-0.6 0.75 0.2 0.75"/>'
               '<Shape><Appearance><Material diffuseColor="0.3 0.7 0.5"/></Appearance>'
               f"{geometry}</Shape>")


def test_rendered_quad_cube_equals_the_box():
    """Flat normals (normalPerVertex FALSE): pixel for pixel the Box of size 1, within 1."""
    coords = " ".join(f"{x - 0.5:g} {y - 0.5:g} {z - 0.5:g}" for x, y, z in CUBE)
    index = " ".join(str(i) for face in FACES for i in face)
    quads = x3dtrace.loads(_scene(f'<IndexedQuadSet index="{index}" normalPerVertex="false">'
                                  f'<Coordinate point="{coords}"/></IndexedQuadSet>'))
    box = x3dtrace.loads(_scene('<Box size="1 1 1"/>'))
    a = x3dtrace.to_8bit(quads.render(96, 72)).astype(int)
    b = x3dtrace.to_8bit(box.render(96, 72)).astype(int)
    assert (b.sum(axis=-1) > 0).sum() > 500
    assert np.abs(a - b).max() <= 1


def test_bad_index_names_the_field():
    with pytest.raises(x3dtrace.X3DError, match=r"IndexedQuadSet\.index"):
        x3dtrace.loads(x3d('<Shape><IndexedQuadSet index="0 1 2 9"><Coordinate '
                           'point="0 0 0 1 0 0 1 1 0 0 1 0"/></IndexedQuadSet></Shape>')
                       ).render(8, 8)
