"""Degenerate and mirroring transforms, through the whole renderer.

Normals go through ``transforms.normal_matrix`` = sign(det)·cofactor(M), the
inverse-transpose up to a positive factor where M is invertible, and still
defined where it is not (tests/unit/model/test_transforms.py checks the matrices;
these tests check what reaches the pixels).

References:
* scale 0: the flattened shape is planar; its normal is the plane's normal u
  (cofactor(M)·n ∝ u for every n), so a directional light gives the exact
  diffuse value OD·(u·L) (X3D lighting equation, X3D-NOTES 1.1);
* mirror: a world mirrored in x = 0 (geometry and lights) seen by a camera on
  the mirror plane is the unmirrored image flipped left–right (self-consistency,
  within 1 level);
* scaleOrientation with non-uniform scale: the sphere's corner normals equal
  the analytic ellipsoid normal M⁻ᵀ·p (p the unit-sphere point) to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.geometry import tessellate
from x3dtrace.model import transforms as tf

OD = np.array([0.5, 0.25, 1.0])
MATERIAL = f'<Material diffuseColor="{OD[0]} {OD[1]} {OD[2]}" ambientIntensity="0"/>'


def render(text, w=33, h=33, **kw):
    result = x3dtrace.loads(text).render_result(w, h, spp=1, **kw)
    assert np.all(np.isfinite(result.color))
    return result


@pytest.mark.parametrize("geometry", ["<Box/>", "<Sphere/>", "<Cylinder/>", "<Cone/>",
                                      '<IndexedFaceSet coordIndex="0 1 2 -1 0 2 3 -1" '
                                      'creaseAngle="3"><Coordinate point="-1 0 -1 1 0 -1 '
                                      '1 1 1 -1 1 1"/></IndexedFaceSet>'])
@pytest.mark.parametrize("scale", ["1 0 1", "0 1 1", "1 1 0", "0 0 0", "0 0 1"])
def test_zero_scale_renders_without_nan(geometry, scale):
    """No NaN, no error, whatever axis collapses (the result may be empty)."""
    text = x3d('<Viewpoint position="0.3 3 4" orientation="1 0 0 -0.6"/>'
               '<PointLight location="1 3 2"/><SpotLight location="-1 3 1" '
               'direction="0 -1 0"/>'
               f'<Transform scale="{scale}" rotation="0 1 0 0.4" scaleOrientation="1 1 0 0.3">'
               f"<Shape><Appearance>{MATERIAL}</Appearance>{geometry}</Shape></Transform>")
    render(text)


SQUASHED = x3d('<Viewpoint position="0 5 0" orientation="1 0 0 -1.5707963267948966"/>'
               '<NavigationInfo headlight="false"/><DirectionalLight direction="0 -1 0"/>'
               '<Transform scale="1 0 1"><Shape><Appearance>' + MATERIAL + '</Appearance>'
               "{geometry}</Shape></Transform>")


@pytest.mark.parametrize("geometry", ['<Cylinder solid="false"/>', '<Cone solid="false"/>'])
def test_two_sided_shape_squashed_flat_is_lit_with_the_plane_normal(geometry):
    """scale 1 0 1: the caps (and the squashed side) lie in the plane y = 0 with
    N = ±y, turned to the viewer; light from straight above gives OD·(N·L) = OD."""
    result = render(SQUASHED.format(geometry=geometry))
    centre = result.color[12:21, 12:21].reshape(-1, 3)
    assert_allclose(centre, np.broadcast_to(OD, centre.shape), rtol=0, atol=1e-6)


@pytest.mark.parametrize("geometry", ["<Box/>", "<Sphere/>"])
def test_solid_shape_squashed_flat_shows_its_top(geometry):
    """Top and bottom coincide: where Embree returns the (culled) bottom, the tracer
    takes the top lying on it (x3dtrace.trace.coincident) instead of showing the background."""
    result = render(SQUASHED.format(geometry=geometry))
    centre = result.color[12:21, 12:21].reshape(-1, 3)
    assert_allclose(centre, np.broadcast_to(OD, centre.shape), rtol=0, atol=1e-6)


def test_singular_scale_with_scale_orientation_gives_the_plane_normal():
    """The cofactor case: M = SR·diag(2, 0, 1)·SRᵀ with a tilted scaleOrientation is
    singular; every surviving corner normal is ±u, u ⟂ the plane M maps onto."""
    so = (1.0, 0.0, 1.0, 0.5)
    text = x3d(f'<Transform scale="2 0 1" scaleOrientation="{" ".join(map(str, so))}">'
               f"<Shape><Appearance>{MATERIAL}</Appearance><Sphere/></Shape></Transform>")
    result = render(text, tessellation=24)
    m3 = tf.transform_matrix((0, 0, 0), (0, 0, 1, 0), (2, 0, 1), so, (0, 0, 0))[:3, :3]
    u = np.cross(m3[:, 0], m3[:, 2])
    u = u if np.linalg.norm(u) > 1e-9 else np.cross(m3[:, 0], m3[:, 1])
    u /= np.linalg.norm(u)
    assert abs(np.linalg.det(m3)) < 1e-12 and np.allclose(m3.T @ u, 0, atol=1e-12)
    normals = result.frame.mesh.normals.reshape(-1, 3)
    assert np.all(np.isfinite(normals))
    # cofactor(M)·p = u·(k·p) with k ⟂ the plane's preimage; where k·p ≈ 0 (the rim of
    # the flattened sphere) the product is rounding noise, so those corners are left out.
    local = tessellate.sphere(1.0, 24)
    k = tf.rotation_matrix(so) @ np.array([0.0, 1.0, 0.0])
    weight = np.abs(local.positions[local.triangles].reshape(-1, 3) @ k)
    assert len(weight) == len(normals)
    live = weight > 1e-6
    assert live.mean() > 0.95
    assert_allclose(np.abs(normals[live] @ u), 1.0, rtol=0, atol=1e-9)


def test_viewpoint_under_zero_scale_is_a_clear_error():
    text = x3d('<Transform scale="0 1 1"><Viewpoint/></Transform><Shape><Box/></Shape>')
    with pytest.raises(X3DError, match=r"the viewpoint's transform is singular"):
        x3dtrace.loads(text).render(8, 8)


# -- mirroring ---------------------------------------------------------------------------------

ASYMMETRIC = """
  <DirectionalLight direction="0.6 -0.5 -0.6" intensity="0.7"/>
  <PointLight location="-2 2 2" intensity="0.8" attenuation="1 0.1 0"/>
  <SpotLight location="2 3 1" direction="-0.3 -1 -0.4" cutOffAngle="0.6" beamWidth="0.4"/>
  <Transform translation="-1.2 0.3 0" rotation="0 0 1 0.5">
    <Shape><Appearance><Material diffuseColor="0.9 0.2 0.1" specularColor="0.8 0.8 0.8"
      shininess="0.4"/></Appearance><Cone/></Shape></Transform>
  <Transform translation="1.1 -0.4 -0.5" rotation="1 1 0 0.7" scale="1 0.6 0.8">
    <Shape><Appearance><Material diffuseColor="0.1 0.7 0.3"/></Appearance><Box/></Shape>
  </Transform>
  <Transform translation="0.4 0.9 0.6">
    <Shape><Appearance><Material diffuseColor="0.2 0.3 0.9" specularColor="1 1 1"
      shininess="0.1"/></Appearance><Sphere radius="0.5"/></Shape></Transform>
  <Shape><Appearance><Material diffuseColor="0.8 0.8 0.3"/></Appearance>
    <IndexedFaceSet solid="true" coordIndex="0 2 1 -1 0 3 2 -1" colorPerVertex="false">
      <Coordinate point="-3 -1.5 -2 3 -1.5 -2 3 -1.5 1 -2 -1.5 2"/></IndexedFaceSet></Shape>
