"""Outputs never replace a file the scene reads (issue 17): render and animate check
every output path against ``Scene.files()`` before rendering."""

import signal

import pytest

from x3dtrace import cli


@pytest.fixture(autouse=True)
def _keep_pytest_signal_handlers(monkeypatch):
    monkeypatch.setattr(signal, "signal", lambda *a: None)


def main(args):
    try:
        return cli.main([str(a) for a in args])
    except SystemExit as exc:                          # argparse usage errors
        return exc.code


def _textured_scene(tmp_path):
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 10, 10)).save(tmp_path / "tex.png")
    scene = tmp_path / "s.x3d"
    scene.write_text('<X3D><Scene><Shape><Appearance><ImageTexture url=\'"tex.png"\'/>'
                     "</Appearance><Box/></Shape></Scene></X3D>")
    return scene, tmp_path / "tex.png"


def test_render_refuses_to_write_over_a_texture_the_scene_reads(tmp_path, capsys):
    scene, texture = _textured_scene(tmp_path)
    before = texture.read_bytes()
    status = main(["render", str(scene), "--size", "8x6", "-o", str(texture)])
    err = capsys.readouterr().err
    assert status == 2
    assert "a file the scene reads" in err and err.count("\n") == 1
    assert texture.read_bytes() == before


def test_animate_refuses_a_frame_pattern_that_hits_a_texture(tmp_path, capsys):
    scene, texture = _textured_scene(tmp_path)
    before = texture.read_bytes()
    (tmp_path / "tex0.png").write_bytes(before)        # not read by the scene: may go
    status = main(["animate", str(scene), "--size", "8x6", "--frames", "1",
                   "-o", str(tmp_path / "te%d.png"), "--fps", "1"])
    assert status == 0                                 # te0.png is not an input
    status = main(["animate", str(scene), "--size", "8x6", "--frames", "1",
                   "-o", str(tmp_path / "tex.gif")])
    assert status == 0
    (tmp_path / "frame.png").write_bytes(before)
    scene.write_text(scene.read_text().replace("tex.png", "frame0.png"))
    (tmp_path / "frame0.png").write_bytes(before)
    status = main(["animate", str(scene), "--size", "8x6", "--frames", "1",
                   "-o", str(tmp_path / "frame%d.png")])
    err = capsys.readouterr().err
    assert status == 2 and "a file the scene reads" in err
    assert (tmp_path / "frame0.png").read_bytes() == before
