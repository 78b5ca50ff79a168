#!/usr/bin/env python3
"""Load and render every scene under some folders; report which node types are missing.

    python tools/node_coverage.py DIR_OR_FILE... [--size 64x48] [--json] [--quiet]

Each ``.x3d``, ``.x3dv`` and ``.wrl`` file (gzipped too: ``.x3dz``, ``.x3dvz``,
``.wrz``, ``*.gz``) is loaded and rendered at a small size, one sample per
pixel, at t = 0.  Per file one line:

* ``rendered``: no warning about an unsupported or unknown node (other
  warnings, e.g. about field values, are counted in brackets);
* ``warned``: rendered, but some node types were not rendered yet or are
  unknown; they are listed by name;
* ``failed``: the file could not be loaded or rendered; the reason, one line.

The closing summary gives the share of files that rendered with no
unsupported/unknown-node warning (the issue's coverage figure) and the node
types that caused warnings, most frequent first.  ``--json`` prints the same
as one JSON document instead.  Exit status 0 (the report is the result).
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import sys
import time
import warnings
from pathlib import Path

import x3dtrace
from x3dtrace.loader.xml import SCENE_SUFFIXES as EXTENSIONS
from x3dtrace.model.errors import X3DWarning

#: Warning texts (from parse.py and flatten.py) that mean "this node type is not handled".
_NODE_WARNINGS = [
    ("unsupported", re.compile(r"(\w+) is not rendered yet; ignored")),
    ("unsupported", re.compile(r"(\w+) is not rendered; the shape is drawn untextured")),
    ("unsupported", re.compile(r"(\w+) is not a geometry node; shape skipped")),
    ("unknown", re.compile(r"unknown node: <(\w+)> ignored")),
    ("unknown", re.compile(r"unknown element <(\w+)> under <X3D>")),
]


def scene_files(paths) -> list[Path]:
    """Every scene file under the given folders (or the files themselves), sorted."""
    out = []
    for p in map(Path, paths):
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            out.extend(f for f in p.rglob("*") if f.suffix.lower() in EXTENSIONS and f.is_file())
    return sorted(set(out))


def classify(messages) -> tuple[dict, list[str]]:
    """({node name: "unsupported"|"unknown"}, other warning messages) of a file's warnings."""
    nodes, other = {}, []
    for text in messages:
        for kind, pattern in _NODE_WARNINGS:
            m = pattern.search(text)
            if m:
                nodes.setdefault(m.group(1), kind)
                break
        else:
            other.append(text)
    return nodes, other


def check(path: Path, size=(64, 48)) -> dict:
    """Load and render one file: {path, status, nodes, warnings, reason, seconds}."""
    start = time.perf_counter()
    reason = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            x3dtrace.load(path).render(*size, spp=1, threads=1)
        except x3dtrace.X3DError as exc:
            reason = str(exc)
        except Exception as exc:             # noqa: BLE001 - the report must go on
            reason = f"{type(exc).__name__}: {exc}"
    messages = [str(w.message) for w in caught if issubclass(w.category, X3DWarning)]
    nodes, other = classify(messages)
    status = "failed" if reason else ("warned" if nodes else "rendered")
    if reason:
        reason = reason.splitlines()[0] if reason.strip() else "failed"
    return {"path": str(path), "status": status, "nodes": nodes, "warnings": len(other),
            "first_warning": other[0] if other else None, "reason": reason,
            "seconds": round(time.perf_counter() - start, 3)}


def summary(results) -> dict:
    n = len(results)
    counts = collections.Counter(r["status"] for r in results)
    by_node = collections.Counter(name for r in results for name in r["nodes"])
    return {"files": n, "rendered": counts["rendered"], "warned": counts["warned"],
            "failed": counts["failed"],
            "clean_share": counts["rendered"] / n if n else 0.0,
            "nodes": dict(by_node.most_common())}


def _line(r, root: Path | None) -> str:
    path = r["path"]
    if root is not None:
        try:
            path = str(Path(path).resolve().relative_to(root))
        except ValueError:
            pass
    if r["status"] == "failed":
        return f"failed    {path}: {r['reason']}"
    extra = f" [{r['warnings']} other warning(s)]" if r["warnings"] else ""
    if r["status"] == "warned":
        names = ", ".join(f"{k} ({v})" for k, v in sorted(r["nodes"].items()))
        return f"warned    {path}: {names}{extra}"
    return f"rendered  {path}{extra}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", help="folders (searched recursively) or files")
    parser.add_argument("--size", default="64x48", help="render size WxH (default 64x48)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--quiet", action="store_true", help="only the summary")
    args = parser.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    files = scene_files(args.paths)
    results = []
    for path in files:
        results.append(check(path, (w, h)))
        if not args.json and not args.quiet:
            print(_line(results[-1], Path.cwd().resolve()), flush=True)
    total = summary(results)
    if args.json:
        print(json.dumps({"summary": total, "files": results}, indent=2, ensure_ascii=False))
        return 0
    print(f"\n{total['files']} files: {total['rendered']} rendered, {total['warned']} warned "
          f"(unsupported/unknown nodes), {total['failed']} failed; "
          f"{100 * total['clean_share']:.1f} % rendered with no unsupported/unknown-node warning")
    if total["nodes"]:
        print("node types that warned (files): " +
              ", ".join(f"{k} {v}" for k, v in total["nodes"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
