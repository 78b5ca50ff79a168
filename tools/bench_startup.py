#!/usr/bin/env python3
"""Fast from the first command (issue 13): what a user waits for, whole processes, side by side.

    python tools/bench_startup.py [--runs 5] [--quick] [--only 1,2,...] [--json]

Every figure is the wall time of a whole process (``sys.executable -c`` or the
``x3dtrace`` console script beside ``sys.executable``), the median of ``--runs``
runs; the two sides of every ratio are measured in the same invocation, their
runs interleaved (A B A B …) so a drift in the load of the shared machine hits
both.  Each command runs once untimed first, with ``-X importtime``
(PYTHONPROFILEIMPORTTIME), to list the heavy modules it imports.  Processes run
in a user's environment: PYTHONDONTWRITEBYTECODE is removed (with it, every process
compiles every module from source).  Stills are
``--size 512x512 --spp 1`` unless said otherwise.  Acceptance targets in [brackets].

1. Cold ÷ warm first render, per kind of scene (untextured: scenes/cube.x3d;
   textured, shadows, transparency: small scenes written into a temporary
   folder; lines/points and Text: scenes/coverage, else written too).  Cold =
   an empty NUMBA_CACHE_DIR (a fresh folder per run); warm = a second process
   with the same folder [cold ÷ warm ≤ 2].  When the package has ahead-of-time
   kernels (an extension module in x3dtrace/) or mentions X3DTRACE_KERNELS, a
   third process per run, cold with X3DTRACE_KERNELS=jit, gives "cold JIT".
2. ``import x3dtrace`` ÷ ``import numpy, lxml.etree, PIL.Image, embreex``
   [≤ 1.5]; ``x3dtrace --help``, ``compare a.png b.png``, ``probe --field``.
3. Warm ``x3dtrace render scenes/cube.x3d --size 512x512 --spp 1`` ÷ a minimal
   Python ray caster process (numpy, lxml, pillow, embreex: the cube's 12
   triangles and the 512² pixel-centre rays from .npy files, cast on 2 threads
   as /work/shared/EMBREEX-NOTES.md §7 recommends, the hit mask written as a grey
   PNG) [≤ 1.5].
4. The cube at 1024², spp 1: ``--threads 1`` ÷ the default threads, whole
   processes and in-process (``scene.render``, median of ≥ 5) [≥ 1.7 on 2 cores].
5. Eight course scenes in one ``x3dtrace render A B … -o DIR/{stem}.png``
   (the CLI's default size and spp, what a user runs) ÷ the sum of their
   in-process load + render + PNG times in a warm process [≤ 1.3]; a shell loop
   (one process per scene) for contrast.
6. ``x3dtrace animate`` of animacoes/danca and animacoes/voltas (textured),
   192 frames each (8 s at 24 fps), 320x240, spp 1: frames/s serial and
   ``--jobs 2`` [jobs ≥ serial].  The warm-up renders 2 frames.

Sections 5 and 6 need the course scenes (../shared/scenes/renderizador); they
are skipped with a message when absent.  ``--quick`` (a smoke run) defaults to
2 runs and 24 animation frames.  Exit status 0 if every check passes, 1 if one
fails (a row that could not be measured is not a failure).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import importlib.util
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CUBE = ROOT / "scenes" / "cube.x3d"
COURSE = ROOT.parent / "shared" / "scenes" / "renderizador" / "3D"
STILL = ["--size", "512x512", "--spp", "1"]
#: What ``x3dtrace render`` does with no options (section 5 times what a user runs).
DEFAULT_W, DEFAULT_H, DEFAULT_SPP = 640, 480, 4
HEAVY = ("numba", "embreex", "dask", "quickjs", "fontTools", "matplotlib", "trimesh")
TIMEOUT_S = 900
#: Section 5: eight course scenes, still (no TimeSensor), of every kind the course has.
COURSE_STILLS = ["primitivas/caixas", "primitivas/duas", "iluminacao/esferas",
                 "iluminacao/mineiro", "malhas/teapot", "texturas/textura",
                 "transparencia/transparente", "grafo_de_cena/avatar"]
#: Section 6: (name, course folder, frames, quick frames).
ANIMATIONS = [("danca", "animacoes/danca", 192, 24), ("voltas", "animacoes/voltas", 192, 24)]
TARGETS = {"cold_over_warm": 2.0, "import_ratio": 1.5, "still_over_minimal": 1.5,
           "threads_ratio": 1.7, "multi_over_inprocess": 1.3}


def log(*parts) -> None:
    print(*parts, file=sys.stderr, flush=True)


# -- processes -------------------------------------------------------------------------------

def x3dtrace_command() -> list[str]:
    """The console script beside sys.executable, else ``sys.executable -m x3dtrace.cli``."""
    script = Path(sys.executable).parent / "x3dtrace"
    return [str(script)] if script.exists() else [sys.executable, "-m", "x3dtrace.cli"]


def base_env(**extra) -> dict:
    """A user's environment: no import profiling, no forced kernel route, and Python's
    bytecode cache on (PYTHONDONTWRITEBYTECODE, set in some sandboxes, makes every
    process compile every module from source: ~0.1 s that a user's Python doesn't pay)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPROFILEIMPORTTIME", "NUMBA_CACHE_DIR", "X3DTRACE_KERNELS",
                        "PYTHONDONTWRITEBYTECODE")}
    env.update({k: str(v) for k, v in extra.items()})
    return env


