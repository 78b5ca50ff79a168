"""The DejaVu faces Text uses ship inside the package (issue #15 item 6): rendering Text
needs no matplotlib.

The twelve files are those X3D's three families × four styles map to (clause
15.2.2.2, x3dtrace/geometry/text.py); they are matplotlib's own copies of DejaVu 2.35,
unmodified, so a render with them is the render made before with matplotlib's.
"""

import fnmatch
import hashlib
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT
from x3dtrace.geometry import text

FONTS = ROOT / "x3dtrace" / "fonts"
#: X3D family → DejaVu face, style → file suffix, as clause 15.2.2.2 reads with DejaVu.
EXPECTED = {
    ("SERIF", "PLAIN"): "DejaVuSerif.ttf", ("SERIF", "BOLD"): "DejaVuSerif-Bold.ttf",
    ("SERIF", "ITALIC"): "DejaVuSerif-Italic.ttf",
    ("SERIF", "BOLDITALIC"): "DejaVuSerif-BoldItalic.ttf",
    ("SANS", "PLAIN"): "DejaVuSans.ttf", ("SANS", "BOLD"): "DejaVuSans-Bold.ttf",
    ("SANS", "ITALIC"): "DejaVuSans-Oblique.ttf",
    ("SANS", "BOLDITALIC"): "DejaVuSans-BoldOblique.ttf",
    ("TYPEWRITER", "PLAIN"): "DejaVuSansMono.ttf",
    ("TYPEWRITER", "BOLD"): "DejaVuSansMono-Bold.ttf",
    ("TYPEWRITER", "ITALIC"): "DejaVuSansMono-Oblique.ttf",
    ("TYPEWRITER", "BOLDITALIC"): "DejaVuSansMono-BoldOblique.ttf",
}


@pytest.fixture
def bundled_only(monkeypatch):
    """font_path's search without $X3DTRACE_FONT_DIR (its folder list is cached)."""
    monkeypatch.delenv("X3DTRACE_FONT_DIR", raising=False)
    text._font_dirs.cache_clear()
    yield
    text._font_dirs.cache_clear()


def test_the_folder_holds_exactly_the_faces_text_uses_and_their_licence():
    assert text.FONT_FILES == EXPECTED
    shipped = sorted(p.name for p in FONTS.iterdir() if p.name != "__pycache__")
    assert shipped == sorted([*EXPECTED.values(), "LICENSE_DEJAVU"])
    licence = (FONTS / "LICENSE_DEJAVU").read_text()
    assert "Bitstream Vera Fonts Copyright" in licence
    assert "DejaVu changes are in public domain" in licence
    size = sum(p.stat().st_size for p in FONTS.iterdir())
    assert 5_000_000 < size < 5_500_000                  # 5.35 MB: twelve faces, no more


@pytest.mark.parametrize("key", sorted(EXPECTED))
def test_font_path_finds_each_face_in_the_package(bundled_only, key):
    assert text.font_path((key[0],), key[1]) == FONTS / EXPECTED[key]


def test_the_faces_are_dejavu_2_35():
    from fontTools.ttLib import TTFont

    for name in EXPECTED.values():
        with TTFont(FONTS / name, lazy=True) as font:
            assert font["name"].getDebugName(5) == "Version 2.35", name
            assert font["name"].getDebugName(1).startswith("DejaVu"), name


def test_the_faces_are_matplotlibs_copies_unmodified():
    spec = importlib.util.find_spec("matplotlib")          # located, not imported
    if spec is None or not spec.submodule_search_locations:
        pytest.skip("matplotlib is not installed (it is the 'chart' extra)")
    mpl = Path(spec.submodule_search_locations[0]) / "mpl-data" / "fonts" / "ttf"
    for name in [*EXPECTED.values(), "LICENSE_DEJAVU"]:
        ours = hashlib.sha256((FONTS / name).read_bytes()).hexdigest()
        theirs = hashlib.sha256((mpl / name).read_bytes()).hexdigest()
        assert ours == theirs, name


def test_package_data_ships_every_file_of_the_folder():
    tomllib = pytest.importorskip("tomllib")
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["x3dtrace"]
    for path in FONTS.iterdir():
        relative = path.relative_to(ROOT / "x3dtrace").as_posix()
        assert any(fnmatch.fnmatch(relative, p) for p in patterns), relative


BLOCKED_RUN = """
import importlib.abc, json, sys

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "matplotlib":
            raise ImportError("matplotlib is blocked in this test")
        return None

sys.meta_path.insert(0, Block())
import numpy as np
import x3dtrace
from x3dtrace.geometry import text

scene = x3dtrace.loads('''<X3D version="3.3"><Scene><Viewpoint position="0 0.35 4"/>
  <Shape><Text string='"Hg"'><FontStyle family='"SANS"' style="BOLD"/></Text>
  <Appearance><Material emissiveColor="1 1 1"/></Appearance></Shape></Scene></X3D>''')
image = scene.render(40, 30)
print(json.dumps({"lit": int((image.max(axis=-1) > 0.5).sum()),
                  "font": str(text.font_path(("SANS",), "BOLD")),
                  "matplotlib": any(m.split(".")[0] == "matplotlib" for m in sys.modules)}))
"""


def test_text_renders_with_matplotlib_blocked():
    env = {k: v for k, v in os.environ.items() if k != "X3DTRACE_FONT_DIR"}
    out = subprocess.run([sys.executable, "-c", BLOCKED_RUN], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=120, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.splitlines()[-1])
    assert result["font"] == str(FONTS / "DejaVuSans-Bold.ttf")
    assert result["matplotlib"] is False
    assert result["lit"] > 20                       # the glyphs were drawn (emissive white)
