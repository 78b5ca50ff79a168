"""A NaN that reaches a pixel is a bug upstream, and the error says where to look (issue #17,
"unclear errors": it named no node or line): the geometry most of the bad pixels show, with
its file and line; the scene file when only the background is bad."""

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.render import _non_finite


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.x3d"
    path.write_text(x3d('<Viewpoint position="0 0 6"/>\n<Transform translation="-1 0 0">'
                        '<Shape>\n<Box DEF="left"/></Shape></Transform>'
                        '<Transform translation="1 0 0"><Shape>\n<Sphere DEF="right"/>'
                        '</Shape></Transform>'))
    return x3dtrace.load(path)


def test_the_error_names_the_shape_the_bad_pixels_show(scene, tmp_path):
    result = scene.render_result(32, 16)
    color, tri = result.color.reshape(-1, 3).copy(), result.tri.ravel()
    shapes = np.full(tri.shape, -1)
    shapes[tri >= 0] = result.frame.mesh.tri_shape[tri[tri >= 0]]
    on_sphere = np.flatnonzero(shapes == 1)
    color[on_sphere[:5]] = np.nan                        # five on the sphere, one on the box
    color[np.flatnonzero(shapes == 0)[0]] = np.inf
    with pytest.raises(X3DError) as info:
        _non_finite(color, tri, result.frame, scene.graph)
    assert str(info.value) == (f"{tmp_path / 'scene.x3d'}:4: Sphere 'right': internal error: "
                               "6 pixel(s) came out NaN or infinite, 5 of them on this shape "
                               "(please report this scene)")


def test_bad_background_pixels_name_the_scene_file(scene, tmp_path):
    result = scene.render_result(32, 16)
    color, tri = result.color.reshape(-1, 3).copy(), result.tri.ravel()
    color[np.flatnonzero(tri < 0)[:3]] = np.nan
    with pytest.raises(X3DError, match=r"^.*scene\.x3d: internal error: 3 pixel\(s\) of the "
                                       r"background came out NaN or infinite"):
        _non_finite(color, tri, result.frame, scene.graph)
