"""Viewpoint choice by index and the camera overrides (issue #15 item 3), against the
pinhole projection computed here from the X3D Viewpoint definition.

The reference, written from ISO/IEC 19775-1 23.4.5 (Viewpoint) and nothing in
x3dtrace: the camera sits at ``position`` looking along its local −Z with +Y up,
turned by ``orientation`` (axis-angle, right-handed: Rodrigues' formula); a world
point P has camera coordinates c = Rᵀ(P − E); ``fieldOfView`` is the angle the
*smaller* image side spans, so with t = tan(fov/2) the visible half extents at depth
1 are (t·w/h, t) for a landscape image and (t, t·h/w) for a portrait one; pixel
(0, 0) is the top-left one.  With a look-at target T the view direction is
f = (T − E)/|T − E| and the up the viewpoint's up u0 made perpendicular to it:
right = f × u0 / |f × u0|, up = right × f (the rule x3dtrace documents).

Each scene is one small white emissive sphere (headlight off, black background), so a
pixel is ~1 where its centre ray meets the sphere and exactly 0 elsewhere.
"""

import json
import math

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.cli import main
from x3dtrace.options import CameraOverride

W, H = 64, 48
RADIUS = 0.3
SPHERE_AT = np.array([1.0, 0.5, -2.0])
#: The scene's viewpoints: DEF, description, position, orientation, fov.
VIEWS = [("front", "Front", (0.0, 0.0, 10.0), (0.0, 0.0, 1.0, 0.0), 0.6),
         ("askew", "2", (6.0, 3.0, 4.0), (-0.02, 0.78, 0.63, 1.08), 0.9),
         (None, "", (-4.0, 1.0, 3.0), (0.0, 1.0, 0.0, -0.9), 0.7)]


def rodrigues(axis_angle) -> np.ndarray:
    """(3, 3) right-handed rotation about a unit axis (the X3D SFRotation)."""
    axis = np.asarray(axis_angle[:3], float)
    k = axis / np.linalg.norm(axis)
    a = axis_angle[3]
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * kx @ kx


def look_at_basis(eye, target, up0) -> np.ndarray:
    """Columns right, up, backward of a camera at ``eye`` facing ``target``."""
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    right = np.cross(f, up0)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(right, f), -f], axis=1)


def project(point, eye, basis, fov, width=W, height=H) -> tuple[float, float]:
    """Pixel coordinates (x right, y down, from the top-left corner) of a world point."""
    c = basis.T @ (np.asarray(point, float) - eye)
    depth = -c[2]
    assert depth > 0, "the point is behind the camera: a bad test case"
    t = math.tan(fov / 2)
    hx, hy = (t * width / height, t) if width >= height else (t, t * height / width)
    return (c[0] / (depth * hx) + 1) * width / 2, (1 - c[1] / (depth * hy)) * height / 2


def sphere_scene(views=VIEWS, wrap: str | None = None, sphere_at=SPHERE_AT) -> str:
    viewpoints = "".join(
        f'<Viewpoint {f"DEF={name!r} " if name else ""}description="{desc}" '
        f'position="{" ".join(map(str, pos))}" orientation="{" ".join(map(str, rot))}" '
        f'fieldOfView="{fov}"/>' for name, desc, pos, rot, fov in views)
    if wrap is not None:
        viewpoints = f"<Transform {wrap}>{viewpoints}</Transform>"
    return x3d(f'<NavigationInfo headlight="false"/>{viewpoints}'
               f'<Transform translation="{" ".join(map(str, sphere_at))}"><Shape>'
               '<Appearance><Material diffuseColor="0 0 0" specularColor="0 0 0" '
               f'emissiveColor="1 1 1"/></Appearance><Sphere radius="{RADIUS}"/></Shape>'
               "</Transform>")


@pytest.fixture(scope="module")
def scene():
    return x3dtrace.loads(sphere_scene())