def last_line(text: str) -> str:
    """The last non-empty line of a process's stderr, -X importtime lines left out."""
    lines = [ln.strip() for ln in (text or "").splitlines()
             if ln.strip() and not ln.startswith("import time:")]
    return lines[-1] if lines else "(no output)"


def run_once(cmd, env=None, cwd=None, ok=(0,), importtime=False):
    """Run ``cmd`` to completion.  Returns (wall seconds, error or None, stderr text)."""
    env = dict(base_env() if env is None else env)
    if importtime:
        env["PYTHONPROFILEIMPORTTIME"] = "1"
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True,
                              timeout=TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {TIMEOUT_S} s", ""
    except OSError as exc:
        return None, f"could not start: {exc}", ""
    wall = time.perf_counter() - t0
    if done.returncode not in ok:
        return None, f"exit {done.returncode}: {last_line(done.stderr or done.stdout)}", \
            done.stderr
    return wall, None, done.stderr


def heavy_modules(importtime_stderr: str) -> dict:
    """{package: cumulative import ms} for the HEAVY packages in ``-X importtime`` output
    (lines ``import time: self [us] | cumulative | name``; the largest cumulative figure of
    the package's modules, i.e. its own first import with what it pulled in)."""
    found: dict[str, float] = {}
    for line in importtime_stderr.splitlines():
        if not line.startswith("import time:"):
            continue
        parts = line[len("import time:"):].split("|")
        if len(parts) != 3:
            continue
        top = parts[2].strip().split(".")[0]
        if top in HEAVY:
            with contextlib.suppress(ValueError):
                found[top] = max(found.get(top, 0.0), int(parts[1]) / 1000)
    return found


def timing(times, error=None, heavy=None) -> dict:
    return {"median_s": float(statistics.median(times)) if times and error is None else None,
            "runs_s": times, "error": error, "heavy_modules": heavy}


def measure(jobs: dict, runs: int, warmup=True) -> dict:
    """Time each job ``runs`` times, interleaved round by round.

    jobs : {name: dict(cmd=[...], env=dict or None, cwd=..., ok=(codes), before=callable,
    warmup_cmd=[...] (a cheaper command for the warm-up, default cmd))}.
    A warm-up run per job (untimed, with -X importtime) comes first and lists its heavy
    modules; a job that fails stops being run and reports its error.
    Returns {name: timing dict}."""
    state = {name: {"times": [], "error": None, "heavy": None} for name in jobs}
    rounds = ([True] if warmup else []) + [False] * runs
    for first in rounds:
        for name, job in jobs.items():
            st = state[name]
            if st["error"] is not None:
                continue
            if job.get("before"):
                job["before"]()
            cmd = job.get("warmup_cmd", job["cmd"]) if first else job["cmd"]
            wall, err, stderr = run_once(cmd, job.get("env"), job.get("cwd"),
                                         job.get("ok", (0,)), importtime=first)
            if err is not None:
                st["error"] = err
            elif first:
                st["heavy"] = heavy_modules(stderr)
            else:
                st["times"].append(wall)
    return {name: timing(st["times"], st["error"], st["heavy"]) for name, st in state.items()}


def ratio(a, b):
    if not a or not b or a.get("median_s") is None or b.get("median_s") is None:
        return None
    return a["median_s"] / b["median_s"]


def fmt_s(t) -> str:
    if t is None:
        return "—"
    return f"{1000 * t:.0f} ms" if t < 10 else f"{t:.1f} s"


def fmt_row_time(t: dict) -> str:
    return f"failed: {t['error']}" if t["error"] else fmt_s(t["median_s"])


def fmt_ratio(r, digits=2) -> str:
    return "—" if r is None else f"{r:.{digits}f}"


def fmt_heavy(heavy) -> str:
    if heavy is None:
        return "?"
    return ", ".join(f"{k} {v:.0f} ms" if v >= 10 else f"{k} {v:.1f} ms"
                     for k, v in sorted(heavy.items(), key=lambda kv: -kv[1])) or "none"


def check(checks: dict, text: str, value, ok) -> None:
    """Record an acceptance check: True/False, or None when it could not be measured."""
    checks[text] = None if value is None else bool(ok(value))


# -- the machine -----------------------------------------------------------------------------

def machine() -> dict:
    model = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break

    def version(dist):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    commit = None
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=False)
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "-uno"],
                               capture_output=True, text=True, timeout=10, check=False)
        if head.returncode == 0:
            commit = head.stdout.strip() + (" (+ local changes)" if dirty.stdout.strip() else "")
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": model, "cpus_available": cpus, "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "numba": version("numba"),
            "numpy": version("numpy"), "embreex": version("embreex"),
            "x3dtrace": version("x3dtrace"), "commit": commit,
            "load_average": list(os.getloadavg())}


