"""MultiTexture, MultiTextureCoordinate and MultiTextureTransform: the first stage is
drawn (ISO/IEC 19775-1 18.4.3–18.4.5); rendering a single-stage multitexture must
give exactly the single texture's image."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.features.test_textures import checker4, quad_scene

RGBY = f'<PixelTexture image="4 4 3 {checker4("0xFF0000", "0x00FF00", "0x0000FF", "0xFFFF00")}"/>'
GREY = '<PixelTexture image="1 1 1 0x80"/>'


def render(appearance, tex_coord_node=None):
    text = quad_scene(appearance)
    if tex_coord_node is not None:
        text = text.replace('<TextureCoordinate point="0 0 1 0 1 1 0 1"/>', tex_coord_node)
    return x3dtrace.loads(text).render(64, 64)


def test_multitexture_draws_its_first_stage():
    plain = render(RGBY)
    multi = render(f"<MultiTexture>{RGBY}</MultiTexture>")
    assert_allclose(multi, plain, rtol=0, atol=0)
    with pytest.warns(x3dtrace.X3DWarning, match="only the first of 2 MultiTexture stages"):
        two = render(f"<MultiTexture>{RGBY}{GREY}</MultiTexture>")
    assert_allclose(two, plain, rtol=0, atol=0)


def test_multitexture_coordinate_and_transform_use_the_first_stage():
    flipped = '<TextureCoordinate point="1 0 0 0 0 1 1 1"/>'      # mirrored in s
    plain = render(RGBY + '<TextureTransform scale="2 2"/>', flipped)
    multi = render(RGBY + '<MultiTextureTransform><TextureTransform scale="2 2"/>'
                   '<TextureTransform rotation="1"/></MultiTextureTransform>',
                   f'<MultiTextureCoordinate>{flipped}'
                   '<TextureCoordinate point="0 0 1 0 1 1 0 1"/></MultiTextureCoordinate>')
    assert_allclose(multi, plain, rtol=0, atol=0)
    # And the stage really took effect: mirrored and repeated differs from the default.
    assert not np.allclose(plain, render(RGBY))
