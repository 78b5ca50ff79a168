"""``x3dtrace probe``: a pixel's terms, a field's value at t, and their errors.

Reference values:
* the seed cube (../shared/seed/lighting-and-animation-review.md, "Qual a cor do
  pixel?"), recomputed with the X3D lighting equation (X3D-NOTES 1.1) and exact
  N·H = 2/√5 = 0.894427… instead of the deck's 0.9: specular = (2/√5)^25.6 =
  0.0574846 (the issue quotes 0.0567, a slip: 0.894427^25.6 = 0.05748), total
  (0.6574846, 0.6574846, 0.0574846) → 8 bit (168, 168, 15);
* the seed spline (same deck, "Qual a posição … depois de 4 segundos?") and the
  worked check of X3D-NOTES 6.2: f = 0.5 (t = 4 s) → (0, 0, 0), f = 0.1 (t = 0.8 s)
  → (−4.25, 0, 0), f = 0.45 (t = 3.6 s) → (−0.5, −0.6875, 0).
"""

import json
import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace.animation.values import evaluate
from x3dtrace.cli import main
from x3dtrace.diagnostics.fields import event_log, probe_field
from x3dtrace.diagnostics.probe import prepare, probe_pixel, probe_setup

CUBE = str(SCENES / "cube.x3d")
SPLINE = str(SCENES / "spline.x3d")
N_DOT_H = 2 / math.sqrt(5)                      # H = (0, 0.8, 1.6)/|…| with N = (0, 0, 1)
SPECULAR = N_DOT_H ** 25.6                      # 128 · shininess 0.2