"""
CAMERA = '<Viewpoint position="0 0.8 6" orientation="1 0 0 -0.15"/>' \
         '<NavigationInfo headlight="false"/>'


@pytest.mark.parametrize("mirror", ["-1 1 1", "-1 -1 -1"], ids=["x", "x (3 flips)"])
def test_mirrored_scene_is_the_flipped_image(mirror):
    """x → −x (and the point reflection composed with a 180° turn about x) of the
    whole world: winding flips (det < 0), lights follow; the image flips left–right."""
    w, h = 121, 91
    plain = render(x3d(CAMERA + ASYMMETRIC), w, h, tessellation=48)
    rotation = '1 0 0 3.141592653589793' if mirror == "-1 -1 -1" else '0 0 1 0'
    wrapped = (f'<Transform rotation="{rotation}"><Transform scale="{mirror}">{ASYMMETRIC}'
               "</Transform></Transform>") if mirror == "-1 -1 -1" else \
        f'<Transform scale="{mirror}">{ASYMMETRIC}</Transform>'
    mirrored = render(x3d(CAMERA + wrapped), w, h, tessellation=48)
    a = x3dtrace.to_8bit(plain.color).astype(int)
    b = x3dtrace.to_8bit(mirrored.color).astype(int)[:, ::-1]
    assert (plain.alpha > 0).mean() > 0.3                   # the scene fills the frame
    assert len(np.unique(a.reshape(-1, 3), axis=0)) > 100     # and is shaded, not flat
    diff = np.abs(a - b).max(axis=-1)
    assert diff.max() <= 1, f"max {diff.max()} levels, {(diff > 1).sum()} pixels over 1"


def test_mirrored_solid_shape_is_not_culled_inside_out():
    """A solid Box under scale −1 1 1 shows its (lit) front faces, not its inside."""
    text = x3d('<NavigationInfo headlight="false"/><DirectionalLight direction="0 0 -1"/>'
               f'<Transform scale="-1 1 1"><Shape><Appearance>{MATERIAL}</Appearance><Box/>'
               "</Shape></Transform>")
    result = render(text)
    assert_allclose(result.color[16, 16], OD, rtol=0, atol=1e-6)


# -- scaleOrientation -----------------------------------------------------------------------------

@pytest.mark.parametrize("scale, so", [
    ((2.0, 0.5, 1.0), (0.0, 0.0, 1.0, 0.6)),
    ((3.0, 1.0, 0.25), (1.0, 1.0, 0.0, 1.1)),
    ((-2.0, 0.5, 1.0), (0.0, 1.0, 1.0, 0.7)),            # mirroring too (det < 0)
])
def test_scale_orientation_normals_match_the_ellipsoid(scale, so):
    rotation = (0.3, 1.0, 0.2, 0.9)
    text = x3d(f'<Transform rotation="{" ".join(map(str, rotation))}" '
               f'scale="{" ".join(map(str, scale))}" scaleOrientation="{" ".join(map(str, so))}">'
               f"<Shape><Appearance>{MATERIAL}</Appearance><Sphere/></Shape></Transform>")
    result = render(text, tessellation=24)
    mesh = result.frame.mesh
    m3 = tf.transform_matrix((0, 0, 0), rotation, scale, so, (0, 0, 0))[:3, :3]
    corners = mesh.positions[mesh.triangles]                # (nt, 3, 3) world points
    p = corners @ np.linalg.inv(m3).T                       # back on the unit sphere
    assert_allclose(np.linalg.norm(p, axis=-1), 1.0, rtol=0, atol=1e-12)
    expected = p @ np.linalg.inv(m3)                        # (M⁻ᵀ p)ᵀ = pᵀ M⁻¹
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    assert_allclose(mesh.normals, expected, rtol=0, atol=1e-12)
    # and outward: from the centre through the surface
    assert np.all(np.einsum("...i,...i->...", mesh.normals, corners) > 0)
    # and the winding agrees with them (ccw = front after the det < 0 flip)
    ng = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.einsum("ij,ij->i", ng, mesh.normals.sum(axis=1)) > 0)


def test_pixel_on_a_scale_oriented_ellipsoid_has_the_analytic_shade():
    """The centre pixel of an ellipsoid seen along −z, shaded by a light along −z,
    is OD·(N·L) with N from M⁻ᵀ at the analytic hit point (tests/reference/
    test_ellipsoid_normals.py holds the whole image to 1 level)."""
    scale, so = (1.5, 0.7, 1.0), (1.0, 1.0, 1.0, 0.8)
    text = x3d('<NavigationInfo headlight="false"/><DirectionalLight direction="0 0 -1"/>'
               f'<Transform scale="{" ".join(map(str, scale))}" '
               f'scaleOrientation="{" ".join(map(str, so))}"><Shape><Appearance>{MATERIAL}'
               "</Appearance><Sphere/></Shape></Transform>")
    result = render(text, 33, 33, tessellation=512)
    m3 = tf.transform_matrix((0, 0, 0), (0, 0, 1, 0), scale, so, (0, 0, 0))[:3, :3]
    inv = np.linalg.inv(m3)
    o, d = inv @ np.array([0, 0, 10.0]), inv @ np.array([0, 0, -1.0])
    a, b, c = d @ d, 2 * d @ o, o @ o - 1
    t = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    n = inv.T @ (o + t * d)
    n /= np.linalg.norm(n)
    assert_allclose(result.color[16, 16], OD * max(n[2], 0.0), rtol=0, atol=2e-4)
