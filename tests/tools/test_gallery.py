"""tools/gallery.py: the names, captions and bytes of the gallery, and the committed
docs/gallery/ it wrote.  Loaded as tests/test_render_hashes.py loads its tool."""

import importlib.util
import re
import struct
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "gallery.py"
_spec = importlib.util.spec_from_file_location("gallery", TOOL)
gallery = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gallery)
GALLERY = ROOT / "docs" / "gallery"


def _chunks(data: bytes) -> list[bytes]:
    """The chunk types of a PNG, in order (the format: 8-byte signature, then length,
    type, data, CRC per chunk)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    types, pos = [], 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        types.append(data[pos + 4:pos + 8])
        pos += 12 + length
    return types


def test_image_names_are_distinct_and_readable():
    scenes = gallery.scene_files()
    names = [gallery.image_name(s) for s in scenes]
    assert len(set(names)) == len(names) > 0
    assert gallery.image_name(Path("scenes/coverage/text.x3d")) == "coverage-text.png"
    assert gallery.image_name(Path("scenes/cube.wrl")) == "cube-wrl.png"
    assert gallery.image_name(Path("scenes/cube.x3d")) == "cube.png"
    assert Path("scenes/coverage/proto_lib.x3d") not in scenes       # a library, no picture


def test_captions(tmp_path):
    meta = tmp_path / "m.x3d"
    meta.write_text('<X3D><head><meta name="description" content="Two boxes &amp; a '
                    'light (issue 8 coverage). More."/></head><!-- not this --></X3D>')
    comment = tmp_path / "c.x3d"
    comment.write_text("<X3D><!-- A lit cube.  The front face\n  is yellow. --></X3D>")
    classic = tmp_path / "k.x3dv"
    classic.write_text("#X3D V3.3 utf8\n# A cube in the Classic encoding.\n# Second line.\n"
                       "Shape { }\n")
    bare = tmp_path / "bare.x3d"
    bare.write_text("<X3D><Scene/></X3D>")
    assert gallery.caption(meta, "m") == "Two boxes & a light."
    assert gallery.caption(comment, "c") == "A lit cube."
    assert gallery.caption(classic, "k") == "A cube in the Classic encoding."
    assert gallery.caption(bare, "bare") == "bare.x3d"


def test_png_bytes_are_reproducible_and_carry_no_metadata():
    rel = "scenes/cube.x3d"
    one, _ = gallery.render(ROOT / rel, rel, (48, 36), 1)
    two, _ = gallery.render(ROOT / rel, rel, (48, 36), 1)
    assert one == two
    assert _chunks(one)[0] == b"IHDR" and _chunks(one)[-1] == b"IEND"
    assert set(_chunks(one)) == {b"IHDR", b"IDAT", b"IEND"}       # no tEXt, tIME, …


def _seed_cube_pixel(x: int, y: int, w: int, h: int, spp_side: int) -> np.ndarray:
    """The seed cube's front face (scenes/cube.x3d) at pixel (x, y) of a w×h image, by the
    X3D lighting equation worked out here: eye (0, 0, 10), fieldOfView π/4 on the smaller
    side, the face z = 1 with N = (0, 0, 1), one DirectionalLight towards (0, −0.8, −0.6)
    with ambientIntensity 0, diffuse (1, 1, 0), specular 1, shininess 0.2 (exponent
    25.6), the viewer's V per hit; the mean over a k×k grid of sub-pixel centres."""
    eye, normal, to_light = np.array([0, 0, 10.0]), np.array([0, 0, 1.0]), np.array([0, 0.8, 0.6])
    scale = np.tan(np.pi / 8) / (min(w, h) / 2)
    colours = []
    for i in range(spp_side):
        for j in range(spp_side):
            px, py = x + (i + 0.5) / spp_side, y + (j + 0.5) / spp_side
            d = np.array([(px - w / 2) * scale, -(py - h / 2) * scale, -1.0])
            hit = eye + (1.0 - eye[2]) / d[2] * d
            v = (eye - hit) / np.linalg.norm(eye - hit)
            half = (to_light + v) / np.linalg.norm(to_light + v)
            colours.append(np.array([1.0, 1.0, 0.0]) * (normal @ to_light)
                           + np.ones(3) * max(normal @ half, 0.0) ** 25.6)
    return np.mean(colours, axis=0)


def test_the_reference_pixel_helper():
    """At the exact centre of an odd-sized image the helper gives the course's answer,
    (0.6575, 0.6575, 0.0575) → (168, 168, 15) (N·L = 0.6, N·H = 0.894)."""
    centre = _seed_cube_pixel(75, 50, 151, 101, 1)
    np.testing.assert_allclose(centre, (0.6574846, 0.6574846, 0.0574846), atol=1e-6)


def test_committed_gallery():
    """Every scene has its picture, index.md shows each picture, nothing is left over, the
    whole is small, and the seed cube's picture has at its centre pixel the colour the
    lighting equation gives there (at spp 4)."""
    index = (GALLERY / "index.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"!\[[^\]]*\]\(([^)]+)\)", index))
    expected = {gallery.image_name(s) for s in gallery.scene_files()}
    assert expected <= shown
    on_disk = {p.name for p in GALLERY.glob("*.png")}
    heroes = {name for name, _ in gallery.HERO.values()}
    assert on_disk == shown | heroes
    assert sum(p.stat().st_size for p in GALLERY.iterdir()) < 500_000
    cube = np.asarray(Image.open(GALLERY / "cube.png").convert("RGB"))
    assert cube.shape == (180, 240, 3)
    h, w = cube.shape[:2]
    expected = np.rint(255 * _seed_cube_pixel(w // 2, h // 2, w, h, 2)).astype(int)
    assert tuple(cube[h // 2, w // 2]) == tuple(expected)             # (167, 167, 14)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in heroes:
        assert f"docs/gallery/{name}" in readme
