"""tools/bench_startup.py: its cheap section (2, imports and light commands) runs as a
whole process and prints JSON that parses, and its helpers read ``-X importtime``
output and failing processes correctly.  Loaded as tests/test_render_hashes.py loads
its tool."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "bench_startup.py"
_spec = importlib.util.spec_from_file_location("bench_startup", TOOL)
bench_startup = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_startup)

DEPS = "python -c 'import numpy, lxml.etree, PIL.Image, embreex'"
X3DTRACE = "python -c 'import x3dtrace'"


def test_section_2_quick_json():
    done = subprocess.run([sys.executable, str(TOOL), "--quick", "--runs", "1", "--only", "2",
                           "--json"], capture_output=True, text=True, timeout=120, cwd=ROOT,
                          check=False)
    assert done.returncode in (0, 1), done.stderr           # 1: a check failed, not a crash
    report = json.loads(done.stdout)
    assert report["runs"] == 1 and report["quick"] is True
    assert list(report["sections"]) == ["2"]
    machine = report["machine"]
    assert machine["cpus_available"] >= 1 and machine["cpu"] and machine["python"]
    rows = report["sections"]["2"]["rows"]
    assert len(rows) == 6
    for name, row in rows.items():
        assert row["error"] is None, f"{name}: {row['error']}"
        assert len(row["runs_s"]) == 1 and row["median_s"] == row["runs_s"][0] > 0
    # the dependencies' import does import embreex; an empty interpreter imports nothing heavy
    assert "embreex" in rows[DEPS]["heavy_modules"]
    assert rows["python -c pass"]["heavy_modules"] == {}
    ratio = report["sections"]["2"]["import_ratio"]
    assert abs(ratio - rows[X3DTRACE]["median_s"] / rows[DEPS]["median_s"]) < 1e-9
    (text, ok), = report["checks"].items()
    assert text.startswith("2. import x3dtrace") and ok == (ratio <= 1.5)
    assert done.returncode == (0 if ok else 1)


def test_heavy_modules_reads_importtime_lines():
    stderr = "\n".join([
        "import time: self [us] | cumulative | imported package",
        "import time:       151 |        151 |   _io",
        "import time:      3000 |       3000 |     numba.core.config",
        "import time:      2000 |     250000 |   numba",
        "import time:       500 |       1500 |     fontTools.misc",
        "import time:       700 |       4000 |   fontTools",
        "import time:       900 |      60000 | numpy",
        "Traceback (most recent call last):",
    ])
    assert bench_startup.heavy_modules(stderr) == {"numba": 250.0, "fontTools": 4.0}
    assert bench_startup.last_line(stderr + "\nValueError: bad\n") == "ValueError: bad"
    assert bench_startup.last_line("import time: 1 | 1 | x\n") == "(no output)"


def test_a_failing_process_is_reported_not_raised():
    jobs = {"fails": dict(cmd=[sys.executable, "-c", "import sys; sys.exit('no scene here')"]),
            "works": dict(cmd=[sys.executable, "-c", "pass"])}
    rows = bench_startup.measure(jobs, runs=2)
    assert rows["fails"]["median_s"] is None
    assert rows["fails"]["error"] == "exit 1: no scene here"
    assert rows["works"]["error"] is None and len(rows["works"]["runs_s"]) == 2
    assert bench_startup.ratio(rows["fails"], rows["works"]) is None
