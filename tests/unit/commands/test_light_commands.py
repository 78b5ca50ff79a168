"""Commands that need no renderer do not import one (issue #13, "fast from the first
command"): ``x3dtrace --help``, ``compare A.png B.png`` and ``probe --field`` never
load numba, embreex, dask, quickjs, fontTools, matplotlib, trimesh or mapbox_earcut,
nor x3dtrace's own render pipeline; ``import x3dtrace`` loads none of it either.

Each case runs in a fresh interpreter (a module imported by an earlier test would
hide an import) and prints ``sorted(sys.modules)`` after the command returned.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from tests.conftest import ROOT, SCENES

#: Engines no light command may import (a name or its submodules).
HEAVY = ("numba", "llvmlite", "embreex", "dask", "distributed", "quickjs", "fontTools",
         "matplotlib", "trimesh", "mapbox_earcut")
#: x3dtrace's renderer: the pipeline module and the stages only rendering needs.
RENDERER = ("x3dtrace.render", "x3dtrace.trace", "x3dtrace.shading", "x3dtrace.frame",
            "x3dtrace.geometry")

RUN = """
import json, sys
from x3dtrace.cli import main
try:
    status = main(json.loads(sys.argv[1]))
except SystemExit as exc:
    status = exc.code
print()
print("MODULES", json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


def modules_after(code: str, *args: str) -> tuple[object, set[str]]:
    """(exit status, modules loaded) of ``code`` run in a fresh interpreter."""
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.strip().splitlines()[-1]
    assert last.startswith("MODULES "), proc.stdout[-2000:]
    report = json.loads(last[len("MODULES "):])
    return report["status"], set(report["modules"])


def command_modules(*argv) -> tuple[object, set[str]]:
    return modules_after(RUN, json.dumps([str(a) for a in argv]))


def loaded(modules: set[str], names) -> list[str]:
    return sorted(m for m in modules for n in names if m == n or m.startswith(n + "."))


@pytest.fixture
def pngs(tmp_path):
    """Two 12×8 PNGs one level apart in one pixel."""
    image = np.full((8, 12, 3), 100, np.uint8)
    Image.fromarray(image).save(tmp_path / "a.png")
    image[3, 4, 0] += 1
    Image.fromarray(image).save(tmp_path / "b.png")
    return tmp_path / "a.png", tmp_path / "b.png"


def test_import_x3dtrace_loads_no_engine_and_no_pipeline():
    _, modules = modules_after('import sys, json, x3dtrace\nprint("MODULES", json.dumps('
                               '{"status": 0, "modules": sorted(sys.modules)}))')
    assert loaded(modules, HEAVY) == []
    assert loaded(modules, RENDERER + ("x3dtrace.scene", "x3dtrace.loader", "numpy")) == []


def test_help_imports_no_engine_and_no_pipeline():
    status, modules = command_modules("--help")
    assert status == 0
    assert loaded(modules, HEAVY) == []
    assert loaded(modules, RENDERER + ("x3dtrace.scene", "x3dtrace.loader", "numpy")) == []


def test_compare_of_two_images_needs_no_renderer_and_no_loader(pngs):
    status, modules = command_modules("compare", *pngs, "--tolerance", "0")
    assert status == 1                                   # one pixel over 0 levels: it ran
    assert loaded(modules, HEAVY) == []
    assert loaded(modules, RENDERER + ("x3dtrace.scene", "x3dtrace.loader", "lxml")) == []
    assert loaded(modules, ["x3dtrace.commands"]) == [        # no other command's module
        "x3dtrace.commands", "x3dtrace.commands.compare", "x3dtrace.commands.options"]


def test_compare_json_and_heat_map_need_no_renderer(pngs, tmp_path):
    status, modules = command_modules("compare", *pngs, "--json", "--diff", tmp_path / "h.png")
    assert status == 0 and (tmp_path / "h.png").is_file()
    assert loaded(modules, HEAVY + RENDERER) == []


def test_probe_field_needs_no_renderer():
    status, modules = command_modules("probe", SCENES / "spline.x3d", "--field",
                                      "esfera.translation", "--time", "4")
    assert status == 0
    assert loaded(modules, HEAVY) == []
    assert loaded(modules, RENDERER) == []
    assert "x3dtrace.diagnostics.fields" in modules       # it did probe the field


def test_compare_of_a_scene_does_render(pngs):
    """The other side: with a scene as A, compare imports the renderer after all."""
    a, _ = pngs
    _, modules = command_modules("compare", SCENES / "cube.x3d", a, "--json")
    assert "x3dtrace.render" in modules


# -- values spelt twice so that the light modules import no stage ------------------------------
def test_spelt_twice_values_agree():
    from x3dtrace import options
    from x3dtrace.commands import compare
    from x3dtrace.frame.types import DEFAULT_TOLERANCE_PX, FlattenOptions
    from x3dtrace.geometry import tessellate
    from x3dtrace.loader.xml import SCENE_SUFFIXES
    from x3dtrace.textures.texture import FILTERS

    assert compare.SCENE_SUFFIXES == SCENE_SUFFIXES
    assert options.TEXTURE_FILTERS == FILTERS
    assert options.DEFAULT_TOLERANCE_PX == tessellate.DEFAULT_TOLERANCE_PX == \
        DEFAULT_TOLERANCE_PX == FlattenOptions().tolerance_px
    assert options.RenderOptions().flatten_options() == FlattenOptions(
        tolerance_px=DEFAULT_TOLERANCE_PX)
