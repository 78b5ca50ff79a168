"""Textures (issue 4): values, filtering, colour rules and bad input."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from PIL import Image

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError, X3DWarning
from x3dtrace.textures.texture import Texture, pixel_texture_image


def quad_scene(appearance, tex_coord="0 0 1 0 1 1 0 1", extra=""):
    return x3d(f"""<Viewpoint position="0 0 2.414213562373095"/><NavigationInfo headlight="false"/>
      <Shape><IndexedFaceSet coordIndex="0 1 2 3 -1" {extra}>
        <Coordinate point="-1 -1 0 1 -1 0 1 1 0 -1 1 0"/>
        <TextureCoordinate point="{tex_coord}"/></IndexedFaceSet>
        <Appearance>{appearance}</Appearance></Shape>""")


def write(path, array, mode=None):
    Image.fromarray(array, mode).save(path)
    return path


def checker4(c00, c10, c01, c11):
    """A 4×4 PixelTexture of four 2×2 blocks (bilinear filtering is exact inside them)."""
    rows = [[c00, c00, c10, c10]] * 2 + [[c01, c01, c11, c11]] * 2     # bottom rows first
    return " ".join(p for row in rows for p in row)


def test_pixel_texture_replaces_white_unlit(tmp_path):
    """A PixelTexture RGB, first pixel bottom-left (X3D SFImage order), on an unlit quad."""
    pixels = checker4("0xFF0000", "0x00FF00", "0x0000FF", "0xFFFF00")
    text = quad_scene(f'<PixelTexture image="4 4 3 {pixels}" repeatS="false" repeatT="false"/>')
    image = x3dtrace.loads(text).render(64, 64)
    # The quad fills the view (fov π/4 at distance 1/tan(π/8)); one block per quadrant.
    assert_allclose(image[48, 16], [1, 0, 0], atol=1e-6)    # bottom-left
    assert_allclose(image[48, 48], [0, 1, 0], atol=1e-6)    # bottom-right
    assert_allclose(image[16, 16], [0, 0, 1], atol=1e-6)    # top-left
    assert_allclose(image[16, 48], [1, 1, 0], atol=1e-6)


def test_modulate_with_material(tmp_path):
    """X3D 4 modulate: OD = texture × diffuseColor (headlight off, emissive path)."""
    write(tmp_path / "grey.png", np.full((4, 4, 3), 128, np.uint8))
    text = quad_scene('<ImageTexture url=\'"grey.png"\'/>'
                      '<Material diffuseColor="0.5 1 0.25"/>').replace(
        'headlight="false"', 'headlight="true"')
    scene = x3dtrace.loads(text, base_dir=tmp_path)
    centre = scene.render(65, 65)[32, 32]
    # Headlight along the view axis: N·L = 1, N·H = 1; specular 0, ambient 0.
    assert_allclose(centre, np.array([0.5, 1, 0.25]) * 128 / 255, atol=1e-6)
    replaced = scene.render(65, 65, texture_mode="replace")[32, 32]
    assert_allclose(replaced, [128 / 255] * 3, atol=1e-6)


def test_intensity_alpha_texture(tmp_path):
    """2 channels (LA): OD = IT·white, alpha = AT (over a black background)."""
    la = np.zeros((2, 2, 2), np.uint8)
    la[..., 0], la[..., 1] = 200, 51
    write(tmp_path / "la.png", la, "LA")
    scene = x3dtrace.loads(quad_scene('<ImageTexture url=\'"la.png"\'/>'), base_dir=tmp_path)
    result = scene.render_result(33, 33)
    assert_allclose(result.color[16, 16], [200 / 255 * 51 / 255] * 3, atol=1e-6)
    assert_allclose(result.alpha[16, 16], 51 / 255, atol=1e-6)


def test_mipmap_averages_fine_stripes():
    """1-texel stripes seen from far away average to their mean, not to one stripe."""
    # (Reference: the mean of the two stripe colours, (0.1, 0.6, 0.1).)
    stripes = np.zeros((64, 64, 3))
    stripes[0::2] = [0, 1, 0]
    stripes[1::2] = [0.2, 0.2, 0.2]
    texture = Texture.from_array(stripes)
    st = np.random.default_rng(0).uniform(size=(500, 2))
    far = texture.sample(st, np.full(500, 16 / 64))           # 16 texels per pixel
    assert_allclose(far, np.broadcast_to([0.1, 0.6, 0.1], far.shape), atol=1e-9)
    near = texture.sample(np.array([[0.5, 0.5 / 64]]), np.array([0.5 / 64]))
    assert_allclose(near[0], [0, 1, 0], atol=1e-9)            # texel centre, level 0


def test_moire_scene_is_smooth(tmp_path):
    """A plane receding from the camera with fine stripes: no aliasing bands far away.

    Far rows must stay near the stripes' mean colour, where point sampling
    would pick whole stripes (moiré)."""
    stripes = np.zeros((128, 128, 3), np.uint8)
    stripes[0::2] = [0, 255, 0]
    stripes[1::2] = [50, 50, 50]
    write(tmp_path / "lines.png", stripes)
    text = x3d("""<Viewpoint position="0 -0.112 2.5"/>
      <Transform rotation="1 0 0 -1.0"><Shape>
        <IndexedFaceSet coordIndex="0 1 2 -1 2 3 0 -1" texCoordIndex="0 1 2 -1 2 3 0 -1">
          <Coordinate point="-1 -1.2 0  1 -1.2 0  1 4 0  -1 4 0"/>
          <TextureCoordinate point="0 0 1 0 1 1 0 1"/></IndexedFaceSet>
        <Appearance><ImageTexture url='"lines.png"'/></Appearance></Shape></Transform>""")
    result = x3dtrace.loads(text, base_dir=tmp_path).render_result(320, 240)
    rows = np.flatnonzero(result.alpha[:, 150:170].min(axis=1) == 1)   # rows on the plane
    far = result.color[rows[0] + 1: rows[0] + 6, 150:170, 1]        # green, far end
    mean = (255 + 50) / 2 / 255
    # Point sampling would give whole stripes here (0.196 or 1.0); filtering gives the mean.
    assert np.abs(far - mean).max() < 0.05, np.abs(far - mean).max()


def test_xite_filter_decimates_mip_levels():
    """X_ITE's reference renders have point-decimated mip levels: on even sides each
    level-1 texel is level 0's texel at column 2i+1, row 2j (rows from the bottom)."""
    image = np.arange(8 * 6, dtype=float).reshape(8, 6, 1) / 47
    levels = Texture.from_array(image).decimated_levels
    assert [lv.shape[:2] for lv in levels] == [(8, 6), (4, 3), (2, 1), (1, 1)]
    assert_allclose(levels[1], image[0::2, 1::2])
    assert_allclose(levels[2], image[0::2, 1::2][0::2, 1::2])


