"""The analytic reference (x3dtrace.diagnostics.analytic) against hand-computed values, an
independent closed form, and the tracer at fine tessellation.

References: the seed cube's front-face centre (168, 168, 15) (X3D-NOTES 1.1,
tests/reference/test_seed_cube.py); a sphere's centre pixel, whose normal is
(0, 0, 1) and whose colour is OD + OS under a light along the view axis; the
ray–ellipsoid closed form of tests/reference/test_ellipsoid_normals.py.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import SCENES, x3d
from tests.reference import test_ellipsoid_normals as ellipsoid
from x3dtrace.diagnostics import metrics
from x3dtrace.diagnostics.analytic import analytic_frame, intersect, render_analytic
from x3dtrace.render import sample_offsets


def centre_ray_hits(scene, w, h):
    """RayHits of the centre pixel's ray (odd sizes put it on the view axis)."""
    frame, values = analytic_frame(scene.graph, w, h)
    origins, directions = frame.camera.primary_rows(h // 2, h // 2 + 1, w, h, sample_offsets(1))
    row = slice(w // 2, w // 2 + 1)
    return intersect(frame, values, None if origins is None else origins[row], directions[row])


def test_seed_cube_centre_pixel():
    scene = x3dtrace.load(SCENES / "cube.x3d")
    image = render_analytic(scene, 151, 101)
    N, L, V = np.array([0, 0, 1.0]), np.array([0, 0.8, 0.6]), np.array([0, 0, 1.0])
    H = (L + V) / np.linalg.norm(L + V)
    expected = np.array([1, 1, 0.0]) * (N @ L) + (N @ H) ** 25.6
    assert_allclose(image.color[50, 75], expected, atol=1e-12)
    assert tuple(x3dtrace.to_8bit(image.color)[50, 75]) == (168, 168, 15)
    assert image.coverage[50, 75] == 1.0 and image.shape[50, 75] == 0


def test_box_is_exact_in_the_tracer_too():
    """Box is not tessellated approximately, so tracer and reference agree everywhere."""
    scene = x3dtrace.load(SCENES / "cube.x3d")
    ref = render_analytic(scene, 151, 101)
    ours = scene.render_result(151, 101)
    e = metrics.split_errors(x3dtrace.to_8bit(ours.color), ours.alpha,
                             x3dtrace.to_8bit(ref.color), ref.coverage)
    assert e.coverage_mismatch == 0.0
    assert e.whole.max_abs <= 1


SPHERE = x3d("""
  <Viewpoint position="0 0 5"/>
  <NavigationInfo headlight="false"/>
  <DirectionalLight direction="0 0 -1"/>
  <Shape><Sphere/><Appearance><Material diffuseColor="0.6 0.3 0.1"
    specularColor="0.2 0.2 0.2" shininess="0.5"/></Appearance></Shape>""")


def test_sphere_centre_pixel_normal_and_colour():
    scene = x3dtrace.loads(SPHERE)
    hits = centre_ray_hits(scene, 101, 101)
    assert hits.shape[0] == 0
    assert_allclose(hits.t[0], 4.0, rtol=1e-12)                 # depth 5 − r
    assert_allclose(hits.normals[0], [0.0, 0.0, 1.0], atol=1e-12)
    # N·L = N·H = 1: I = OD·1 + OS·1^(128·0.5)
    color = render_analytic(scene, 101, 101).color[50, 50]
    assert_allclose(color, [0.8, 0.5, 0.3], atol=1e-12)


@pytest.mark.parametrize("scale, rot, so", [
    ("2 1 1", "0 0 1 0", "0 0 1 0"),
    ("2 0.5 1", "0 1 0 0.3", "0 0 1 0.6"),
])
def test_ellipsoid_matches_the_independent_closed_form(scale, rot, so):
    """Inverse transform into the unit sphere's frame and inverse-transpose normals,
    checked against test_ellipsoid_normals' own solution (same rays, fp64)."""
    s = np.array(scale.split(), float)
    R = ellipsoid.rotation([float(v) for v in rot.split()])
    SR = ellipsoid.rotation([float(v) for v in so.split()])
    expected, _ = ellipsoid.analytic_image(R @ SR @ np.diag(s) @ SR.T)
    image = render_analytic(x3dtrace.loads(ellipsoid.scene(scale, rot, so)), ellipsoid.W,
                            ellipsoid.H)
    hit = image.coverage > 0
    assert hit.sum() > 1000
    # The reference test builds its rays in float64, the renderer in float32: 1e-6.
    assert_allclose(image.color[hit], expected[hit], atol=2e-6)


PARTS = """
  <Viewpoint position="0 {y} 0" orientation="1 0 0 {angle}" fieldOfView="0.6"/>
  <NavigationInfo headlight="true"/>
  <Shape>{geometry}<Appearance><Material diffuseColor="0.7 0.7 0.7"/></Appearance></Shape>"""


def parts_scene(geometry, from_below=False):
    return x3dtrace.loads(x3d(PARTS.format(y=-5 if from_below else 5,
                                           angle=1.5707963267948966 if from_below
                                           else -1.5707963267948966, geometry=geometry)))


@pytest.mark.parametrize("top, solid, covered, depth", [
    ("true", "true", True, 4.0),      # the top cap, from outside
    ("false", "true", False, None),   # through the open top: the inside is culled
    ("false", "false", True, 6.0),    # two-sided: the inside of the bottom cap
])
def test_cylinder_open_top_and_solid(top, solid, covered, depth):
    scene = parts_scene(f'<Cylinder height="2" top="{top}" solid="{solid}"/>')
    hits = centre_ray_hits(scene, 61, 61)
    assert bool(hits.hit[0]) is covered
    if covered:
        assert_allclose(hits.t[0], depth, rtol=1e-9)
        assert_allclose(hits.normals[0], [0, 1, 0], atol=1e-12)   # facing the viewer above
    ours = scene.render_result(61, 61, tessellation=64)
    assert bool(ours.alpha[30, 30] > 0) is covered                 # the tracer agrees


@pytest.mark.parametrize("solid", ["true", "false"])
def test_cone_without_bottom_seen_from_below(solid):
    """From below, an open Cone shows only the inside of its side: culled when solid."""
    scene = parts_scene(f'<Cone bottom="false" solid="{solid}"/>', from_below=True)
    frame, values = analytic_frame(scene.graph, 81, 61)
    origins, directions = frame.camera.primary_rows(0, 61, 81, 61, sample_offsets(1))
    hits = intersect(frame, values, origins, directions)
    if solid == "true":
        assert not hits.hit.any()
    else:
        assert hits.hit.sum() > 500
        d = directions[hits.hit].astype(float)
        assert np.all(np.einsum("ij,ij->i", hits.normals[hits.hit], d) < 0)   # toward the eye
        # points on the cone x² + z² = (r/h)²·(h/2 − y)², normal ∝ (x, k²(h/2 − y), z)
        p = frame.camera.position + hits.t[hits.hit, None] * d
        assert_allclose(np.hypot(p[:, 0], p[:, 2]), 0.5 * (1 - p[:, 1]), atol=1e-9)
    ref = render_analytic(scene, 81, 61)
    ours = scene.render_result(81, 61, tessellation=128)
    assert metrics.coverage_mismatch(ours.alpha, ref.coverage) < 0.01


@pytest.mark.parametrize("geometry", ['<Sphere radius="3" solid="{s}"/>',
                                      '<Box size="6 6 6" solid="{s}"/>'])
@pytest.mark.parametrize("solid", ["true", "false"])
def test_camera_inside_a_closed_primitive(geometry, solid):
    """Inside a solid shape every face is a back face; solid FALSE shows them all."""
    scene = x3dtrace.loads(x3d('<Viewpoint position="0 0 0"/><Shape>'
                               + geometry.format(s=solid)
                               + '<Appearance><Material/></Appearance></Shape>'))
    ref = render_analytic(scene, 41, 31)
    assert ref.coverage.mean() == (1.0 if solid == "false" else 0.0)


@pytest.mark.parametrize("geometry", ['<Sphere radius="3" solid="false"/>',
                                      '<Box size="6 6 6" solid="false"/>'])
def test_tracer_honours_solid_false_on_box_and_sphere(geometry):
    scene = x3dtrace.loads(x3d('<Viewpoint position="0 0 0"/><Shape>' + geometry
                               + '<Appearance><Material/></Appearance></Shape>'))
    assert scene.render_result(41, 31, tessellation=64).alpha.mean() == 1.0


PRIMITIVES = x3d("""
  <Viewpoint position="0 0.3 8" fieldOfView="0.7"/>
  <NavigationInfo headlight="false"/>
  <DirectionalLight direction="-0.4 -0.6 -0.7"/>
  <PointLight location="2 3 4" intensity="0.6" attenuation="1 0.05 0"/>
  <Transform translation="-1.8 0.8 0" rotation="0.3 1 0.2 0.7">
    <Shape><Box size="1.4 1 1.2"/><Appearance><Material diffuseColor="0.9 0.6 0.2"
      specularColor="0.4 0.4 0.4" shininess="0.4"/></Appearance></Shape></Transform>
  <Transform translation="1.2 0.9 -0.5" scale="1.3 0.8 1">
    <Shape><Sphere/><Appearance><Material diffuseColor="0.2 0.5 0.9"
      specularColor="0.8 0.8 0.8" shininess="0.6"/></Appearance></Shape></Transform>
  <Transform translation="0 -1.3 0" rotation="1 0 0.2 0.45">
    <Shape><Cylinder radius="0.7" height="1.4"/><Appearance><Material
      diffuseColor="0.3 0.8 0.4" specularColor="0.5 0.5 0.5" shininess="0.2"/></Appearance>
    </Shape></Transform>
  {cone}""")
CONE = """<Transform translation="2 -1.3 0" rotation="0 0 1 -0.35">
    <Shape><Cone bottomRadius="0.8" height="1.6"/><Appearance><Material
      diffuseColor="0.8 0.2 0.3" specularColor="0.6 0.6 0.6" shininess="0.5"/></Appearance>
    </Shape></Transform>"""


def compare(doc, tessellation, w=201, h=151):
    scene = x3dtrace.loads(doc)
    ref = render_analytic(scene, w, h)
    ours = scene.render_result(w, h, tessellation=tessellation)
    shape = np.where(ours.tri >= 0, ours.frame.mesh.tri_shape[np.maximum(ours.tri, 0)], -1)
    inner = metrics.interior(np.where(shape == ref.shape, ref.shape, -1), margin=2)
    e = metrics.split_errors(x3dtrace.to_8bit(ours.color), ours.alpha,
                             x3dtrace.to_8bit(ref.color), ref.coverage, our_id=shape,
                             ref_id=ref.shape)
    interior = metrics.image_errors(x3dtrace.to_8bit(ours.color), x3dtrace.to_8bit(ref.color),
                                    inner, tolerance=1)
    return e, interior, inner


def test_fine_tessellation_approaches_the_reference():
    """Box, ellipsoid and Cylinder at 256 segments: within 1 level away from edges."""
    e, interior, inner = compare(PRIMITIVES.format(cone=""), 256)
    assert inner.sum() > 3000
    assert interior.max_abs <= 1, interior
    assert e.coverage_mismatch < 2e-3
    # … and it gets there: at 16 segments it is measurably worse.
    coarse, coarse_interior, _ = compare(PRIMITIVES.format(cone=""), 16)
    assert coarse_interior.max_abs > 2 and coarse.coverage_mismatch > e.coverage_mismatch


def test_fine_cone_approaches_the_reference():
    """As the other primitives do at 256 segments: within 1 level away from edges."""
    _, interior, inner = compare(PRIMITIVES.format(cone=CONE), 256)
    assert interior.max_abs <= 1, interior


def test_supersampled_reference_uses_the_same_samples():
    scene = x3dtrace.loads(SPHERE)
    ref = render_analytic(scene, 61, 61, spp=4)
    assert set(np.unique(ref.coverage)) <= {0.0, 0.25, 0.5, 0.75, 1.0}
    assert ((ref.coverage > 0) & (ref.coverage < 1)).any()
    ours = scene.render_result(61, 61, spp=4, tessellation=256)
    assert metrics.coverage_mismatch(ours.alpha, ref.coverage) < 1e-3
    one = render_analytic(scene, 61, 61, spp=1)
    full = (ref.coverage == 1) & (one.coverage == 1)
    assert np.abs(ref.color[full] - one.color[full]).max() < 0.05      # same surface, nearby


def test_other_geometry_is_rejected():
    doc = x3d("""<Shape><IndexedFaceSet coordIndex="0 1 2 -1">
      <Coordinate point="0 0 0 1 0 0 0 1 0"/></IndexedFaceSet></Shape>""")
    with pytest.raises(x3dtrace.X3DError, match="analytic reference.*IndexedFaceSet"):
        render_analytic(x3dtrace.loads(doc), 16, 16)


SHADOW_AND_GLASS = x3d("""
  <Viewpoint position="0 2.5 7" orientation="1 0 0 -0.35" fieldOfView="0.7"/>
  <NavigationInfo headlight="false"/>
  <DirectionalLight direction="-0.3 -1 -0.2" shadows="true" ambientIntensity="0.2"/>
  <Transform translation="0 -0.6 0">
    <Shape><Box size="6 0.2 4"/><Appearance><Material diffuseColor="0.8 0.8 0.7"/>
    </Appearance></Shape></Transform>
  <Transform translation="-0.9 0.6 0">
    <Shape><Sphere radius="0.7"/><Appearance><Material diffuseColor="0.9 0.3 0.2"/>
    </Appearance></Shape></Transform>
  <Transform translation="1.1 0.4 0.8">
    <Shape><Cylinder radius="0.5" height="1.2"/><Appearance><Material diffuseColor="0.2 0.4 0.9"
      transparency="0.6"/></Appearance></Shape></Transform>""", version="4.0")


def test_shadows_and_transparency_follow_the_tracer():
    """Exact shadow rays and front-to-back compositing agree with the tracer at fine
    tessellation, away from silhouettes and shadow edges (which move with the facets)."""
    scene = x3dtrace.loads(SHADOW_AND_GLASS)
    ref = render_analytic(scene, 201, 151)
    ours = scene.render_result(201, 151, tessellation=256)
    ours8, ref8 = x3dtrace.to_8bit(ours.color), x3dtrace.to_8bit(ref.color)
    shape = np.where(ours.tri >= 0, ours.frame.mesh.tri_shape[np.maximum(ours.tri, 0)], -1)
    inner = metrics.interior(np.where(shape == ref.shape, ref.shape, -1), margin=2)
    e = metrics.image_errors(ours8, ref8, inner, tolerance=1)
    assert e.fraction_over < 0.01 and e.mean_abs < 0.2, e
    floor = inner & (ref.shape == 0)
    shadowed = floor & (ref8.max(axis=-1) < 100)          # the sphere's shadow on the box
    assert shadowed.sum() > 100
    glass = inner & (ref.shape == 2)                       # the box seen through the glass
    assert glass.sum() > 300
    assert np.abs(ours8[glass].astype(int) - ref8[glass]).max() <= 2


def test_no_crack_along_the_seam():
    """From the centre of a two-sided Cylinder every ray meets it; at odd widths the
    centre column's rays lie exactly in the seam's plane x = 0."""
    scene = x3dtrace.loads(x3d('<Viewpoint position="0 0 0"/><Shape><Cylinder radius="3" '
                               'height="6" solid="false"/><Appearance><Material/></Appearance>'
                               '</Shape>'))
    assert render_analytic(scene, 41, 31).coverage.min() == 1.0
    assert scene.render_result(41, 31, tessellation=64).alpha.min() == 1.0