def assert_sphere_at(image, px, py):
    """The pixel holding the projected centre is lit; one well away from it is not;
    and the lit pixels' centroid is within a pixel of the projection."""
    assert 0 <= px < image.shape[1] and 0 <= py < image.shape[0], (px, py)
    assert image[int(py), int(px)].min() > 0.5, (px, py)
    far = (int(px + image.shape[1] / 2) % image.shape[1], int(py + image.shape[0] / 2)
           % image.shape[0])
    assert image[far[1], far[0]].max() == 0.0
    lit_y, lit_x = np.nonzero(image.max(axis=-1) > 0.5)
    assert abs(lit_x.mean() + 0.5 - px) < 1.0 and abs(lit_y.mean() + 0.5 - py) < 1.0


def view(index):
    _, _, pos, rot, fov = VIEWS[index]
    return np.array(pos, float), rodrigues(rot), fov


# -- choosing a viewpoint -----------------------------------------------------------------------
@pytest.mark.parametrize("index", [0, 1, 2])
def test_each_viewpoint_by_index_puts_the_sphere_where_the_projection_says(scene, index):
    eye, basis, fov = view(index)
    image = scene.render(W, H, viewpoint=index)
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, fov))
    if index != 2:                                   # "2" is viewpoint 1's description
        np.testing.assert_array_equal(image, scene.render(W, H, viewpoint=str(index)))


def test_a_name_wins_over_an_index(scene):
    """Viewpoint 1's description is "2": "2" names it; the int 2 is the third."""
    np.testing.assert_array_equal(scene.render(W, H, viewpoint="2"),
                                  scene.render(W, H, viewpoint=1))
    np.testing.assert_array_equal(scene.render(W, H, viewpoint="askew"),
                                  scene.render(W, H, viewpoint=1))
    assert not np.array_equal(scene.render(W, H, viewpoint=2), scene.render(W, H, viewpoint=1))


def test_an_index_out_of_range_lists_the_viewpoints(scene):
    with pytest.raises(X3DError, match=r"no viewpoint 3 \(have: 0 'front', 1 'askew', 2 "
                                       r"\(no DEF or description\)\)"):
        scene.render(W, H, viewpoint=3)
    with pytest.raises(X3DError, match="no viewpoint named 'nope'"):
        scene.render(W, H, viewpoint="nope")


# -- the overrides --------------------------------------------------------------------------------
def test_position_keeps_the_viewpoints_orientation_and_fov(scene):
    _, basis, fov = view(1)
    eye = np.array([5.0, 2.0, 5.0])
    image = scene.render(W, H, viewpoint=1, camera=CameraOverride(position=tuple(eye)))
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, fov))


def test_orientation_replaces_the_viewpoints(scene):
    eye, _, fov = view(0)
    rot = (0.2, 1.0, 0.0, 0.25)
    image = scene.render(W, H, camera={"orientation": rot})
    assert_sphere_at(image, *project(SPHERE_AT, eye, rodrigues(rot), fov))


@pytest.mark.parametrize("size", [(W, H), (H, W)], ids=["landscape", "portrait"])
def test_fov_spans_the_smaller_side(scene, size):
    eye, basis, _ = view(0)
    image = scene.render(*size, camera={"fov": 0.35})
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, 0.35, *size))


def test_look_at_from_a_position_uses_the_viewpoints_up(scene):
    _, vp_basis, fov = view(1)
    eye, target = np.array([-3.0, 4.0, 6.0]), np.array([0.5, 0.0, -1.0])   # not the sphere
    image = scene.render(W, H, viewpoint=1,
                         camera={"position": tuple(eye), "look_at": tuple(target)})
    basis = look_at_basis(eye, target, vp_basis[:, 1])
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, fov))


def test_look_at_alone_turns_the_viewpoint_on_its_eye(scene):
    eye, vp_basis, _ = view(2)
    target = np.array([1.5, 0.0, -2.5])
    image = scene.render(W, H, viewpoint=2, camera={"look_at": tuple(target), "fov": 0.5})
    basis = look_at_basis(eye, target, vp_basis[:, 1])
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, 0.5))


def test_look_at_straight_down_takes_the_old_view_direction_as_up():
    """Looking along the viewpoint's up, "up" on screen is its old forward (−Z here)."""
    scene = x3dtrace.loads(sphere_scene(views=[], sphere_at=(0.6, 0.0, -0.4)))
    eye, target = np.array([0.0, 8.0, 0.0]), np.zeros(3)
    image = scene.render(W, H, camera={"position": tuple(eye), "look_at": tuple(target)})
    basis = look_at_basis(eye, target, np.array([0.0, 0.0, -1.0]))
    px, py = project((0.6, 0.0, -0.4), eye, basis, math.pi / 4)
    assert px > W / 2 and py < H / 2                 # +X to the right, −Z up the screen
    assert_sphere_at(image, px, py)