def test_xite_filter_is_nearest_mipmap_linear():
    """filter "xite": GL NEAREST_MIPMAP_LINEAR on the decimated levels, bilinear
    (LINEAR magnification) where λ ≤ 0; an unknown filter name is refused."""
    rng = np.random.default_rng(3)
    image = rng.uniform(size=(16, 16, 3))
    texture = Texture.from_array(image)
    st = rng.uniform(size=(200, 2))
    x, y = np.floor(st[:, 0] * 16).astype(int), np.floor(st[:, 1] * 16).astype(int)
    level1 = image[0::2, 1::2]
    expected = 0.75 * image[y, x] + 0.25 * level1[y // 2, x // 2]     # λ = 0.25
    got = texture.sample(st, np.full(200, 2 ** 0.25 / 16), "xite")
    magnified = texture.sample(st, np.full(200, 0.5 / 16), "xite")         # λ = −1
    assert_allclose(got, expected, atol=1e-12)
    assert_allclose(magnified, texture.sample(st, None), atol=1e-12)
    assert not np.allclose(texture.sample(st, np.full(200, 2 ** 0.25 / 16)), expected)
    scene = x3dtrace.loads(quad_scene('<PixelTexture image="1 1 1 0xFF"/>'))
    with pytest.raises(X3DError, match="texture_filter must be one of trilinear, xite, not 'box'"):
        scene.render(8, 8, texture_filter="box")


def test_missing_texture_warns_and_shows_fallback(tmp_path):
    with pytest.warns(X3DWarning, match=r"ImageTexture\.url: texture not found \(tried "
                                        r"'nothere\.png'\); shown as a magenta checker"):
        image = x3dtrace.loads(quad_scene('<ImageTexture url=\'"nothere.png"\'/>'),
                               base_dir=tmp_path).render(16, 16)
    assert (np.isclose(image, [1, 0, 1]).all(axis=-1)).any()


def test_corrupt_texture_warns(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n this is not a png")
    with pytest.warns(X3DWarning, match=r"cannot read texture bad\.png"):
        x3dtrace.loads(quad_scene('<ImageTexture url=\'"bad.png"\'/>'),
                       base_dir=tmp_path).render(16, 16)


def test_unreadable_format_warns(tmp_path):
    (tmp_path / "notes.png").write_text("just text")
    with pytest.warns(X3DWarning, match=r"cannot read texture notes\.png"):
        x3dtrace.loads(quad_scene('<ImageTexture url=\'"notes.png"\'/>'),
                       base_dir=tmp_path).render(16, 16)


def test_sixteen_bit_grey_is_scaled(tmp_path):
    grey = np.full((4, 4), 65535 // 2, np.uint16)
    Image.fromarray(grey).save(tmp_path / "g16.png")
    image = x3dtrace.loads(quad_scene('<ImageTexture url=\'"g16.png"\'/>'),
                           base_dir=tmp_path).render(17, 17)
    assert_allclose(image[8, 8], [(65535 // 2) / 65535] * 3, atol=2e-3)


def test_texcoord_index_out_of_range(tmp_path):
    scene = x3dtrace.loads(quad_scene("<ImageTexture/>", extra='texCoordIndex="0 1 2 9 -1"'))
    with pytest.raises(X3DError, match=r"IndexedFaceSet\.texCoordIndex: .*9"):
        scene.render(8, 8)


def test_texture_transform_scale_repeats(tmp_path):
    """TextureTransform scale 2 2 (Tc' = S·Tc): the checker repeats twice across the quad."""
    pixels = checker4("0xFF", "0x00", "0x00", "0xFF")
    tex = f'<PixelTexture image="4 4 1 {pixels}"/>'
    plain = x3dtrace.loads(quad_scene(tex)).render(64, 64)
    scaled = x3dtrace.loads(quad_scene(tex + '<TextureTransform scale="2 2"/>')).render(64, 64)
    assert_allclose(plain[48, 16], [1, 1, 1], atol=1e-6)
    assert_allclose(plain[48, 48], [0, 0, 0], atol=1e-6)
    assert_allclose(scaled[56, 4], [1, 1, 1], atol=1e-6)        # s ≈ 0.07, t ≈ 0.12 → ×2
    assert_allclose(scaled[56, 20], [0, 0, 0], atol=1e-6)       # s ≈ 0.32 → 0.64


def test_pixel_texture_decoding():
    image = pixel_texture_image((2, 1, 4, np.array([0xFF000080, 0x00FF00FF])))
    assert_allclose(image[0, 0], [1, 0, 0, 128 / 255])
    assert_allclose(image[0, 1], [0, 1, 0, 1])


def test_texture_properties_boundary_modes_override_repeat():
    """TextureProperties boundaryModeS/T decide wrapping (ISO/IEC 19775-1 18.4.9):
    with a texture transform scale 2, REPEAT shows the checker twice, CLAMP stretches
    the edge texels over the far half."""
    pixels = checker4("0xFF", "0x00", "0x00", "0xFF")

    def render(props):
        tex = (f'<PixelTexture image="4 4 1 {pixels}" repeatS="true" repeatT="true">'
               f'{props}</PixelTexture><TextureTransform scale="2 2"/>')
        return x3dtrace.loads(quad_scene(tex)).render(64, 64)

    plain = render("")
    repeated = render('<TextureProperties boundaryModeS="REPEAT" boundaryModeT="REPEAT"/>')
    clamped = render('<TextureProperties boundaryModeS="CLAMP_TO_EDGE" '
                     'boundaryModeT="CLAMP_TO_EDGE"/>')
    assert_allclose(repeated, plain, rtol=0, atol=0)
    # Pixel (38, 56): s ≈ 0.60 → 1.20, t ≈ 0.12 → 0.23. Wrapped, s = 0.20 lies in the
    # white bottom-left block; clamped, s = 1 is the black bottom-right block's edge.
    assert_allclose(plain[56, 38], [1, 1, 1], atol=1e-6)
    assert_allclose(clamped[56, 38], [0, 0, 0], atol=1e-6)
