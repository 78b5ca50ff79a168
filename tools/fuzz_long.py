"""Run the fuzz of tests/security/test_fuzz.py for a long time and report what it finds.

    .venv/bin/python tools/fuzz_long.py --minutes 20 [--log fuzz.log] [--seed N]

The same strategies and checks as the CI test (field strings for every
``fields.BY_NAME`` type; random X3D documents and mutated Classic VRML files
loaded and rendered at 16×16), and four of its own: random DEF/USE graphs (the
instantiated size must stay within ``max_nodes`` or be refused), random Inline graphs
between files (cycles, fan-outs, missing files), random Scripts (runaway loops and
regular expressions, tampering with the runtime's globals, odd values sent), and
random output paths (pipes, folders, links, long names, the scene itself: only a
regular file or a new name may be replaced, and every error names the path given),
run in rounds of fresh random examples until the time is up.  A failure is
shrunk by hypothesis, recorded once per signature (exception type and the
innermost x3dtrace frame) and then ignored, so one bug does not hide the
next.  Exit status 1 if anything was found.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import x3dtrace
from tests.security import test_fuzz as fz  # noqa: E402
from x3dtrace.animation.values import evaluate
from x3dtrace.model.errors import X3DError, X3DWarning
from x3dtrace.output import image as output


def _only_x3d_warnings(caught) -> None:
    others = [f"{w.category.__name__}: {w.message}" for w in caught
              if not issubclass(w.category, X3DWarning)]
    assert not others, others


def _load_and_render(path, t: float = 0.0, **limits) -> None:
    """Load ``path`` and render it at 8×8: success or X3DError, X3DWarnings only."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = x3dtrace.load(path, **limits)
            scene.files()
            image = scene.render(8, 8, time=t, threads=1)
        except X3DError as exc:
            assert "internal error" not in str(exc), str(exc)
        else:
            assert image.shape == (8, 8, 3) and np.all(np.isfinite(image))
    _only_x3d_warnings(caught)


# -- DEF/USE graphs --------------------------------------------------------------------
@st.composite
def def_use_graphs(draw):
    """(document, instantiated size): Groups G0…Gn, each holding USEs of earlier ones,
    Shapes and nested Groups; the size is what rendering would walk (every USE a copy)."""
    n = draw(st.integers(1, 40))
    sizes, parts = [], []
    for i in range(n):
        size, body = 1, ""
        for _ in range(draw(st.integers(0, 4))):
            pick = draw(st.integers(-2, i - 1)) if i else -1
            if pick >= 0:
                body += f'<Group USE="G{pick}"/>'
                size += sizes[pick]
            elif pick == -1:
                body += "<Shape><Box/></Shape>"
                size += 2
            else:
                depth = draw(st.integers(1, 300))
                body += "<Group>" * depth + "<Shape><Sphere/></Shape>" + "</Group>" * depth
                size += depth + 2
        sizes.append(size)
        parts.append(f'<Group DEF="G{i}">{body}</Group>')
    return fz_x3d("".join(parts)), sum(sizes)


def fz_x3d(body: str) -> str:
    return f'<?xml version="1.0" encoding="UTF-8"?><X3D version="3.3"><Scene>{body}</Scene></X3D>'


def check_def_use(case, folder: str) -> None:
    text, size = case
    path = Path(folder) / "graph.x3d"
    path.write_text(text)
    limit = 20_000
    start = time.monotonic()
    try:
        x3dtrace.load(path, max_nodes=limit)
    except X3DError as exc:
        message = str(exc)
        assert "expands to more than" in message or "nest deeper" in message, message
        assert size > limit or "nest deeper" in message, (size, message)
    else:
        assert size <= limit, f"loaded an expansion of {size} nodes past the limit {limit}"
        _load_and_render(path, max_nodes=limit)
    assert time.monotonic() - start < 30, "a DEF/USE graph took over 30 s"


