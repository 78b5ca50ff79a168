"""The compiled texture lookups give the readable numpy versions' values (to 1e-12):
x3dtrace.textures.kernels against Texture.sample and materials.footprint."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from x3dtrace.textures.texture import Texture


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("repeat", [(True, True), (False, True), (False, False)])
@pytest.mark.parametrize("shape", [(16, 16), (5, 12), (1, 7)])
def test_trilinear_kernel_equals_the_numpy_filter(channels, repeat, shape):
    rng = np.random.default_rng(sum(shape) * channels)
    texture = Texture.from_array(rng.uniform(size=(*shape, channels)), *repeat)
    st = rng.uniform(-1.5, 2.5, size=(400, 2))
    footprint = 10 ** rng.uniform(-4, 1, size=400)          # magnified … beyond the top level
    for fp in (footprint, None):
        assert_allclose(texture.sample(st, fp, compiled=True), texture.sample(st, fp),
                        rtol=1e-12, atol=1e-12)


def test_footprint_kernel_and_textured_render_equal_the_numpy_path():
    # A textured, receding quad: footprints vary across the image.
    text = ("<X3D><Scene><Viewpoint position='0 1 3' orientation='1 0 0 -0.4'/>"
            "<Shape><Appearance><PixelTexture image='4 4 3 " +
            " ".join(hex(v) for v in np.random.default_rng(1).integers(0, 1 << 24, 16)) +
            "'/></Appearance><IndexedFaceSet coordIndex='0 1 2 3 -1'>"
            "<Coordinate point='-2 0 2 2 0 2 2 0 -20 -2 0 -20'/>"
            "<TextureCoordinate point='0 0 4 0 4 40 0 40'/></IndexedFaceSet></Shape>"
            "</Scene></X3D>")
    scene = x3dtrace.loads(text)
    compiled = scene.render(96, 64)
    reference = scene.render(96, 64, kernel="numpy")
    assert_allclose(compiled, reference, rtol=0, atol=1e-6)    # float32 image
    assert np.ptp(compiled) > 0.1


def test_footprint_kernel_equals_the_numpy_footprint():
    from x3dtrace.shading.integrator import differentials
    from x3dtrace.shading.surface import footprint
    scene = x3dtrace.loads(
        "<X3D><Scene><Viewpoint position='0.3 1 3'/><Shape><Appearance>"
        "<PixelTexture image='1 1 1 0xFF'/></Appearance><Sphere/></Shape></Scene></X3D>")
    frame = scene.render_result(64, 48).frame
    rng = np.random.default_rng(7)
    tri = rng.integers(0, frame.mesh.n_triangles, 500)
    w = rng.dirichlet([1, 1, 1], 500)
    points = np.einsum("mk,mki->mi", w, frame.mesh.positions[frame.mesh.triangles[tri]])
    origins = np.broadcast_to(frame.camera.position, points.shape)
    directions = points - origins
    diff = differentials(frame, 64, 48, 1)
    assert_allclose(footprint(frame, tri, points, origins, directions, diff, compiled=True),
                    footprint(frame, tri, points, origins, directions, diff),
                    rtol=1e-12, atol=1e-15)
