"""Render passes against an analytic sphere, and the files ``probe --pass`` writes.

Reference: a unit Sphere seen from (0, 0, 3) with the default fieldOfView π/4.
The primary rays are built here from X3D-NOTES section 4 (fov on the smaller
side, d = F + (2(i+½)/W − 1)·tan(fovX/2)·R + (1 − 2(j+½)/H)·tan(fovY/2)·U) and
intersected with the sphere in closed form, independently of x3dtrace's camera.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from PIL import Image

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.cli import main
from x3dtrace.commands import probe as probe_command
from x3dtrace.diagnostics.passes import KINDS, render_pass, render_passes, visualise
from x3dtrace.model.errors import X3DError

W, H = 64, 48
SPHERE = x3d('<Viewpoint position="0 0 3"/><NavigationInfo headlight="false"/>'
             '<Shape><Sphere/><Appearance><Material/></Appearance></Shape>')


def analytic_sphere():
    """(hit (H, W) bool, t (H, W), unit directions (H, W, 3), points (H, W, 3))."""
    j, i = np.mgrid[0:H, 0:W].astype(np.float64)
    ty = math.tan(math.pi / 8)                     # fovY = π/4 on the smaller side (H)
    tx = ty * W / H
    d = np.stack([(2 * (i + 0.5) / W - 1) * tx, (1 - 2 * (j + 0.5) / H) * ty,
                  -np.ones_like(i)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, 0.0, 3.0])
    # |eye + t·d|² = 1  →  t² + 2(d·eye)t + |eye|² − 1 = 0
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc >= 0
    t = np.where(hit, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    points = eye + np.where(hit, t, 0.0)[..., None] * d
    return hit, t, d, points


def erode(mask, k, outside=False):
    """Pixels whose 3×3 neighbourhood, k times over, lies in ``mask``."""
    out = mask.copy()
    for _ in range(k):
        q = np.pad(out, 1, constant_values=outside)
        out = np.logical_and.reduce([q[1 + dy:q.shape[0] - 1 + dy, 1 + dx:q.shape[1] - 1 + dx]
                                     for dy in (-1, 0, 1) for dx in (-1, 0, 1)])
    return out


@pytest.fixture(scope="module")
def sphere():
    scene = x3dtrace.loads(SPHERE)
    return scene, render_passes(scene, W, H)


def test_kinds_match_the_command():
    assert probe_command.KINDS == KINDS


def test_normal_pass_is_the_analytic_normal(sphere):
    """(N+1)/2 within one 8-bit level at pixels 2 px or more inside the silhouette,
    where N = P for the unit sphere (the tessellation keeps the normal error
    under one level, docs/computing.md, "Tessellation")."""
    _, passes = sphere
    hit, _, _, points = analytic_sphere()
    inner = erode(hit, 2)
    assert inner.sum() > 500
    expected = x3dtrace.to_8bit((points + 1) / 2).astype(np.int16)
    got = x3dtrace.to_8bit(passes.normal).astype(np.int16)
    assert np.abs(got - expected)[inner].max() <= 1
    assert_allclose(passes.normal[~passes.hit], 0.0, atol=0)          # background 0


def test_depth_position_and_id(sphere):
    """Facets lie inside the sphere by at most 1 − cos(2π/n) (n segments, the
    grid's angular step), which a ray at incidence θ sees stretched by 1/cos θ."""
    _, passes = sphere
    hit, t, d, points = analytic_sphere()
    inner, outer = erode(hit, 2), erode(~hit, 2, outside=True)
    n = passes.frame.shapes[0].segments
    sag = 1 - math.cos(2 * math.pi / n)
    cos_incidence = -np.einsum("...i,...i", d, points)
    assert np.all(np.abs(passes.depth[inner] - t[inner]) <= sag / cos_incidence[inner])
    assert np.all(np.isinf(passes.depth[~passes.hit]))
    radius = np.linalg.norm(passes.position[passes.hit], axis=-1)
    assert np.all((radius >= 1 - sag) & (radius <= 1 + 1e-6))
    # position = eye + depth·d (d here float64, the renderer's float32: 1e-6)
    rebuilt = np.array([0, 0, 3.0]) + passes.depth[..., None] * d
    assert_allclose(passes.position[passes.hit], rebuilt[passes.hit], atol=1e-6)
    assert passes.id.dtype == np.int32
    assert np.all(passes.id[inner] == 0) and np.all(passes.id[outer] == -1)
    assert_array_equal(passes.id >= 0, passes.hit)


def test_uv_pass_is_the_standard_mapping(sphere):
    """s = ½ + atan2(x, z)/(2π), t = 1 − acos(y)/π (X3D-NOTES 2), to a quarter of
    one grid cell (1/(4n)); the seam (x = 0, z < 0) faces away from the camera."""
    _, passes = sphere
    hit, _, _, p = analytic_sphere()
    inner = erode(hit, 2)
    n = passes.frame.shapes[0].segments
    s = 0.5 + np.arctan2(p[..., 0], p[..., 2]) / (2 * math.pi)
    t = 1 - np.arccos(np.clip(p[..., 1], -1, 1)) / math.pi
    assert passes.uv_valid[inner].all()
    assert_allclose(passes.uv[inner], np.stack([s, t], -1)[inner], rtol=0, atol=1 / (4 * n))
    assert_array_equal(passes.mask("uv"), passes.uv_valid)


def test_uv_default_is_the_bounding_box_mapping():
    """An IndexedFaceSet without TextureCoordinate maps its local bounding box
    (X3D-NOTES 2): S runs 0→1 along the longest side (x, 4 wide), T 0→2/4 along
    the second (y, 2 high), so (s, t) = ((x + 2)/4, (y + 1)/4)."""
    body = ('<Viewpoint position="0 0 5"/><Shape><Appearance><Material/></Appearance>'
            '<IndexedFaceSet coordIndex="0 1 2 3 -1">'
            '<Coordinate point="-2 -1 0  2 -1 0  2 1 0  -2 1 0"/></IndexedFaceSet></Shape>')
    passes = render_passes(x3dtrace.loads(x3d(body)), 24, 16)
    hit = passes.hit
    assert hit.sum() > 100 and not hit.all()
    assert_array_equal(passes.uv_valid, hit)
    p = passes.position[hit]
    # Embree's barycentrics are float32 (spacing 6e-8 near 1): atol 1e-6.
    assert_allclose(passes.uv[hit], np.stack([(p[:, 0] + 2) / 4, (p[:, 1] + 1) / 4], -1),
                    rtol=0, atol=1e-6)
    assert_allclose(passes.uv[~hit], 0.0, atol=0)


def test_color_pass_is_the_render(sphere):
    scene, _ = sphere
    assert_array_equal(render_pass(scene, W, H, "color"), scene.render(W, H, spp=1))
    assert_array_equal(render_pass(scene, 16, 12, "color", spp=4), scene.render(16, 12, spp=4))


def test_render_pass_matches_render_passes(sphere):
    scene, passes = sphere
    assert_array_equal(render_pass(scene, W, H, "normal"), passes.normal)
    with pytest.raises(X3DError, match="unknown pass 'albedo'"):
        render_pass(scene, W, H, "albedo")


def test_orthographic_depth_is_from_the_viewpoint_plane():
    """OrthoViewpoint at z = 10, Box front face at z = 1: depth 9 everywhere on it."""
    body = ('<OrthoViewpoint position="0 0 10" fieldOfView="-2 -2 2 2"/>'
            '<Shape><Box/><Appearance><Material/></Appearance></Shape>')
    passes = render_passes(x3dtrace.loads(x3d(body)), 20, 20)
    assert passes.hit.sum() == 100                      # the middle half: 10×10 pixels
    assert_allclose(passes.depth[passes.hit], 9.0, atol=1e-6)
    assert_allclose(passes.normal[passes.hit], [[0.5, 0.5, 1.0]] * 100, atol=1e-12)


def test_two_shapes_two_ids():
    body = ('<Viewpoint position="0 0 6"/>'
            '<Transform translation="-1.2 0 0"><Shape><Box/></Shape></Transform>'
            '<Transform translation="1.2 0 0"><Shape><Box/></Shape></Transform>')
    passes = render_passes(x3dtrace.loads(x3d(body)), 40, 20)
    # Pixel columns 11 and 28 look at x = ∓1.76 on the boxes' front faces (z = 1).
    assert passes.id[10, 11] == 0 and passes.id[10, 28] == 1 and passes.id[0, 20] == -1
    picture = visualise("id", passes.id)
    assert tuple(picture[0, 20]) == (0, 0, 0)
    assert tuple(picture[10, 11]) != tuple(picture[10, 28])


# -- probe --pass on the command line ---------------------------------------------------------
def test_cli_writes_png_and_npy(tmp_path, capsys):
    out = tmp_path / "normal.png"
    assert main(["probe", str(SCENES / "demo.x3d"), "--pass", "normal", "--size", "32x24",
                 "-o", str(out)]) == 0
    assert "normal.npy" in capsys.readouterr().out
    values = np.load(tmp_path / "normal.npy")
    assert values.shape == (24, 32, 3) and values.dtype == np.float64
    assert_array_equal(values, render_pass(x3dtrace.load(SCENES / "demo.x3d"), 32, 24,
                                           "normal"))
    with Image.open(out) as im:
        assert_array_equal(np.asarray(im.convert("RGB")), x3dtrace.to_8bit(values))


@pytest.mark.parametrize("kind", ["position", "uv"])
def test_cli_writes_the_mask(tmp_path, kind):
    out = tmp_path / f"{kind}.png"
    assert main(["probe", str(SCENES / "demo.x3d"), "--pass", kind, "--size", "32x24",
                 "-o", str(out)]) == 0
    passes = render_passes(x3dtrace.load(SCENES / "demo.x3d"), 32, 24)
    mask = np.load(tmp_path / f"{kind}.mask.npy")
    assert mask.dtype == bool
    assert_array_equal(mask, passes.mask(kind))
    assert_array_equal(np.load(tmp_path / f"{kind}.npy"), passes.values(kind))
    with Image.open(out) as im:
        assert im.mode == "RGBA"
        assert_array_equal(np.asarray(im)[..., 3] == 255, mask)


def test_cli_depth_and_id_files(tmp_path):
    for kind, dtype in (("depth", np.float64), ("id", np.int32), ("color", np.float32)):
        out = tmp_path / f"{kind}.png"
        assert main(["probe", str(SCENES / "cube.x3d"), "--pass", kind, "--size", "16x12",
                     "-o", str(out)]) == 0
        values = np.load(tmp_path / f"{kind}.npy")
        assert values.dtype == dtype and values.shape[:2] == (12, 16)
    depth = np.load(tmp_path / "depth.npy")
    assert np.isinf(depth[0, 0]) and np.isfinite(depth[6, 8])
