"""Outputs never replace a file the scene reads (issue 17): render and animate check
every output path against ``Scene.files()`` before rendering."""


def _textured_scene(tmp_path):
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 10, 10)).save(tmp_path / "tex.png")
    scene = tmp_path / "s.x3d"
    scene.write_text('<X3D><Scene><Shape><Appearance><ImageTexture url=\'"tex.png"\'/>'
                     "</Appearance><Box/></Shape></Scene></X3D>")
    return scene, tmp_path / "tex.png"


def test_render_refuses_to_write_over_a_texture_the_scene_reads(tmp_path, run):
    scene, texture = _textured_scene(tmp_path)
    before = texture.read_bytes()
    status, _, err = run("render", scene, "--size", "8x6", "-o", texture)
    assert status == 2
    assert "a file the scene reads" in err and err.count("\n") == 1
    assert texture.read_bytes() == before


def test_animate_refuses_a_frame_pattern_that_hits_a_texture(tmp_path, run):
    scene, texture = _textured_scene(tmp_path)
    before = texture.read_bytes()
    (tmp_path / "tex0.png").write_bytes(before)        # not read by the scene: may go
    status, _, _ = run("animate", scene, "--size", "8x6", "--frames", "1",
                       "-o", tmp_path / "te%d.png", "--fps", "1")
    assert status == 0                                 # te0.png is not an input
    status, _, _ = run("animate", scene, "--size", "8x6", "--frames", "1",
                       "-o", tmp_path / "tex.gif")
    assert status == 0
    (tmp_path / "frame.png").write_bytes(before)
    scene.write_text(scene.read_text().replace("tex.png", "frame0.png"))
    (tmp_path / "frame0.png").write_bytes(before)
    status, _, err = run("animate", scene, "--size", "8x6", "--frames", "1",
                         "-o", tmp_path / "frame%d.png")
    assert status == 2 and "a file the scene reads" in err
    assert (tmp_path / "frame0.png").read_bytes() == before
