"""ElevationGrid (issue 8, X3D 19775-1 13.3.4): vertex positions, normals, colours
and texture coordinates against values computed by hand from the clause."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.geometry.elevation import elevation_grid, grid_points


def test_vertex_positions_by_hand():
    """Vertex (i, j) at (i·xSpacing, height[i + j·xDimension], j·zSpacing)."""
    pts = grid_points([1, 2, 3, 4, 5, 6], 3, 2, 0.5, 2.0)
    assert_allclose(pts, [(0, 1, 0), (0.5, 2, 0), (1, 3, 0),
                          (0, 4, 2), (0.5, 5, 2), (1, 6, 2)])


def test_flat_grid_faces_up_with_default_texture_coordinates():
    """ccw TRUE: front faces +y; s = i/(xDimension−1), t = j/(zDimension−1)."""
    mesh = elevation_grid(np.zeros(6), 3, 2)
    assert mesh.n_triangles == 4
    assert_allclose(mesh.normals.reshape(-1, 3), np.broadcast_to((0, 1, 0), (12, 3)))
    p = mesh.positions[mesh.triangles]
    geometric = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (geometric[:, 1] > 0).all()
    assert_allclose(mesh.texcoords, p[:, :, [0, 2]] / [2, 1])


def test_plane_normals_are_the_gradient_normal():
    """h = 0.5x + 0.25z: every face and vertex normal is (−0.5, 1, −0.25)/|…|."""
    pts = grid_points(np.zeros(12), 4, 3)
    height = 0.5 * pts[:, 0] + 0.25 * pts[:, 2]
    expected = np.array([-0.5, 1, -0.25]) / math.sqrt(0.25 + 1 + 0.0625)
    for crease in (0.0, 3.0):
        mesh = elevation_grid(height, 4, 3, crease_angle=crease)
        assert_allclose(mesh.normals.reshape(-1, 3), np.broadcast_to(expected, (36, 3)),
                        atol=1e-12)


def test_ridge_is_creased_or_smoothed_by_crease_angle():
    """Heights 0 1 0 along x: faces (−1,1,0)/√2 and (1,1,0)/√2 meet at 90°.
    creaseAngle 0 keeps them; creaseAngle 2 (> π/2) gives the ridge vertices
    their average, (0, 1, 0)."""
    height = [0, 1, 0, 0, 1, 0]
    r = 1 / math.sqrt(2)
    sharp = elevation_grid(height, 3, 2, crease_angle=0.0)
    face_x = sharp.normals[:, 0, 0]
    assert sorted(set(np.round(face_x, 12))) == pytest.approx([-r, r])
    smooth = elevation_grid(height, 3, 2, crease_angle=2.0)
    ridge = np.isclose(smooth.positions[smooth.triangles][..., 0], 1.0)
    assert_allclose(smooth.normals[ridge], np.broadcast_to((0, 1, 0), (ridge.sum(), 3)),
                    atol=1e-12)
    edge = ~ridge
    assert_allclose(np.abs(smooth.normals[edge][:, 0]), r, atol=1e-12)


def test_colours_per_face_and_per_vertex():
    """colorPerVertex FALSE: quad (i, j) takes colour i + j·(xDimension − 1)."""
    colors = np.array([[1, 0, 0], [0, 1, 0]])
    mesh = elevation_grid(np.zeros(6), 3, 2, colors=colors, color_per_vertex=False)
    centre_x = mesh.positions[mesh.triangles][:, :, 0].mean(axis=1)
    assert_allclose(mesh.colors[centre_x < 1][:, :, :3], np.broadcast_to((1, 0, 0), (2, 3, 3)))
    assert_allclose(mesh.colors[centre_x > 1][:, :, :3], np.broadcast_to((0, 1, 0), (2, 3, 3)))
    vertex_colors = np.eye(3)[[0, 1, 2, 0, 1, 2]]
    mesh = elevation_grid(np.zeros(6), 3, 2, colors=vertex_colors)
    x = mesh.positions[mesh.triangles][..., 0]
    assert_allclose(mesh.colors[..., :3], np.eye(3)[x.astype(int)])


def test_too_few_heights_is_an_error_naming_the_field():
    with pytest.raises(x3dtrace.X3DError, match=r"height.*2 × 2 = 4"):
        x3dtrace.loads(x3d('<Shape><ElevationGrid xDimension="2" zDimension="2" '
                           'height="0 0 0"/></Shape>')).render(8, 8)


def test_rendered_flat_grid_under_the_headlight():
    """Seen from straight above, N·L = 1 under the headlight: I = diffuseColor exactly."""
    scene = x3dtrace.loads(x3d(
        '<Viewpoint position="1 5 1" orientation="1 0 0 -1.5707963267948966"/>'
        '<Shape><Appearance><Material diffuseColor="0.5 0.25 0.125"/></Appearance>'
        '<ElevationGrid xDimension="3" zDimension="3" height="0 0 0 0 0 0 0 0 0"/></Shape>'))
    image = scene.render(33, 33)
    assert_allclose(image[16, 16], [0.5, 0.25, 0.125], atol=1e-6)

