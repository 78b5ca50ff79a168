"""IMPORT/EXPORT across Inline files (ISO/IEC 19775-1 4.4.6) and gzipped scene files."""

import gzip

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.animation.values import evaluate

LAMP = x3d('<Transform DEF="Arm"><Shape><Appearance><Material DEF="Glass" '
           'diffuseColor="1 0 0"/></Appearance><Box/></Shape></Transform>'
           '<EXPORT localDEF="Arm" AS="LampArm"/><EXPORT localDEF="Glass"/>')


def main_scene(imports: str) -> str:
    return x3d('<Inline DEF="Lamp" url=\'"lamp.x3d"\'/>' + imports +
               '<TimeSensor DEF="Clock" cycleInterval="2" loop="true"/>'
               '<PositionInterpolator DEF="Move" key="0 1" keyValue="0 0 0 4 0 0"/>'
               '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="Move" '
               'toField="set_fraction"/>'
               '<ROUTE fromNode="Move" fromField="value_changed" toNode="Arm" '
               'toField="set_translation"/>')


def test_route_into_an_inline_file_through_import(tmp_path):
    (tmp_path / "lamp.x3d").write_text(LAMP)
    scene = x3dtrace.loads(main_scene(
        '<IMPORT inlineDEF="Lamp" importedDEF="LampArm" AS="Arm"/>'), base_dir=tmp_path)
    arm = scene.graph.defs.get("Arm") or next(
        n for n in scene.graph.walk() if n.def_name == "Arm")
    # fraction 0.5 at t = 1 (cycle 2 s): halfway along the interpolator, (2, 0, 0).
    assert_allclose(evaluate(scene.graph, 1.0).get(arm, "translation"), [2, 0, 0])
    image = scene.render(64, 48, time=1.0)
    ys, xs = np.nonzero(image[..., 0] > 0.1)
    assert xs.mean() > 32 + 5                        # the box moved right of the centre


def test_import_names_missing_exports_and_inlines(tmp_path):
    (tmp_path / "lamp.x3d").write_text(LAMP)
    # An IMPORT that finds nothing is a warning, and so are the ROUTEs through it.
    with pytest.warns(x3dtrace.X3DWarning) as record:
        x3dtrace.loads(main_scene('<IMPORT inlineDEF="Lamp" importedDEF="Arm"/>'),
                       base_dir=tmp_path)
    messages = [str(w.message) for w in record]
    assert any("IMPORT.importedDEF: Inline 'Lamp' exports no 'Arm'" in m for m in messages)
    assert any("ROUTE Move.value_changed TO Arm.set_translation ignored" in m for m in messages)
    with pytest.raises(X3DError, match=r"<string>:1: IMPORT\.inlineDEF: IMPORT inlineDEF "
                                       r"'House' names no Inline"):
        x3dtrace.loads(main_scene('<IMPORT inlineDEF="House" importedDEF="LampArm"/>'),
                       base_dir=tmp_path)
    (tmp_path / "bad.x3d").write_text(x3d('<EXPORT localDEF="Nothing"/>'))
    with pytest.raises(X3DError, match="EXPORT localDEF 'Nothing' names no DEF"):
        x3dtrace.load(tmp_path / "bad.x3d")


def test_classic_import_export(tmp_path):
    (tmp_path / "lamp.x3dv").write_text(
        "#X3D V3.3 utf8\nDEF Arm Transform { children Shape { geometry Box {} } }\n"
        "EXPORT Arm AS LampArm\n")
    (tmp_path / "main.x3dv").write_text(
        '#X3D V3.3 utf8\nDEF Lamp Inline { url "lamp.x3dv" }\n'
        "IMPORT Lamp.LampArm AS Arm\n"
        "DEF Clock TimeSensor { cycleInterval 2 loop TRUE }\n"
        "DEF Move PositionInterpolator { key [0 1] keyValue [0 0 0, 0 4 0] }\n"
        "ROUTE Clock.fraction_changed TO Move.set_fraction\n"
        "ROUTE Move.value_changed TO Arm.set_translation\n")
    scene = x3dtrace.load(tmp_path / "main.x3dv")
    arm = next(n for n in scene.graph.walk() if n.def_name == "Arm")
    assert_allclose(evaluate(scene.graph, 0.5).get(arm, "translation"), [0, 1, 0])


@pytest.mark.parametrize("name", ["cube.x3dz", "cube.x3d.gz", "cube.x3dvz", "cube.wrz"])
def test_gzipped_scenes_render_like_the_plain_ones(name, tmp_path):
    from tests.conftest import SCENES
    source = SCENES / ("cube.x3dv" if "x3dv" in name else "cube.wrl" if "wrz" in name
                       else "cube.x3d")
    (tmp_path / name).write_bytes(gzip.compress(source.read_bytes()))
    plain = x3dtrace.load(source).render(40, 30)
    packed = x3dtrace.load(tmp_path / name).render(40, 30)
    assert_allclose(packed, plain, rtol=0, atol=0)
    assert plain.max() > 0


def test_gzip_bomb_and_corrupt_gzip_are_errors(tmp_path):
    bomb = tmp_path / "bomb.x3dz"
    bomb.write_bytes(gzip.compress(b" " * (8 << 20)))          # 8 MiB of spaces, ~8 KiB packed
    with pytest.raises(X3DError, match=r"bomb\.x3dz decompresses to more than 1048576 bytes"):
        x3dtrace.load(bomb, max_file_bytes=1 << 20)
    broken = tmp_path / "broken.x3dz"
    broken.write_bytes(gzip.compress(b"<X3D><Scene/></X3D>")[:-12])
    with pytest.raises(X3DError, match="truncated gzip|not valid gzip"):
        x3dtrace.load(broken)
