"""Every render is unchanged by refactoring: hashes recorded before the layout move.

The list (``tests/data/render_hashes.json``) was written by
``tools/render_hashes.py --write`` at the commit before the package was split into
one folder per stage; the tool documents what is hashed (96×72, spp 4, float32
colour and alpha bytes).  Time 0 is rendered with one thread and time 1.5 with
two, so the recorded hash also holds whatever the thread count.
"""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("render_hashes", ROOT / "tools" / "render_hashes.py")
render_hashes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(render_hashes)

RECORDED = json.loads(render_hashes.HASHES.read_text())
KEYS = sorted(RECORDED)


@pytest.mark.parametrize("key", KEYS)
def test_render_is_unchanged(key):
    label, time = key.rsplit("@", 1)
    files = render_hashes.scene_files()
    if label.startswith("course/") and label not in files:
        pytest.skip(f"course scenes not found at {render_hashes.COURSE} (../shared absent)")
    assert label in files, f"{label} was hashed but is gone"
    threads = 1 if float(time) == 0.0 else 2
    assert render_hashes.render_hash(files[label], float(time), threads) == RECORDED[key]


def test_every_own_scene_is_hashed():
    own = {k for k in render_hashes.scene_files() if k.startswith("scenes/")}
    hashed = {k.rsplit("@", 1)[0] for k in KEYS}
    assert own <= hashed, f"scenes without a recorded hash: {sorted(own - hashed)}"