def kernel_build() -> dict:
    """Does the installed package carry ahead-of-time kernels, and is X3DTRACE_KERNELS read?
    Looked up without importing x3dtrace: extension modules in its folder, and the
    variable's name in its sources."""
    spec = importlib.util.find_spec("x3dtrace")
    folder = Path(next(iter(spec.submodule_search_locations))) if spec else ROOT / "x3dtrace"
    extensions = sorted(str(p.relative_to(folder.parent)) for pattern in ("*.so", "*.pyd")
                        for p in folder.rglob(pattern))
    honoured = any("X3DTRACE_KERNELS" in p.read_text(errors="replace")
                   for p in folder.rglob("*.py"))
    return {"extension_modules": extensions, "x3dtrace_kernels_read": honoured,
            "jit_rows": bool(extensions) or honoured}


def nbi_files(folder: Path) -> int:
    """How many numba cache index files (one per JIT-compiled kernel) are under ``folder``."""
    return sum(1 for _ in folder.rglob("*.nbi")) if folder.is_dir() else 0


# -- scenes the tool writes ------------------------------------------------------------------

def x3d_document(body: str) -> str:
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<X3D version="4.0">\n  <Scene>\n'
            f"{body}\n  </Scene>\n</X3D>\n")


def write_checker_png(path: Path, n=64, cell=8) -> None:
    from PIL import Image
    y, x = np.mgrid[0:n, 0:n]
    on = ((x // cell + y // cell) % 2).astype(bool)
    rgb = np.where(on[..., None], [220, 60, 40], [240, 230, 200]).astype(np.uint8)
    Image.fromarray(rgb).save(path)


def first_render_scenes(tmp: Path) -> dict:
    """{kind: (path, where it came from)} for section 1."""
    write_checker_png(tmp / "checker.png")
    view = ('    <Viewpoint position="0 1.5 6" orientation="1 0 0 -0.24"/>\n'
            '    <NavigationInfo headlight="false"/>\n')
    written = {
        "textured": view + """    <DirectionalLight direction="-0.3 -0.6 -0.7"/>
    <Transform rotation="0 1 0 0.6"><Shape>
      <Appearance><Material diffuseColor="1 1 1"/><ImageTexture url='"checker.png"'/></Appearance>
      <Box/>
    </Shape></Transform>""",
        "shadows": view + """    <DirectionalLight direction="-0.4 -1 -0.3" shadows="true"/>
    <Transform translation="0 0.2 0"><Shape>
      <Appearance><Material diffuseColor="0.8 0.3 0.2"/></Appearance><Sphere radius="0.8"/>
    </Shape></Transform>
    <Transform translation="0 -1 0"><Shape>
      <Appearance><Material diffuseColor="0.7 0.7 0.7"/></Appearance><Box size="6 0.05 6"/>
    </Shape></Transform>""",
        "transparency": view + """    <DirectionalLight direction="-0.3 -0.6 -0.7"/>
    <Transform translation="0 0 -1"><Shape>
      <Appearance><Material diffuseColor="0.2 0.4 1"/></Appearance><Box/>
    </Shape></Transform>
    <Transform translation="0 0 1.2"><Shape>
      <Appearance><Material diffuseColor="1 0.2 0.2" transparency="0.5"/></Appearance>
      <IndexedFaceSet solid="false" coordIndex="0 1 2 3 -1">
        <Coordinate point="-1.5 -1.5 0 1.5 -1.5 0 1.5 1.5 0 -1.5 1.5 0"/>
      </IndexedFaceSet>
    </Shape></Transform>""",
        "lines_points": view + """    <Shape>
      <IndexedLineSet colorPerVertex="false" coordIndex="0 1 -1 0 2 -1 0 3 -1">
        <Coordinate point="0 0 0 2 0 0 0 2 0 0 0 2"/><Color color="1 0 0 0 1 0 0 0 1"/>
      </IndexedLineSet>
    </Shape>
    <Shape>
      <PointSet><Coordinate point="0.5 0.5 0.5 1 1 1 -1 0.5 0"/></PointSet>
    </Shape>""",
        "text": view + """    <DirectionalLight direction="0 -0.3 -1"/>
    <Shape>
      <Appearance><Material diffuseColor="1 0.8 0.3"/></Appearance>
      <Text string='"Fast" "from the first"'><FontStyle size="0.8" justify='"MIDDLE"'/></Text>
    </Shape>""",
    }
    in_repo = {"lines_points": ROOT / "scenes" / "coverage" / "lines_points.x3d",
               "text": ROOT / "scenes" / "coverage" / "text.x3d"}
    scenes = {"untextured": (CUBE, "scenes/cube.x3d")}
    for kind in ("textured", "shadows", "transparency", "lines_points", "text"):
        if kind in in_repo and in_repo[kind].exists():
            scenes[kind] = (in_repo[kind], str(in_repo[kind].relative_to(ROOT)))
        else:
            path = tmp / f"{kind}.x3d"
            path.write_text(x3d_document(written[kind]))
            scenes[kind] = (path, f"written ({path.name})")
    return scenes


PROBE_SCENE = """    <Viewpoint position="0 0 6"/>
    <Transform DEF="T"><Shape><Box/></Shape></Transform>
    <TimeSensor DEF="clock" cycleInterval="2" loop="true"/>
    <PositionInterpolator DEF="path" key="0 1" keyValue="0 0 0 2 0 0"/>
    <ROUTE fromNode="clock" fromField="fraction_changed" toNode="path" toField="set_fraction"/>
    <ROUTE fromNode="path" fromField="value_changed" toNode="T" toField="set_translation"/>"""

MINIMAL_CASTER = '''"""A minimal Python ray caster: the x3dtrace cube's triangles and
pixel-centre rays from .npy files, cast with embreex on 2 threads (EMBREEX-NOTES §7),
the hit mask written as a grey PNG."""
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import embreex  # noqa: F401
import lxml.etree  # noqa: F401  (imported as x3dtrace imports it, to parse X3D)
import numpy as np
import PIL.Image
from embreex import rtcore, rtcore_scene
from embreex.mesh_construction import TriangleMesh

folder, out, width, height = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
vertices = np.load(folder / "vertices.npy")         # (nv, 3) float32, camera at the origin
triangles = np.load(folder / "triangles.npy")       # (nt, 3) int32
origins = np.load(folder / "origins.npy")           # (n, 3) float32
directions = np.load(folder / "directions.npy")     # (n, 3) float32
scene = rtcore_scene.EmbreeScene(rtcore.EmbreeDevice())
TriangleMesh(scene, vertices, triangles)
prim = np.empty(len(directions), np.int32)


def cast(a, b):
    prim[a:b] = scene.run(origins[a:b], directions[a:b])


scene.run(origins[:1], directions[:1])               # commit (build the BVH)
edges = np.linspace(0, len(directions), 9).astype(int)
with ThreadPoolExecutor(2) as pool:
    list(pool.map(cast, edges[:-1], edges[1:]))
grey = np.where(prim >= 0, 200, 0).astype(np.uint8).reshape(height, width)
PIL.Image.fromarray(grey).save(out)
'''


# -- sections --------------------------------------------------------------------------------

def section1(ctx) -> dict:
    """Cold vs warm first render per kind of scene."""
    tmp, runs = ctx["tmp"], ctx["runs"]
    build = kernel_build()
    scenes = first_render_scenes(tmp)
    cli = x3dtrace_command()
    state = {kind: {"cold": [], "warm": [], "cold_jit": [], "error": None, "nbi": [],
                    "nbi_jit": []} for kind in scenes}
    for r in range(runs):
        log(f"section 1: run {r + 1}/{runs}")
        for kind, (path, _) in scenes.items():
            st = state[kind]
            if st["error"]:
                continue
            cmd = cli + ["render", str(path), *STILL, "-o", str(tmp / f"s1_{kind}.png")]
            cache = Path(tempfile.mkdtemp(prefix="numba-", dir=tmp))
            env = base_env(NUMBA_CACHE_DIR=cache)
            steps = [("cold", env), ("warm", env)]
            if build["jit_rows"]:
                jit_cache = Path(tempfile.mkdtemp(prefix="numba-jit-", dir=tmp))
                steps.append(("cold_jit", base_env(NUMBA_CACHE_DIR=jit_cache,
                                                   X3DTRACE_KERNELS="jit")))
            for name, step_env in steps:
                wall, err, _ = run_once(cmd, step_env, cwd=tmp)
                if err:
                    st["error"] = f"{name}: {err}"
                    break
                st[name].append(wall)
                if name == "cold":
                    st["nbi"].append(nbi_files(cache))
                elif name == "cold_jit":
                    st["nbi_jit"].append(nbi_files(jit_cache))
            shutil.rmtree(cache, ignore_errors=True)
            if build["jit_rows"]:
                shutil.rmtree(jit_cache, ignore_errors=True)
    rows = {}
    for kind, (_, source) in scenes.items():
        st = state[kind]
        med = {k: (float(statistics.median(st[k])) if st[k] and not st["error"] else None)
               for k in ("cold", "warm", "cold_jit")}
        rows[kind] = {"scene": source, "cold_s": med["cold"], "warm_s": med["warm"],
                      "cold_jit_s": med["cold_jit"],
                      "cold_over_warm": med["cold"] / med["warm"]
                      if med["cold"] and med["warm"] else None,
                      "cold_jit_over_warm": med["cold_jit"] / med["warm"]
                      if med["cold_jit"] and med["warm"] else None,
                      "jit_cache_files_cold": max(st["nbi"]) if st["nbi"] else None,
                      "jit_cache_files_cold_jit": max(st["nbi_jit"]) if st["nbi_jit"] else None,
                      "runs_s": {k: st[k] for k in ("cold", "warm", "cold_jit")},
                      "error": st["error"]}
        check(ctx["checks"], f"1. {kind}: cold ÷ warm ≤ {TARGETS['cold_over_warm']}",
              rows[kind]["cold_over_warm"], lambda v: v <= TARGETS["cold_over_warm"])
    out = ctx["out"]
    out(f"\n## 1. Cold vs warm first render ({' '.join(STILL)}, median of {runs}) "
        f"[cold ÷ warm ≤ {TARGETS['cold_over_warm']}]")
    if build["extension_modules"]:
        out(f"ahead-of-time kernels: {', '.join(build['extension_modules'])}")
    else:
        out("ahead-of-time kernels: none found (no extension module in x3dtrace/), so "
            "cold (default) is the JIT path")
    if not build["x3dtrace_kernels_read"]:
        out("X3DTRACE_KERNELS: not honoured yet (the package never reads it)"
            + ("; the cold JIT row sets it anyway" if build["jit_rows"] else
               "; no cold JIT row"))
    jit = build["jit_rows"]
    head = "| kind | scene | cold (default) | warm | cold ÷ warm |"
    head += " cold JIT (X3DTRACE_KERNELS=jit) | cold JIT ÷ warm |" if jit else ""
    head += " kernels JIT-compiled cold (.nbi files) |"
    out(head)
    out("|---" * (head.count("|") - 1) + "|")
    for kind, row in rows.items():
        if row["error"]:
            out(f"| {kind} | {row['scene']} | failed: {row['error']} |")
            continue
        line = (f"| {kind} | {row['scene']} | {fmt_s(row['cold_s'])} | {fmt_s(row['warm_s'])} | "
                f"{fmt_ratio(row['cold_over_warm'])} |")
        if jit:
            line += f" {fmt_s(row['cold_jit_s'])} | {fmt_ratio(row['cold_jit_over_warm'])} |"
        nbi = row["jit_cache_files_cold"]
        line += f" {nbi} |" if not jit else f" {nbi} (JIT row {row['jit_cache_files_cold_jit']}) |"
        out(line)
    return {"kernel_build": build, "rows": rows}


def section2(ctx) -> dict:
    """Import and light commands."""
    tmp, runs = ctx["tmp"], ctx["runs"]
    from PIL import Image
    a = (np.arange(128 * 128 * 3) % 251).astype(np.uint8).reshape(128, 128, 3)
    b = a.copy()
    b[::7, ::5] = np.minimum(b[::7, ::5], 254) + 1          # within the default tolerance 2
    Image.fromarray(a).save(tmp / "a.png")
    Image.fromarray(b).save(tmp / "b.png")
    (tmp / "probe.x3d").write_text(x3d_document(PROBE_SCENE))
    cli = x3dtrace_command()
    py = [sys.executable]
    jobs = {
        "python -c pass": dict(cmd=py + ["-c", "pass"]),
        "python -c 'import x3dtrace'": dict(cmd=py + ["-c", "import x3dtrace"]),
        "python -c 'import numpy, lxml.etree, PIL.Image, embreex'":
            dict(cmd=py + ["-c", "import numpy, lxml.etree, PIL.Image, embreex"]),
        "x3dtrace --help": dict(cmd=cli + ["--help"]),
        "x3dtrace compare a.png b.png": dict(cmd=cli + ["compare", "a.png", "b.png"], ok=(0, 1)),
        "x3dtrace probe --field T.translation --time 0.5 probe.x3d":
            dict(cmd=cli + ["probe", "--field", "T.translation", "--time", "0.5", "probe.x3d"]),
    }
    for job in jobs.values():
        job["cwd"] = tmp
    log("section 2: imports and light commands")
    rows = measure(jobs, runs)
    names = list(jobs)
    import_ratio = ratio(rows[names[1]], rows[names[2]])
    check(ctx["checks"], f"2. import x3dtrace ÷ import its dependencies ≤ "
          f"{TARGETS['import_ratio']}", import_ratio, lambda v: v <= TARGETS["import_ratio"])
    out = ctx["out"]
    out(f"\n## 2. Import and light commands (whole processes, median of {runs}) "
        f"[import x3dtrace ÷ import numpy, lxml, PIL, embreex ≤ {TARGETS['import_ratio']}]")
    out("| command | wall | heavy modules imported (cumulative import time) |")
    out("|---|---|---|")
    for name, row in rows.items():
        out(f"| `{name}` | {fmt_row_time(row)} | {fmt_heavy(row['heavy_modules'])} |")
    out(f"import x3dtrace ÷ import its dependencies: {fmt_ratio(import_ratio)}")
    return {"rows": rows, "import_ratio": import_ratio}


def _x3dtrace():
    sys.path.insert(0, str(ROOT))
    import x3dtrace
    warnings.simplefilter("ignore", x3dtrace.X3DWarning)
    return x3dtrace


def section3(ctx) -> dict:
    """Warm still vs a minimal ray caster."""
    tmp, runs = ctx["tmp"], ctx["runs"]
    x3dtrace = _x3dtrace()
    from x3dtrace.render import sample_offsets
    w = h = 512
    result = x3dtrace.load(CUBE).render_result(w, h, spp=1)
    mesh, camera = result.frame.mesh, result.frame.camera
    folder = tmp / "minimal"
    folder.mkdir(exist_ok=True)
    origins, directions = camera.primary_rows(0, h, w, h, sample_offsets(1))
    if origins is None:
        origins = np.zeros_like(directions)
        shift = camera.position
    else:
        shift = np.zeros(3)
    np.save(folder / "vertices.npy", (mesh.positions - shift).astype(np.float32))
    np.save(folder / "triangles.npy", mesh.triangles.astype(np.int32))
    np.save(folder / "origins.npy", np.ascontiguousarray(origins, np.float32))
    np.save(folder / "directions.npy", np.ascontiguousarray(directions, np.float32))
    (folder / "caster.py").write_text(MINIMAL_CASTER)
    cli = x3dtrace_command()
    jobs = {"x3dtrace render scenes/cube.x3d --size 512x512 --spp 1":
            dict(cmd=cli + ["render", str(CUBE), *STILL, "-o", str(tmp / "s3_cube.png")],
                 cwd=tmp),
            "minimal ray caster (numpy, lxml, pillow, embreex; 2 threads)":
            dict(cmd=[sys.executable, str(folder / "caster.py"), str(folder),
                      str(tmp / "s3_minimal.png"), str(w), str(h)], cwd=tmp)}
    log("section 3: warm still vs a minimal ray caster")
    rows = measure(jobs, runs)
    names = list(jobs)
    r = ratio(rows[names[0]], rows[names[1]])
    agree = None
    if (tmp / "s3_minimal.png").exists():
        from PIL import Image
        mask = np.asarray(Image.open(tmp / "s3_minimal.png")) > 0
        agree = float(np.mean(mask == (result.tri >= 0)))
    check(ctx["checks"], f"3. warm still ÷ minimal ray caster ≤ {TARGETS['still_over_minimal']}",
          r, lambda v: v <= TARGETS["still_over_minimal"])
    out = ctx["out"]
    out(f"\n## 3. Warm still vs a minimal ray caster ({len(mesh.triangles)} triangles, "
        f"{w}x{h} rays, median of {runs}) [≤ {TARGETS['still_over_minimal']}]")
    out("| process | wall | heavy modules imported |")
    out("|---|---|---|")
    for name, row in rows.items():
        out(f"| {name} | {fmt_row_time(row)} | {fmt_heavy(row['heavy_modules'])} |")
    out(f"render ÷ minimal: {fmt_ratio(r)}"
        + ("" if agree is None else f"  (the minimal caster's hit mask matches x3dtrace's "
                                    f"coverage on {100 * agree:.2f}% of pixels)"))
    return {"rows": rows, "ratio": r, "mask_agreement": agree,
            "triangles": len(mesh.triangles)}


def section4(ctx) -> dict:
    """Threads: 1 vs the default, whole process and in-process."""
    tmp, runs = ctx["tmp"], ctx["runs"]
    x3dtrace = _x3dtrace()
    default_threads = x3dtrace.RenderOptions().threads
    size = ["--size", "1024x1024", "--spp", "1"]
    cli = x3dtrace_command()
    base = cli + ["render", str(CUBE), *size, "-o", str(tmp / "s4_cube.png")]
    jobs = {"--threads 1": dict(cmd=base + ["--threads", "1"], cwd=tmp),
            f"default ({default_threads})": dict(cmd=base, cwd=tmp)}
    log("section 4: threads")
    rows = measure(jobs, runs)
    names = list(jobs)
    whole = ratio(rows[names[0]], rows[names[1]])
    scene = x3dtrace.load(CUBE)
    for threads in (1, default_threads):                         # warm: kernels, Embree scene
        scene.render(1024, 1024, spp=1, threads=threads)
    inproc = {1: [], default_threads: []}
    for _ in range(max(5, runs)):
        for threads, times in inproc.items():
            t0 = time.perf_counter()
            scene.render(1024, 1024, spp=1, threads=threads)
            times.append(time.perf_counter() - t0)
    med1 = float(statistics.median(inproc[1]))
    medd = float(statistics.median(inproc[default_threads]))
    cpus = ctx["machine"]["cpus_available"]
    target = TARGETS["threads_ratio"]
    for label, value in (("whole process", whole), ("in-process", med1 / medd)):
        check(ctx["checks"], f"4. threads 1 ÷ default ({label}) ≥ {target} on 2 cores",
              value if cpus >= 2 else None, lambda v: v >= target)
    out = ctx["out"]
    out(f"\n## 4. Threads: the cube at 1024², spp 1 (default threads {default_threads}, "
        f"{cpus} CPUs available) [threads 1 ÷ default ≥ {target} on 2 cores]")
    out("| | --threads 1 | default | 1 ÷ default |")
    out("|---|---|---|---|")
    out(f"| whole process (median of {runs}) | {fmt_row_time(rows[names[0]])} | "
        f"{fmt_row_time(rows[names[1]])} | {fmt_ratio(whole)} |")
    out(f"| in-process scene.render (median of {max(5, runs)}) | {fmt_s(med1)} | {fmt_s(medd)} "
        f"| {fmt_ratio(med1 / medd)} |")
    if cpus < 2:
        out("(one CPU available: the threads check does not apply)")
    return {"default_threads": default_threads, "whole_process": rows, "whole_ratio": whole,
            "inprocess_s": {"1": med1, "default": medd},
            "inprocess_runs_s": {str(k): v for k, v in inproc.items()},
            "inprocess_ratio": med1 / medd}


def section5(ctx) -> dict:
    """Many scenes per process."""
    tmp, runs, out = ctx["tmp"], ctx["runs"], ctx["out"]
    log("section 5: many scenes per process")
    out("\n## 5. Many scenes per process "
        f"[one command ÷ sum of in-process renders ≤ {TARGETS['multi_over_inprocess']}]")
    paths = [COURSE / s / f"{Path(s).name}.x3d" for s in COURSE_STILLS]
    paths = [p for p in paths if p.exists()]
    if not COURSE.is_dir() or not paths:
        out(f"skipped: the course scenes are not at {COURSE}")
        return {"skipped": f"no course scenes at {COURSE}"}
    if len(paths) < len(COURSE_STILLS):
        out(f"(only {len(paths)} of the {len(COURSE_STILLS)} scenes are present)")
    out(f"scenes: {', '.join(p.stem for p in paths)} (the CLI defaults: "
        f"{DEFAULT_W}x{DEFAULT_H}, spp {DEFAULT_SPP})")
    cli = x3dtrace_command()
    multi_dir = tmp / "s5_multi"
    loop_dir = tmp / "s5_loop"
    multi_dir.mkdir(exist_ok=True)
    loop_dir.mkdir(exist_ok=True)
    multi_cmd = cli + ["render", *map(str, paths), "-o", str(multi_dir / "{stem}.png")]
    for p in multi_dir.iterdir():
        p.unlink()
    _, err, _ = run_once(multi_cmd, cwd=tmp)
    written = sorted(p.stem for p in multi_dir.glob("*.png"))
    supported = err is None and written == sorted(p.stem for p in paths)
    result: dict = {"scenes": [str(p.relative_to(COURSE)) for p in paths]}
    if not supported:
        why = err or f"wrote {len(written)} of {len(paths)} files ({', '.join(written)})"
        # exit 2 is argparse refusing the extra scenes; anything else is a failure
        refused = err is None or err.startswith("exit 2:")
        result["multi"] = {"supported": False, "refused": refused, "error": why}
        multi = None
    else:
        multi = measure({"multi": dict(cmd=multi_cmd, cwd=tmp)}, runs)["multi"]
        result["multi"] = {"supported": True, **multi}
    # the shell loop: one process per scene, each round's times summed
    loop_jobs = {p.stem: dict(cmd=cli + ["render", str(p), "-o",
                                          str(loop_dir / f"{p.stem}.png")], cwd=tmp)
                 for p in paths}
    loop = measure(loop_jobs, runs, warmup=not supported)  # else the one command warmed up
    loop_errors = {k: v["error"] for k, v in loop.items() if v["error"]}
    loop_sum = None if loop_errors else \
        float(statistics.median(np.sum([v["runs_s"] for v in loop.values()], axis=0)))
    # in-process: load + render + PNG of each scene in this (warm) process
    x3dtrace = _x3dtrace()
    w, h = DEFAULT_W, DEFAULT_H
    inproc_dir = tmp / "s5_inproc"
    inproc_dir.mkdir(exist_ok=True)
    sums, per_scene, inproc_error = [], {p.stem: [] for p in paths}, None
    try:
        for k in range(runs + 1):                    # the first pass warms up, untimed
            total = 0.0
            for p in paths:
                t0 = time.perf_counter()
                image = x3dtrace.load(p).render(w, h, spp=DEFAULT_SPP)
                x3dtrace.save_png(image, inproc_dir / f"{p.stem}.png")
                dt = time.perf_counter() - t0
                total += dt
                if k:
                    per_scene[p.stem].append(dt)
            if k:
                sums.append(total)
    except Exception as exc:                             # noqa: BLE001 - reported, not raised
        inproc_error = f"{type(exc).__name__}: {exc}"
    inproc = float(statistics.median(sums)) if sums and not inproc_error else None
    multi_s = multi["median_s"] if multi else None
    r = multi_s / inproc if multi_s and inproc else None
    check(ctx["checks"], f"5. one command for {len(paths)} scenes ÷ sum in-process ≤ "
          f"{TARGETS['multi_over_inprocess']}", r,
          lambda v: v <= TARGETS["multi_over_inprocess"])
    result.update(inprocess_sum_s=inproc, inprocess_error=inproc_error,
                  inprocess_per_scene_s={k: float(statistics.median(v)) if v else None
                                         for k, v in per_scene.items()},
                  shell_loop_sum_s=loop_sum, shell_loop_errors=loop_errors,
                  multi_over_inprocess=r,
                  loop_over_multi=loop_sum / multi_s if loop_sum and multi_s else None)
    out("| | wall |")
    out("|---|---|")
    if supported:
        out(f"| one `x3dtrace render A B … -o DIR/{{stem}}.png` (median of {runs}) | "
            f"{fmt_row_time(multi)} |")
    elif result["multi"]["refused"]:
        out(f"| one `x3dtrace render A B …` | not supported yet ({result['multi']['error']}) |")
    else:
        out(f"| one `x3dtrace render A B …` | failed: {result['multi']['error']} |")
    out(f"| sum of in-process load + render + PNG (warm process, median of {runs}) | "
        + (f"failed: {inproc_error}" if inproc_error else fmt_s(inproc)) + " |")
    out(f"| shell loop, one process per scene (sum, median of {runs}) | "
        + (f"failed: {next(iter(loop_errors.values()))}" if loop_errors else fmt_s(loop_sum))
        + " |")
    out(f"one command ÷ sum in-process: {fmt_ratio(r)}; shell loop ÷ one command: "
        f"{fmt_ratio(result['loop_over_multi'])}")
    return result


def section6(ctx) -> dict:
    """Animation: serial vs --jobs 2."""
    tmp, runs, out = ctx["tmp"], ctx["runs"], ctx["out"]
    out("\n## 6. Animation: serial vs --jobs 2 (320x240, spp 1, whole processes, "
        f"median of {runs}) [jobs ≥ serial]")
    cli = x3dtrace_command()
    result = {}
    lines = []
    for name, folder, frames, quick_frames in ANIMATIONS:
        path = COURSE / folder / f"{Path(folder).name}.x3d"
        if not path.exists():
            lines.append(f"| {name} | skipped: {path} is absent | | | |")
            result[name] = {"skipped": f"{path} is absent"}
            continue
        n = quick_frames if ctx["quick"] else frames
        jobs = {}
        for label, extra in (("serial", []), ("jobs 2", ["--jobs", "2"])):
            frames_dir = tmp / f"s6_{name}_{label.replace(' ', '')}"
            cmd = cli + ["animate", str(path), "--size", "320x240", "--spp", "1", "-q", *extra,
                         "-o", str(frames_dir / "f_%04d.png")]
            jobs[label] = dict(cmd=cmd + ["--frames", str(n)], warmup_cmd=cmd + ["--frames", "2"],
                               cwd=tmp, before=lambda d=frames_dir: shutil.rmtree(
                                   d, ignore_errors=True))
        log(f"section 6: {name}, {n} frames")
        rows = measure(jobs, runs)              # the warm-up renders 2 frames
        fps = {k: (n / v["median_s"] if v["median_s"] else None) for k, v in rows.items()}
        result[name] = {"scene": str(path.relative_to(COURSE)), "frames": n, "rows": rows,
                        "fps": fps}
        check(ctx["checks"], f"6. {name}: --jobs 2 frames/s ≥ serial",
              None if None in fps.values() else fps["jobs 2"] / fps["serial"],
              lambda v: v >= 1.0)
        cells = [fmt_row_time(rows[k]) + (f" ({fps[k]:.1f} frames/s)" if fps[k] else "")
                 for k in ("serial", "jobs 2")]
        lines.append(f"| {name} | {n} | {cells[0]} | {cells[1]} | "
                     f"{fmt_ratio(ratio(rows['serial'], rows['jobs 2']))} |")
    out("| scene | frames | serial | --jobs 2 | jobs 2 ÷ serial frames/s |")
    out("|---|---|---|---|---|")
    for line in lines:
        out(line)
    return result


SECTIONS = {1: section1, 2: section2, 3: section3, 4: section4, 5: section5, 6: section6}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=None,
                    help="runs per figure, medians reported (default 5, 2 with --quick)")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: 2 runs unless --runs, 24 animation frames")
    ap.add_argument("--only", default="1,2,3,4,5,6",
                    help="comma-separated sections to run (default all: 1,2,3,4,5,6)")
    ap.add_argument("--json", action="store_true",
                    help="print the figures as JSON (the tables go to stderr)")
    args = ap.parse_args(argv)
    try:
        only = sorted({int(s) for s in args.only.split(",") if s.strip()})
    except ValueError:
        ap.error(f"--only: a comma-separated list of section numbers, not {args.only!r}")
    if not only or any(s not in SECTIONS for s in only):
        ap.error(f"--only: sections are 1-6, not {args.only!r}")
    runs = args.runs if args.runs is not None else (2 if args.quick else 5)
    if runs < 1:
        ap.error("--runs must be at least 1")
    out = log if args.json else (lambda *parts: print(*parts, flush=True))
    info = machine()
    out(f"machine: {info['cpu']}, {info['cpus_available']} CPUs available "
        f"({info['cpu_count']} online), Python {info['python']}, numba {info['numba']}, "
        f"numpy {info['numpy']}, embreex {info['embreex']}; x3dtrace {info['x3dtrace']} "
        f"at {info['commit']}; load average {info['load_average'][0]:.1f}")
    out(f"command: {' '.join(x3dtrace_command())}; {runs} run(s) per figure"
        + (", quick" if args.quick else ""))
    report = {"machine": info, "runs": runs, "quick": args.quick, "sections": {},
              "checks": {}}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="x3dtrace-bench-startup-") as tmp:
        ctx = {"tmp": Path(tmp), "runs": runs, "quick": args.quick, "out": out,
               "checks": report["checks"], "machine": info}
        for number in only:
            t0 = time.perf_counter()
            try:
                section = SECTIONS[number](ctx)
            except Exception as exc:                     # noqa: BLE001 - reported, not raised
                out(f"\n## {number}. failed: {type(exc).__name__}: {exc}")
                section = {"error": f"{type(exc).__name__}: {exc}"}
            section["seconds"] = time.perf_counter() - t0
            report["sections"][str(number)] = section
    report["seconds"] = time.perf_counter() - t_start
    report["load_average_end"] = list(os.getloadavg())
    out(f"\nchecks (load average now {os.getloadavg()[0]:.1f}, "
        f"{report['seconds']:.0f} s in all):")
    for text, ok in report["checks"].items():
        out(f"  {'n/a ' if ok is None else 'PASS' if ok else 'FAIL'}  {text}")
    if args.json:
        print(json.dumps(report, indent=1, default=float))
    return 0 if all(ok is not False for ok in report["checks"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