def test_overrides_are_in_world_coordinates_whatever_transform_holds_the_viewpoint():
    wrap = 'translation="2 0 1" rotation="0 1 0 0.4"'
    scene = x3dtrace.loads(sphere_scene(views=VIEWS[:1], wrap=wrap))
    group = rodrigues((0, 1, 0, 0.4))
    eye0 = np.array([2.0, 0.0, 1.0]) + group @ np.array(VIEWS[0][2])
    assert_sphere_at(scene.render(W, H), *project(SPHERE_AT, eye0, group, 0.6))
    eye = np.array([3.0, 1.0, 7.0])                  # a world point: the group's turn stays
    image = scene.render(W, H, camera={"position": tuple(eye)})
    assert_sphere_at(image, *project(SPHERE_AT, eye, group, 0.6))
    (info,) = scene.viewpoints
    np.testing.assert_allclose(info.world_position, eye0, atol=1e-12)
    np.testing.assert_allclose(rodrigues(info.world_orientation), group, atol=1e-12)


def test_without_a_viewpoint_the_default_view_is_overridden_with_plus_y_up():
    scene = x3dtrace.loads(sphere_scene(views=[]))
    eye, target = np.array([2.0, 1.0, 6.0]), np.array([0.0, 0.0, -1.0])
    image = scene.render(W, H, camera={"position": tuple(eye), "look_at": tuple(target)})
    basis = look_at_basis(eye, target, np.array([0.0, 1.0, 0.0]))
    assert_sphere_at(image, *project(SPHERE_AT, eye, basis, math.pi / 4))


def test_straighten_horizon_applies_after_the_override(scene):
    """A rolled orientation with straighten_horizon renders as the unrolled view."""
    eye, _, fov = view(0)
    rolled = {"orientation": (0, 0, 1, 0.5)}            # roll only: still looking along −Z
    assert_sphere_at(scene.render(W, H, camera=rolled),
                     *project(SPHERE_AT, eye, rodrigues(rolled["orientation"]), fov))
    assert_sphere_at(scene.render(W, H, camera=rolled, straighten_horizon=True),
                     *project(SPHERE_AT, eye, np.eye(3), fov))


# -- bad values -------------------------------------------------------------------------------------
@pytest.mark.parametrize("camera, message", [
    ({"orientation": (0, 1, 0, 1), "look_at": (0, 0, 0)}, "give one of them"),
    ({"position": (1, 2, 3), "look_at": (1, 2, 3)}, "names no direction"),
    ({"orientation": (0, 0, 0, 1)}, "non-zero axis"),
    ({"fov": 3.5}, "between 0 and π"),
    ({"position": (0, float("nan"), 0)}, "finite"),
    ({"look_at": (1, 2)}, "3 finite numbers"),
])
def test_bad_overrides_are_one_line_errors(scene, camera, message):
    with pytest.raises(X3DError, match=message):
        scene.render(W, H, camera=camera)


def test_look_at_the_viewpoints_own_eye_is_an_error(scene):
    with pytest.raises(X3DError, match="names no direction"):
        scene.render(W, H, camera={"look_at": VIEWS[0][2]})


def test_fov_on_an_ortho_viewpoint_is_an_error():
    scene = x3dtrace.loads(x3d('<OrthoViewpoint DEF="o" fieldOfView="-2 -2 2 2"/>'
                               '<Shape><Box/></Shape>'))
    with pytest.raises(X3DError, match="OrthoViewpoint's view is an extent"):
        scene.render(8, 8, camera={"fov": 0.5})
    scene.render(8, 8, camera={"position": (0, 0, 5)})       # the others apply