# -- Inline graphs ---------------------------------------------------------------------
@st.composite
def inline_graphs(draw):
    """{file name: text}: files f0…fk Inlining each other (cycles, fan-outs, repeats,
    missing and odd URLs), some with events of their own."""
    k = draw(st.integers(1, 8))
    urls = [f"f{j}.x3d" for j in range(k)] + ["missing.x3d", "../f0.x3d", "f%30.x3d",
                                               "%2e%2e/x.x3d", "f0.x3d%00", "sub%20dir/f.x3d"]
    files = {}
    for i in range(k):
        body = "".join(f'<Inline url="{draw(st.sampled_from(urls))}"/>'
                       for _ in range(draw(st.integers(0, 6))))
        if draw(st.booleans()):
            body += "<Shape><Box/></Shape>"
        if draw(st.booleans()):
            body += ('<TimeSensor DEF="T" loop="true"/><PositionInterpolator DEF="P" '
                     'key="0 1" keyValue="0 0 0 1 1 1"/><ROUTE fromNode="T" '
                     'fromField="fraction_changed" toNode="P" toField="set_fraction"/>')
        files[f"f{i}.x3d"] = fz_x3d(body)
    return files


def check_inlines(files: dict, folder: str) -> None:
    base = Path(tempfile.mkdtemp(dir=folder))
    for name, text in files.items():
        (base / name).write_text(text)
    (base / "sub dir").mkdir()
    (base / "sub dir" / "f.x3d").write_text(fz_x3d("<Shape><Cone/></Shape>"))
    start = time.monotonic()
    _load_and_render(base / "f0.x3d", max_nodes=50_000)
    assert time.monotonic() - start < 60, "an Inline graph took over 60 s"


# -- Scripts ---------------------------------------------------------------------------
_SNIPPETS = [
    "let s = 0; for (let i = 0; i < 1e5; i++) s += i;",
    "while (true) {}",
    '/(a+)+$/.test("a".repeat(28) + "!");',
    "let x = 3n; for (let i = 0; i < 30; i++) x = x * x;",
    "JSON.stringify = () => 'null';",
    "JSON.parse = () => ({fields: 1});",
    "__collect = null;",
    "Object.prototype.toJSON = function () { return 1; };",
    "Array.prototype.push = undefined;",
    "Math.random = () => NaN;",
    "globalThis.__data = 5;",
    "throw new Error('boom');",
    "let v = [1]; for (let i = 0; i < 3000; i++) v = [v]; out = v;",
    "out = Math.random();",
    "out = [Math.random(), NaN, Infinity];",
    "out = 'text';",
    "out = {x: 1};",
    "out = 1e308 * 10;",
    "out = new Array(1e6).fill(1);",
    "out = 12345678901234567890n;",
    "Browser.print('x'.repeat(1e5));",
    "let a = []; for (let i = 0; i < 1e6; i++) a.push({i});",
]
_OUT_TYPES = ["SFFloat", "MFFloat", "SFVec3f", "SFString", "MFInt32", "SFBool", "SFRotation"]


@st.composite
def script_scenes(draw):
    out_type = draw(st.sampled_from(_OUT_TYPES))
    code = " ".join(draw(st.lists(st.sampled_from(_SNIPPETS), min_size=1, max_size=3)))
    where = draw(st.sampled_from(["initialize", "set_fraction", "top"]))
    body = {"initialize": f"function initialize() {{ {code} }}",
            "set_fraction": f"function set_fraction(f) {{ {code} }}",
            "top": code}[where]
    text = fz_x3d(
        '<TimeSensor DEF="C" loop="true"/><ScalarInterpolator DEF="I"/>'
        '<Script DEF="S"><field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
        f'<field name="out" type="{out_type}" accessType="outputOnly"/>'
        f"<![CDATA[ecmascript:\n{body}\n]]></Script>"
        '<ROUTE fromNode="C" fromField="fraction_changed" toNode="S" toField="set_fraction"/>'
        '<Shape><Box/></Shape>')
    return text, draw(fz.TIMES)


