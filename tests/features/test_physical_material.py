"""PhysicalMaterial: glTF 2.0 metallic-roughness under punctual lights, in linear light,
sRGB-encoded (X3D-NOTES 1.2, 7; the Khronos sample viewer's and X_ITE's PBR shader).

The reference is a scalar, term-by-term evaluation of the glTF BRDF written out
here from the glTF 2.0 specification's Appendix B, not the renderer's code.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d


def srgb(c):
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def gltf(base, metallic, roughness, n, v, l, intensity=1.0, emissive=(0, 0, 0)):
    """glTF 2.0 Appendix B for one punctual light, per channel, then sRGB."""
    n, v, l = (np.asarray(x, float) / np.linalg.norm(x) for x in (n, v, l))
    h = (l + v) / np.linalg.norm(l + v)
    nl, nv, nh, vh = (max(0.0, min(1.0, float(a @ b))) for a, b in ((n, l), (n, v), (n, h), (v, h)))
    a = roughness ** 2
    d = a * a / (math.pi * (nh * nh * (a * a - 1) + 1) ** 2)
    vis = 0.5 / (nl * math.sqrt(nv * nv * (1 - a * a) + a * a)
                 + nv * math.sqrt(nl * nl * (1 - a * a) + a * a))
    out = []
    for c, e in zip(base, emissive):
        f_d = 0.04 + 0.96 * (1 - vh) ** 5
        f_m = c + (1 - c) * (1 - vh) ** 5
        dielectric = (1 - f_d) * c / math.pi + f_d * d * vis
        metal = f_m * d * vis
        out.append(srgb(e + intensity * nl * ((1 - metallic) * dielectric + metallic * metal)))
    return np.array(out)


def quad(material, light_direction="0 0 -1", intensity=1, texture=""):
    """A 2×2 quad at z = 0 facing the camera on +Z; one DirectionalLight, no headlight."""
    return x3d('<Viewpoint position="0 0 2.414213562373095"/><NavigationInfo headlight="false"/>'
               f'<DirectionalLight direction="{light_direction}" intensity="{intensity}"/>'
               '<Shape><IndexedFaceSet coordIndex="0 1 2 3 -1">'
               '<Coordinate point="-1 -1 0 1 -1 0 1 1 0 -1 1 0"/></IndexedFaceSet>'
               f'<Appearance><PhysicalMaterial {material}>{texture}</PhysicalMaterial>'
               '</Appearance></Shape>', version="4.0")


@pytest.mark.parametrize("metallic, roughness", [(0, 0.5), (1, 0.5), (0.3, 0.8), (0, 1), (1, 1)])
@pytest.mark.parametrize("direction", ["0 0 -1", "-0.8660254 0 -0.5", "0.3 -0.4 -0.866"])
def test_centre_pixel_matches_the_gltf_brdf(metallic, roughness, direction):
    base = (0.8, 0.3, 0.1)
    text = quad(f'baseColor="{" ".join(map(str, base))}" metallic="{metallic}" '
                f'roughness="{roughness}"', direction, intensity=2)
    got = x3dtrace.loads(text).render(65, 65)[32, 32]
    light = -np.array([float(x) for x in direction.split()])
    expected = gltf(base, metallic, roughness, (0, 0, 1), (0, 0, 1), light, intensity=2)
    assert_allclose(got, expected, atol=2e-6)        # float32 image


def test_textures_decode_srgb_and_scale_metallic_roughness():
    # baseTexture 0x808080 (sRGB 128/255 → linear 0.2158605); metallicRoughness texel
    # G = 0x80 scales roughness, B = 0x40 scales metallic.
    textures = ('<PixelTexture containerField="baseTexture" image="1 1 3 0x808080"/>'
                '<PixelTexture containerField="metallicRoughnessTexture" image="1 1 3 0x008040"/>')
    got = x3dtrace.loads(quad('baseColor="1 0.5 1" metallic="1" roughness="1"',
                              texture=textures)).render(65, 65)[32, 32]
    grey = linear(128 / 255)
    expected = gltf((grey, 0.5 * grey, grey), 64 / 255, 128 / 255, (0, 0, 1), (0, 0, 1),
                    (0, 0, 1))
    assert_allclose(got, expected, atol=2e-6)


def test_emissive_only_and_no_nan_at_zero_roughness():
    got = x3dtrace.loads(quad('baseColor="0 0 0" emissiveColor="0.2 0.5 1" metallic="0"',
                              intensity=0)).render(33, 33)
    assert_allclose(got[16, 16], [srgb(0.2), srgb(0.5), srgb(1.0)], atol=2e-6)
    # Roughness 0 with L = V = N: D would be 0/0; it is clamped, finite and bright.
    mirror = x3dtrace.loads(quad('metallic="1" roughness="0"')).render(33, 33)
    assert np.isfinite(mirror).all() and mirror[16, 16].min() > 1.0


def test_probe_reports_the_physical_terms():
    from x3dtrace.diagnostics.probe import format_pixel, probe_pixel
    scene = x3dtrace.loads(quad('baseColor="0.8 0.3 0.1" metallic="0.3" roughness="0.8"',
                                "-0.8660254 0 -0.5"))
    p = probe_pixel(scene, 32, 32, 65, 65)
    assert p.physical and p.metallic == pytest.approx(0.3) and p.roughness == pytest.approx(0.8)
    image = scene.render(65, 65)
    assert_allclose(np.float32(p.total), image[32, 32], rtol=0, atol=0)
    lt = p.lights[0]
    assert_allclose(lt.contribution, lt.factor * lt.color * (lt.diffuse + lt.specular),
                    rtol=1e-12)
    text = format_pixel(p)
    assert "PhysicalMaterial" in text and "sRGB(emissive + Σ contributions)" in text


def test_physical_and_phong_shapes_in_one_frame():
    """The compiled Phong path and the PhysicalMaterial shading meet in one image."""
    text = quad('baseColor="0.8 0.3 0.1" metallic="0" roughness="0.5"').replace(
        "</Scene>", '<Transform translation="0.5 0.5 0.5"><Shape><Sphere radius="0.1"/>'
                    '<Appearance><Material diffuseColor="0 1 0"/></Appearance></Shape>'
                    '</Transform></Scene>')
    image = x3dtrace.loads(text).render(65, 65)
    # Pixel (20, 40)'s centre on the quad, which fills the 65×65 view exactly.
    point = np.array([(20.5 / 65) * 2 - 1, 1 - (40.5 / 65) * 2, 0.0])
    view = np.array([0, 0, 2.414213562373095]) - point
    expected = gltf((0.8, 0.3, 0.1), 0, 0.5, (0, 0, 1), view, (0, 0, 1))
    assert_allclose(image[40, 20], expected, atol=2e-6)
    assert image[12, 53, 1] > 0.5 and image[12, 53, 0] == 0      # the green sphere, Phong


def test_out_of_range_metallic_is_clamped_with_a_warning():
    with pytest.warns(x3dtrace.X3DWarning,
                      match=r"PhysicalMaterial\.metallic: must be in \[0, 1\], got 1\.5; 1 is used"):
        over = x3dtrace.loads(quad('metallic="1.5"')).render(9, 9)
    assert_allclose(over, x3dtrace.loads(quad('metallic="1"')).render(9, 9), rtol=0, atol=0)