def run_json(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 0, err
    return json.loads(out)


def run_error(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# -- the seed cube, through the command line ------------------------------------------------
def test_seed_cube_centre_json(capsys):
    """151x101 puts pixel (75, 50)'s centre on the front face's centre (0, 0, 1)."""
    d = run_json(capsys, "probe", CUBE, "--pixel", "75", "50", "--size", "151x101", "--json")
    assert d["hit"] is True
    assert d["path"] == ["Transform", "Shape"] and d["geometry"] == "Box"
    # The hit distance comes from Embree in float32: at t = 9 one ulp is 9.5e-7, and
    # which side of 9 it rounds to depends on the CPU's code path (seen: 9 - 1 ulp).
    assert_allclose(d["point"], [0, 0, 1], atol=2e-6)
    assert_allclose(d["distance"], 9.0, atol=2e-6)           # eye at z = 10
    assert_allclose(d["normal"], [0, 0, 1], atol=1e-12)
    assert_allclose(d["view"], [0, 0, 1], atol=1e-12)
    assert d["lit"] is True and d["exponent"] == pytest.approx(25.6, abs=1e-12)
    [light] = d["lights"]
    assert light["kind"] == "directional" and light["in_scope"] is True
    assert_allclose(light["L"], [0, 0.8, 0.6], atol=1e-12)
    assert_allclose(light["n_dot_l"], 0.6, atol=1e-12)
    assert_allclose(light["n_dot_h"], N_DOT_H, atol=1e-12)
    assert_allclose(light["n_dot_h"], 0.894427, atol=1e-6)
    assert_allclose(light["factor"], 1.0, atol=0)
    assert_allclose(light["ambient"], [0, 0, 0], atol=1e-15)   # ambientIntensity 0
    assert_allclose(light["diffuse"], [0.6, 0.6, 0.0], atol=1e-12)
    assert_allclose(light["specular"], [SPECULAR] * 3, atol=1e-12)
    assert_allclose(light["specular"], [0.0575] * 3, atol=5e-5)
    assert_allclose(light["contribution"], [0.6 + SPECULAR, 0.6 + SPECULAR, SPECULAR],
                    atol=1e-12)
    assert_allclose(d["emissive"], [0, 0, 0], atol=0)
    assert_allclose(d["total"], [0.6574846, 0.6574846, 0.0574846], atol=1e-7)
    assert_allclose(d["clamped"], d["total"], atol=0)
    assert d["rgb8"] == [168, 168, 15]


def test_seed_cube_centre_text(capsys):
    assert main(["probe", CUBE, "--pixel", "75", "50", "--size", "151x101"]) == 0
    out = capsys.readouterr().out
    lines = {line.split("=")[0].strip(): line.rsplit("=", 1)[1].strip()
             for line in out.splitlines() if "=" in line}
    assert lines["N·L"] == "0.6"
    assert lines["N·H"] == "0.894427"
    assert lines["8 bit"].startswith("(168, 168, 15)")
    assert re.search(r"specular = I × O_S × \(N·H\)\^25\.6 +\= \(0\.0574846, ", out)
    assert "Transform > Shape: Box" in out


# -- the probe is the renderer -------------------------------------------------------------
def test_total_equals_the_rendered_pixel():
    """Every 3rd pixel of the demo scene (spot, point and directional lights, a
    two-sided IndexedFaceSet with colours, a scaled sphere, a sky gradient)."""
    scene = x3dtrace.load(SCENES / "demo.x3d")
    w, h = 48, 36
    image = scene.render(w, h, spp=1)
    setup = prepare(scene, w, h)
    shapes, misses = set(), 0
    for y in range(0, h, 3):
        for x in range(0, w, 3):
            p = probe_setup(setup, x, y)
            assert_array_equal(np.float32(p.total), image[y, x], err_msg=f"pixel {x}, {y}")
            assert p.rgb8 == tuple(x3dtrace.to_8bit(image)[y, x])
            if not p.hit:
                misses += 1
                assert_allclose(p.background, p.total, atol=0)
                continue
            shapes.add(p.shape_index)
            assert p.alpha == 1 and p.fog is None           # opaque, no Fog: total = I_rgb
            assert_allclose(p.fogged, p.total, atol=0)
            if p.lit:
                # The term-by-term breakdown sums to the kernel's I_rgb.
                terms = p.emissive + p.occlusion * sum(lt.contribution for lt in p.lights
                                                       if lt.in_scope)
                assert_allclose(terms, p.surface_color, rtol=0, atol=1e-12)
    assert misses > 0 and len(shapes) >= 4


def test_miss_reports_the_background():
    scene = x3dtrace.load(SCENES / "demo.x3d")
    p = probe_pixel(scene, 0, 0, 32, 24)                # top-left: sky
    assert not p.hit and p.shape_index is None
    assert_allclose(p.background, scene.render(32, 24)[0, 0], atol=1e-7)
    assert "background = " in p.text()


def test_unlit_shape():
    """No Material: the shape is unlit and white (X3D-NOTES 1.3)."""
    scene = x3dtrace.loads(x3d('<Viewpoint position="0 0 5"/><Shape><Box/></Shape>'))
    p = probe_pixel(scene, 16, 12, 33, 25)
    assert p.hit and not p.lit and p.lights == ()
    assert_allclose(p.total, [1, 1, 1], atol=0)
    assert "unlit" in p.text()


def test_light_out_of_scope():
    """A DirectionalLight lights its own group only (X3D-NOTES 1.5)."""
    body = ('<Viewpoint position="0 0 5"/><NavigationInfo headlight="false"/>'
            '<Group><DirectionalLight DEF="sol" direction="0 0 -1"/></Group>'
            '<Shape><Box/><Appearance><Material/></Appearance></Shape>')
    p = probe_pixel(x3dtrace.loads(x3d(body)), 16, 12, 33, 25)
    [light] = p.lights
    assert light.label == "DirectionalLight 'sol'" and not light.in_scope
    assert light.contribution is None
    assert_allclose(p.total, [0, 0, 0], atol=0)
    assert "not in this shape's scope" in p.text()


SHADOWS = x3d(
    '<Viewpoint position="0 0 8"/><NavigationInfo headlight="false"/>'
    '<Fog color="0.5 0.5 0.5" visibilityRange="30"/>'
    '<DirectionalLight direction="1 0 -1" shadows="true"/>'
    '<Transform translation="0 0 2"><Shape><Box size="1 1 1"/><Appearance>'
    '<Material diffuseColor="1 0 0" transparency="0.5"/></Appearance></Shape></Transform>'
    '<Shape><Box size="4 4 0.2"/><Appearance><Material diffuseColor="0 1 0"/></Appearance>'
    '</Shape>', version="4.0")


def test_shadow_fog_and_translucency():
    """A translucent (alpha 0.5) box in front of a wall, a shadow-casting light along
    (1, 0, −1), LINEAR fog of range 30.  Column 23 of 33 sees the wall at x ≈ 1.83,
    inside the box's shadow (x ∈ [0.9, 2]): the shadow ray crosses two faces of
    alpha 0.5, so 0.25 of the light arrives (integrator.shadow_visibility), and
    diffuse = OD·(N·L)·0.25 with N·L = cos 45°.  f0 = (30 − dV)/30 (X3D-NOTES 1.1)."""
    scene = x3dtrace.loads(SHADOWS)
    w, h = 33, 25
    image = scene.render(w, h)
    wall = probe_pixel(scene, 23, 12, w, h)
    assert wall.geometry == "Box" and wall.alpha == 1
    [light] = wall.lights
    assert_allclose(light.visibility, 0.25, atol=1e-12)
    assert_allclose(light.lit_share, 0.25, atol=1e-12)
    assert_allclose(light.diffuse, [0, 0.25 * math.sqrt(0.5), 0], atol=1e-12)
    assert_allclose(wall.fog, (30 - wall.distance) / 30, atol=1e-12)
    assert_allclose(wall.fogged, 0.5 * (1 - wall.fog) + wall.fog * wall.surface_color,
                    atol=1e-12)
    assert_array_equal(np.float32(wall.total), image[12, 23])
    assert "shadow: light let through" in wall.text() and "fog        f0 = " in wall.text()
    box = probe_pixel(scene, 16, 12, w, h)              # through the translucent box
    assert box.alpha == 0.5 and box.distance == pytest.approx(5.5, abs=1e-6)
    assert_array_equal(np.float32(box.total), image[12, 16])
    # composited: alpha·(its fogged colour) + (1 − alpha)·(what lies behind) ≠ its own colour
    assert not np.allclose(box.total, box.fogged)
    assert "alpha      0.5" in box.text()


# -- fields ------------------------------------------------------------------------------------
def test_spline_translation_at_4s(capsys):
    d = run_json(capsys, "probe", SPLINE, "--field", "esfera.translation", "--time", "4",
                 "--json")
    assert d["node"] == "esfera" and d["field"] == "translation"
    assert d["field_type"] == "SFVec3f" and d["changed"] is True
    assert_allclose(d["value"], [0, 0, 0], atol=1e-9)
    assert main(["probe", SPLINE, "--field", "esfera.translation", "--time", "4"]) == 0
    line = capsys.readouterr().out.strip()
    name, value = line.split(" = ")
    assert name == "esfera.translation"
    assert_allclose([float(v) for v in value.split()], [0, 0, 0], atol=1e-9)


@pytest.mark.parametrize("time, expected", [(0.8, (-4.25, 0, 0)), (2.4, (-2, 0, 0)),
                                            (3.6, (-0.5, -0.6875, 0)), (7.2, (4.25, 0, 0))])
def test_spline_worked_check(time, expected):
    p = probe_field(x3dtrace.load(SPLINE), "esfera.translation", time)
    assert_allclose(p.value, expected, atol=1e-9)


def test_events_and_aliases():
    scene = x3dtrace.load(SPLINE)
    assert_allclose(probe_field(scene, "relogio.fraction_changed", 4).value, 0.5, atol=1e-12)
    assert_allclose(probe_field(scene, "move.set_fraction", 3.6).value, 0.45, atol=1e-12)
    out = probe_field(scene, "move.value_changed", 3.6)
    assert out.event and out.access == "outputOnly"
    assert_allclose(out.value, (-0.5, -0.6875, 0), atol=1e-9)
    alias = probe_field(scene, "esfera.translation_changed", 3.6)
    assert alias.field == "translation" and not alias.event
    assert_allclose(alias.value, out.value, atol=0)
    loaded = probe_field(scene, "move.keyValue", 4)
    assert not loaded.changed
    assert loaded.text().startswith("move.keyValue = -5 -1 0, -3 1 0, ")
    assert probe_field(scene, "relogio.loop", 4).text() == "relogio.loop = TRUE\n"


def test_event_before_start_is_reported_absent():
    body = ('<TimeSensor DEF="t" cycleInterval="2" startTime="10"/>'
            '<ScalarInterpolator DEF="s" key="0 1" keyValue="0 1"/>'
            '<ROUTE fromNode="t" fromField="fraction_changed" toNode="s" toField="set_fraction"/>')
    p = probe_field(x3dtrace.loads(x3d(body)), "s.value_changed", 1.0)
    assert p.value is None and "no event at t = 1 s" in p.text()


def test_event_log_agrees_with_the_cascade():
    """probe's record of the events holds the same stored values as animate.evaluate."""
    body = ('<TimeSensor DEF="clock" cycleInterval="3" loop="true"/>'
            '<ColorInterpolator DEF="c" key="0 1" keyValue="1 0 0  0 0 1"/>'
            '<OrientationInterpolator DEF="o" key="0 1" keyValue="0 1 0 0  0 1 0 3"/>'
            '<Transform DEF="T"><Shape><Box/><Appearance>'
            '<Material DEF="M"/></Appearance></Shape></Transform>'
            '<ROUTE fromNode="clock" fromField="fraction_changed" toNode="c" '
            'toField="set_fraction"/>'
            '<ROUTE fromNode="clock" fromField="fraction_changed" toNode="o" '
            'toField="set_fraction"/>'
            '<ROUTE fromNode="c" fromField="value_changed" toNode="M" toField="diffuseColor"/>'
            '<ROUTE fromNode="o" fromField="value_changed" toNode="T" toField="rotation"/>')
    scene = x3dtrace.loads(x3d(body))
    for t in (0.0, 0.7, 2.2):
        values = evaluate(scene.graph, t)
        log = event_log(scene.graph, t)
        changed = dict(values.changed_items())
        assert len(changed) == 2
        for key, value in changed.items():
            assert_allclose(log[key], value, atol=0)


# -- errors: one line, exit 2 -------------------------------------------------------------------
def test_unknown_def_names_the_available_ones(capsys):
    line = run_error(capsys, "probe", SPLINE, "--field", "esferas.translation")
    assert "'esferas'" in line and "esfera, move, relogio" in line


def test_unknown_field_names_the_fields(capsys):
    line = run_error(capsys, "probe", SPLINE, "--field", "esfera.translate", "--time", "4")
    assert "Transform 'esfera'.translate" in line and "translation" in line and "scale" in line


def test_not_def_dot_field(capsys):
    assert "DEF.field" in run_error(capsys, "probe", SPLINE, "--field", "esfera")


def test_pixel_outside_the_image(capsys):
    line = run_error(capsys, "probe", CUBE, "--pixel", "151", "0", "--size", "151x101")
    assert "outside the 151x101 image" in line


def test_pixel_probe_is_spp_1(capsys):
    assert "spp 1" in run_error(capsys, "probe", CUBE, "--pixel", "1", "1", "--spp", "4")


def test_output_needs_pass(capsys):
    assert "--pass" in run_error(capsys, "probe", CUBE, "--pixel", "1", "1", "-o", "x.png")
