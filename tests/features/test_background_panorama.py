"""Background and TextureBackground panoramas (ISO/IEC 19775-1 24.2.1, 24.4.1, 24.4.4).

Reference: the standard's cube at infinity, each image seen upright from its
centre (front −Z, back +Z, left −X, right +X), the top image's top edge towards
+Z and the bottom image's towards −Z (the same placement as X_ITE's
X3DBackgroundNode texture coordinates).  Looking at each face with the
viewpoint's natural up vector therefore shows every image upright and not
mirrored: screen quadrants = image quadrants.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from PIL import Image

import x3dtrace
from tests.conftest import x3d

FACES = ("front", "back", "left", "right", "top", "bottom")
HALF_PI = math.pi / 2
#: The orientation that looks at each face, the camera's up being +Y except for top
#: (up = +Z) and bottom (up = −Z), which R_x(±90°) gives.
VIEWS = {"front": "0 0 1 0", "back": f"0 1 0 {math.pi}", "left": f"0 1 0 {HALF_PI}",
         "right": f"0 1 0 {-HALF_PI}", "top": f"1 0 0 {HALF_PI}", "bottom": f"1 0 0 {-HALF_PI}"}
#: Quadrant colours of the test images: bottom-left, bottom-right, top-left, top-right.
QUADRANTS = ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0])


def quadrant_pixels(face_index: int) -> list[int]:
    """A 4×4 image of 2×2 blocks in QUADRANTS' colours, dimmed per face so faces differ;
    rows bottom to top (SFImage order)."""
    scale = 1.0 - 0.1 * face_index
    out = []
    for row in range(4):
        for col in range(4):
            rgb = np.array(QUADRANTS[(row >= 2) * 2 + (col >= 2)]) * scale
            r, g, b = (int(round(255 * v)) for v in rgb)
            out.append((r << 16) | (g << 8) | b)
    return out


def view(background: str, face: str, size=42):
    """Render from the origin with fov 90°: the face fills the image exactly."""
    text = x3d(f'<Viewpoint position="0 0 0" orientation="{VIEWS[face]}" '
               f'fieldOfView="{HALF_PI}"/>{background}', version="4.0")
    return x3dtrace.loads(text, base_dir=".").render(size, size)


def assert_quadrants(image, face_index):
    scale = 1.0 - 0.1 * face_index
    expected = np.round(np.array(QUADRANTS) * scale * 255) / 255
    # Pixels 10 and 31 of 42 sit at ±1/2 of the face: inside each 2×2 block.
    assert_allclose(image[31, 10], expected[0], atol=1e-6)     # bottom-left
    assert_allclose(image[31, 31], expected[1], atol=1e-6)
    assert_allclose(image[10, 10], expected[2], atol=1e-6)     # top-left
    assert_allclose(image[10, 31], expected[3], atol=1e-6)


@pytest.mark.parametrize("face", FACES)
def test_texture_background_faces_are_upright(face):
    textures = "".join(
        f'<PixelTexture containerField="{name}Texture" '
        f'image="4 4 3 {" ".join(map(hex, quadrant_pixels(k)))}"/>'
        for k, name in enumerate(FACES))
    image = view(f'<TextureBackground skyColor="0.3 0.3 0.3">{textures}</TextureBackground>',
                 face)
    assert_quadrants(image, FACES.index(face))


@pytest.mark.parametrize("face", FACES)
def test_background_urls_are_upright(face, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for k, name in enumerate(FACES):
        pixels = np.array(quadrant_pixels(k)).reshape(4, 4)[::-1]      # image rows top first
        rgb = np.stack([(pixels >> 16) & 255, (pixels >> 8) & 255, pixels & 255], axis=-1)
        Image.fromarray(rgb.astype(np.uint8)).save(tmp_path / f"{name}.png")
    urls = " ".join(f"{name}Url='\"{name}.png\"'" for name in FACES)
    image = view(f"<Background {urls}/>", face)
    assert_quadrants(image, FACES.index(face))


def test_transparent_panorama_shows_the_sky():
    # An intensity+alpha image: left half opaque white, right half fully transparent.
    pixels = " ".join("0xFFFF" if col < 2 else "0x0000" for row in range(4) for col in range(4))
    image = view('<TextureBackground skyColor="0.2 0.4 0.6">'
                 f'<PixelTexture containerField="frontTexture" image="4 4 2 {pixels}"/>'
                 '</TextureBackground>', "front")
    assert_allclose(image[21, 10], [1, 1, 1], atol=1e-6)
    assert_allclose(image[21, 31], [0.2, 0.4, 0.6], atol=1e-6)
    # A face without an image shows the gradient.
    assert_allclose(view('<TextureBackground skyColor="0.2 0.4 0.6">'
                         f'<PixelTexture containerField="frontTexture" image="4 4 2 {pixels}"/>'
                         '</TextureBackground>', "back")[21, 21], [0.2, 0.4, 0.6], atol=1e-6)


def test_panorama_follows_the_background_rotation():
    textures = "".join(
        f'<PixelTexture containerField="{name}Texture" '
        f'image="4 4 3 {" ".join(map(hex, quadrant_pixels(k)))}"/>'
        for k, name in enumerate(FACES))
    # Turned 90° about Y, the Background's left face (−X) comes to lie at −Z.
    image = view(f'<Transform rotation="0 1 0 {-HALF_PI}"><TextureBackground>{textures}'
                 '</TextureBackground></Transform>', "front")
    assert_quadrants(image, FACES.index("left"))


def test_missing_panorama_image_warns_with_its_field(tmp_path):
    with pytest.warns(x3dtrace.X3DWarning, match=r"Background\.frontUrl: texture not found"):
        x3dtrace.loads(x3d("<Background frontUrl='\"nothere.png\"'/>"),
                       base_dir=str(tmp_path)).render(8, 8)


def test_panorama_is_filtered_not_aliased():
    # A 256×256 one-texel checker seen at 32×32: each pixel covers ~8×8 texels,
    # so a mip-mapped lookup gives their mean (0.5) and not a random 0 or 1.
    pixels = " ".join("0xFF" if (r + c) % 2 else "0x00" for r in range(256) for c in range(256))
    image = view(f'<TextureBackground><PixelTexture containerField="frontTexture" '
                 f'image="256 256 1 {pixels}"/></TextureBackground>', "front", size=32)
    centre = image[8:24, 8:24, 0]
    assert_allclose(centre, 0.5, atol=0.02)