# -- Scene.viewpoints and the CLI -----------------------------------------------------------------
def test_scene_viewpoints_list_every_viewpoint_with_its_fields(scene):
    infos = scene.viewpoints
    assert [(v.index, v.type, v.def_name, v.description) for v in infos] == [
        (0, "Viewpoint", "front", "Front"), (1, "Viewpoint", "askew", "2"),
        (2, "Viewpoint", "", "")]
    for info, (_, _, pos, rot, fov) in zip(infos, VIEWS):
        assert info.position == pos and info.orientation == rot and info.field_of_view == fov
        np.testing.assert_allclose(info.world_position, pos)
        np.testing.assert_allclose(rodrigues(info.world_orientation), rodrigues(rot),
                                   atol=1e-12)
    assert [v.bound for v in infos] == [True, False, False]


def test_ortho_viewpoints_are_listed_with_their_extent():
    scene = x3dtrace.loads(x3d('<Viewpoint/><OrthoViewpoint DEF="o" fieldOfView="-2 -1 2 1"/>'))
    infos = scene.viewpoints
    assert [v.type for v in infos] == ["Viewpoint", "OrthoViewpoint"]
    assert infos[1].field_of_view == (-2.0, -1.0, 2.0, 1.0)
    assert infos[0].position == (0.0, 0.0, 10.0)            # the X3D default


def test_cli_viewpoints_and_camera_flags(tmp_path, capsys):
    path = tmp_path / "s.x3d"
    path.write_text(sphere_scene())
    assert main(["viewpoints", str(path), "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [v["index"] for v in listing["viewpoints"]] == [0, 1, 2]
    assert listing["viewpoints"][1]["def_name"] == "askew"
    assert listing["viewpoints"][1]["field_of_view"] == 0.9
    assert main(["viewpoints", str(path)]) == 0
    text = capsys.readouterr().out
    assert "*  0  Viewpoint (DEF front, description 'Front')" in text
    assert "   2  Viewpoint (no DEF)" in text

    out = tmp_path / "r.png"
    eye, target = (-3.0, 4.0, 6.0), (0.5, 0.0, -1.0)
    assert main(["render", str(path), "-o", str(out), "--size", f"{W}x{H}", "--spp", "1",
                 "--viewpoint", "1", "--camera-position", *map(str, eye),
                 "--look-at", *map(str, target), "--fov", "0.8"]) == 0
    image = np.asarray(Image.open(out).convert("RGB")).astype(float) / 255
    basis = look_at_basis(np.array(eye), target, view(1)[1][:, 1])
    assert_sphere_at(image, *project(SPHERE_AT, np.array(eye), basis, 0.8))


def test_cli_refuses_orientation_with_look_at(tmp_path, capsys):
    path = tmp_path / "s.x3d"
    path.write_text(sphere_scene())
    assert main(["render", str(path), "-o", str(tmp_path / "r.png"), "--size", "8x6",
                 "--camera-orientation", "0", "1", "0", "1", "--look-at", "0", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "give one of them" in err and err.count("\n") == 1


def test_probe_follows_the_overridden_camera(tmp_path, capsys):
    """probe --pixel takes the same camera flags: its ray starts at the overriding eye
    and passes through the pixel's centre as the reference projection places it."""
    path = tmp_path / "s.x3d"
    path.write_text(sphere_scene())
    eye, target, fov = np.array([-3.0, 4.0, 6.0]), (0.5, 0.0, -1.0), 0.8
    basis = look_at_basis(eye, target, view(1)[1][:, 1])
    px, py = project(SPHERE_AT, eye, basis, fov)
    i, j = int(px), int(py)
    assert main(["probe", str(path), "--pixel", str(i), str(j), "--size", f"{W}x{H}",
                 "--viewpoint", "askew", "--camera-position", *map(str, eye),
                 "--look-at", *map(str, target), "--fov", str(fov), "--json"]) == 0
    probe = json.loads(capsys.readouterr().out)
    assert probe["hit"] is True and probe["geometry"] == "Sphere"
    np.testing.assert_allclose(probe["origin"], eye, atol=1e-12)
    t = math.tan(fov / 2)
    local = np.array([(2 * (i + 0.5) / W - 1) * t * W / H, (1 - 2 * (j + 0.5) / H) * t, -1.0])
    expected = basis @ local
    np.testing.assert_allclose(probe["direction"], expected / np.linalg.norm(expected),
                               atol=1e-6)