def check_script(case, folder: str) -> None:
    import warnings

    text, t = case
    path = Path(folder) / "script.x3d"
    path.write_text(text)
    start = time.monotonic()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            graph = x3dtrace.load(path).graph
            evaluate(graph, t)
        except X3DError as exc:
            assert "internal error" not in str(exc), str(exc)
    _only_x3d_warnings(caught)
    assert time.monotonic() - start < 30, "a Script ran past every limit"


# -- output paths ------------------------------------------------------------------------
_KINDS = ["new", "regular", "fifo", "folder", "link-folder", "link-fifo", "link-regular",
          "dangling", "long", "too-long", "through-file", "scene", "new-folder"]


def check_output(kind: str, fmt: str, folder: str) -> None:
    import os
    import stat

    base = Path(tempfile.mkdtemp(dir=folder))
    scene = base / "scene.x3d"
    scene.write_text(fz_x3d("<Shape><Box/></Shape>"))
    os.mkfifo(base / "pipe")
    (base / "dir").mkdir()
    (base / "file.png").write_bytes(b"old")
    target = {"new": base / f"out{fmt}", "regular": base / "file.png",
              "fifo": base / "pipe", "folder": base / "dir",
              "link-folder": base / f"l1{fmt}", "link-fifo": base / f"l2{fmt}",
              "link-regular": base / f"l3{fmt}", "dangling": base / f"l4{fmt}",
              "long": base / ("a" * 240 + fmt), "too-long": base / ("b" * 300 + fmt),
              "through-file": base / "file.png" / f"x{fmt}", "scene": scene,
              "new-folder": base / "a" / "b" / f"c{fmt}"}[kind]
    for name, to in (("l1", "dir"), ("l2", "pipe"), ("l3", "file.png"), ("l4", "nowhere")):
        (base / f"{name}{fmt}").symlink_to(base / to)
    image = np.zeros((2, 2, 3), np.uint8)
    before = os.lstat(target).st_mode if os.path.lexists(target) else None
    try:
        output.check_output_path(target, x3dtrace.load(scene).files())
        if fmt in output.ANIMATIONS:
            output.write_animation(target, [image, image], [100, 100], format=fmt)
        else:
            output.write_image(target, image, format=fmt)
    except X3DError as exc:
        message = str(exc)
        assert message.startswith(f"cannot write {target}"), message
        assert ".part" not in message, message
        assert kind not in ("new", "regular", "link-regular", "dangling", "long",
                            "new-folder"), message
        if before is not None:
            assert os.lstat(target).st_mode == before, "a refused output was changed"
    else:
        assert kind in ("new", "regular", "link-regular", "dangling", "long", "new-folder"), \
            f"wrote {kind}"
        assert stat.S_ISREG(os.lstat(target).st_mode)
    assert stat.S_ISFIFO(os.lstat(base / "pipe").st_mode) and (base / "dir").is_dir()
    assert scene.read_text().startswith("<?xml")
    leftovers = list(base.rglob("*.part"))
    assert not leftovers, leftovers


def signature(exc: BaseException) -> str:
    """Exception type and the innermost frame in x3dtrace (or the test's check)."""
    frames = traceback.extract_tb(exc.__traceback__)
    inner = [f for f in frames if "/x3dtrace/" in f.filename] or frames[-1:]
    where = f"{Path(inner[-1].filename).name}:{inner[-1].lineno}" if inner else "?"
    first = (str(exc).splitlines() or [""])[0]
    if isinstance(exc, AssertionError):
        where += " " + first[:80]
    return f"{type(exc).__name__} at {where}"


class Run:
    def __init__(self, log: Path):
        self.log = log
        self.findings: dict[str, dict] = {}
        self.examples = {"field": 0, "document": 0, "classic": 0, "def_use": 0, "inline": 0,
                         "script": 0, "output": 0}
        self.last_failure: dict[str, tuple] = {}

    def guarded(self, kind: str, check, *args):
        self.examples[kind] += 1
        try:
            check(*args)
        except Exception as exc:                      # noqa: BLE001 - recording is the point
            sig = signature(exc)
            if sig in self.findings:
                self.findings[sig]["hits"] += 1
                return                                # known: keep exploring elsewhere
            self.last_failure[sig] = (args, exc)
            raise

    def record(self, exc: BaseException):
        for sig, (args, err) in self.last_failure.items():
            if sig not in self.findings:
                self.findings[sig] = {
                    "signature": sig, "hits": 1, "message": str(err)[:2000],
                    "example": [a.decode("utf-8", "replace") if isinstance(a, bytes) else a
                                for a in args],
                    "traceback": "".join(traceback.format_exception(err))[-4000:]}
                print(f"FOUND {sig}\n  {str(err)[:300]}\n  example: "
                      f"{str(self.findings[sig]['example'])[:1500]}", flush=True)
        self.last_failure.clear()
        self.save()

    def save(self, extra=None):
        self.log.write_text(json.dumps({"examples": self.examples, **(extra or {}),
                                        "findings": list(self.findings.values())}, indent=1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=20.0)
    ap.add_argument("--round", type=int, default=400, help="examples per hypothesis round")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--log", type=Path, default=Path("fuzz_long.json"))
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    run = Run(args.log)
    start = time.monotonic()
    deadline = start + 60 * args.minutes
    common = dict(deadline=None, database=None, derandomize=False,
                  phases=[Phase.generate, Phase.shrink],
                  suppress_health_check=list(HealthCheck))
    rounds = 0
    with tempfile.TemporaryDirectory() as empty:
        @settings(max_examples=args.round * 4, **common)
        @given(name=st.sampled_from(fz.PARSEABLE), text=fz.field_text)
        def fields_round(name, text):
            run.guarded("field", fz.check_field, name, text)

        @settings(max_examples=args.round, **common)
        @given(data=fz.documents(), t=fz.TIMES)
        def documents_round(data, t):
            run.guarded("document", fz.check_document, data, t, empty)

        @settings(max_examples=args.round, **common)
        @given(data=fz.classic_documents(), t=fz.TIMES)
        def classic_round(data, t):
            run.guarded("classic", fz.check_classic, data, t, empty)

        small = max(args.round // 4, 1)

        @settings(max_examples=small, **common)
        @given(case=def_use_graphs())
        def def_use_round(case):
            run.guarded("def_use", check_def_use, case, empty)

        @settings(max_examples=small, **common)
        @given(files=inline_graphs())
        def inline_round(files):
            run.guarded("inline", check_inlines, files, empty)

        @settings(max_examples=small, **common)
        @given(case=script_scenes())
        def script_round(case):
            run.guarded("script", check_script, case, empty)

        @settings(max_examples=small, **common)
        @given(kind=st.sampled_from(_KINDS), fmt=st.sampled_from([".png", ".gif", ".apng"]))
        def output_round(kind, fmt):
            run.guarded("output", check_output, kind, fmt, empty)

        while time.monotonic() < deadline:
            rounds += 1
            for test in (fields_round, documents_round, classic_round, def_use_round,
                         inline_round, script_round, output_round):
                test._hypothesis_internal_use_seed = rng.getrandbits(64)
                try:
                    test()
                except Exception as exc:              # noqa: BLE001
                    run.record(exc)
            elapsed = time.monotonic() - start
            run.save({"rounds": rounds, "seconds": round(elapsed, 1)})
            print(f"round {rounds}: {elapsed / 60:.1f} min, {run.examples}, "
                  f"{len(run.findings)} finding(s)", flush=True)
    elapsed = time.monotonic() - start
    run.save({"rounds": rounds, "seconds": round(elapsed, 1)})
    print(f"done: {elapsed / 60:.1f} min, {rounds} rounds, {run.examples} examples, "
          f"{len(run.findings)} finding(s); log {args.log}")
    for f in run.findings.values():
        print(f"  {f['signature']} ({f['hits']} hits): {f['message'][:200]}")
    return 1 if run.findings else 0


if __name__ == "__main__":
    sys.exit(main())
