#!/usr/bin/env python3
"""Render every scene in ``scenes/`` into small pictures for the docs: ``docs/gallery/``.

    python tools/gallery.py [--out docs/gallery] [--size 240x180] [--spp 4] [--check]

Each ``.x3d``, ``.x3dv`` and ``.wrl`` file in ``scenes/``, ``scenes/coverage/`` and
``scenes/bench/`` (except :data:`SKIP`: files that are not pictures) is loaded with
:func:`x3dtrace.load`, rendered with :meth:`Scene.render` at the time in :data:`TIMES`
(animated scenes at a moment that shows their animation, else t = 0) and written as an
8-bit RGB PNG, ``round(clamp(I, 0, 1)·255)`` (:func:`x3dtrace.to_8bit`), named after its
path (``coverage/text.x3d`` → ``coverage-text.png``, ``cube.wrl`` → ``cube-wrl.png``).
The scenes in :data:`HERO` are also rendered larger, for the README's first screen.
``index.md`` lists them in a table with a one-line caption each: the scene's
``<meta name="description">``, else the first sentence of its first comment (``<!-- -->``,
or ``#`` lines after the header of a Classic file), else the file name.

The output is deterministic: the same sources give the same bytes on every run (the
renderer is deterministic, the PNGs are written without a timestamp or any other
metadata and with fixed zlib settings), so rerunning with the same Pillow and zlib
leaves ``git status`` clean.  A scene that fails to load or render is reported on stderr
and left out; its warnings are printed but do not stop it.  ``--check`` writes nothing and exits 1 when a committed file
differs from what the tool would write (or is missing or extra).  Exit status 2 when a
scene failed.
"""

from __future__ import annotations

import argparse
import html
import io
import re
import sys
import warnings
from pathlib import Path

from PIL import Image

import x3dtrace
from x3dtrace.model.errors import X3DError, X3DWarning

ROOT = Path(__file__).resolve().parents[1]
#: The folders whose scenes are rendered (not recursively), relative to the repository.
FOLDERS = ("scenes", "scenes/coverage", "scenes/bench")
SUFFIXES = (".x3d", ".x3dv", ".wrl")
#: Scene files that are not pictures: path relative to the repository → why.
SKIP = {
    "scenes/coverage/proto_lib.x3d": "a prototype library for proto_extern.x3d, no scene",
}
#: Seconds after load at which an animated scene is shown (others: 0).
TIMES = {
    "scenes/spline.x3d": 4.0,                       # the course question: t = 4 s
    "scenes/coverage/proto_spinner.x3d": 0.4,
    "scenes/coverage/script_orbit.x3d": 0.5,
    "scenes/coverage/script_orbit.x3dv": 0.5,
    "scenes/coverage/script_file.x3d": 1.0,
}
#: Larger pictures for the README's first screen: scene → (image name, size).
HERO = {"scenes/demo.x3d": ("demo-480x360.png", (480, 360))}
#: Captions for scenes whose own description is out of date or too long for a line (the
#: description is the scene author's; these say what the picture shows today).
CAPTIONS = {
    "scenes/coverage/geometry2d.x3d": "All eight Geometry2D nodes: the filled ones traced, "
                                      "the line and point ones drawn over them.",
    "scenes/bench/primitives.x3d": "The four X3D primitives, transformed, an open two-sided "
                                   "cup and a Cone without its base, under a DirectionalLight "
                                   "and a PointLight: the speed/accuracy study's scene.",
    "scenes/bench/spheres_sizes.x3d": "Twelve spheres from 400 down to 1 pixel in radius "
                                      "(at 2048x1024): the adaptive tessellation test.",
}


def scene_files(root: Path = ROOT) -> list[Path]:
    """The scenes to render, relative to ``root``, in a fixed order (folder, then name)."""
    found = []
    for folder in FOLDERS:
        for path in sorted((root / folder).iterdir()):
            rel = path.relative_to(root)
            if path.is_file() and path.suffix in SUFFIXES and rel.as_posix() not in SKIP:
                found.append(rel)
    return found


def image_name(rel: Path) -> str:
    """``scenes/coverage/text.x3d`` → ``coverage-text.png``; ``scenes/cube.wrl`` →
    ``cube-wrl.png`` (the suffix is kept unless it is .x3d, so no two names clash)."""
    parts = list(rel.parent.parts[1:]) + [rel.stem]
    if rel.suffix != ".x3d":
        parts.append(rel.suffix[1:])
    return "-".join(parts) + ".png"


def _first_sentence(text: str) -> str:
    text = " ".join(text.split())
    match = re.match(r"(.+?[.!?])(\s|$)", text)
    return match.group(1) if match else text


def caption(path: Path, rel: str) -> str:
    """One line about the scene: :data:`CAPTIONS`, its ``<meta name="description">``,
    the first sentence of its first comment, or its file name."""
    if rel in CAPTIONS:
        return CAPTIONS[rel]
    text = path.read_text(encoding="utf-8", errors="replace")
    meta = re.search(r'<meta\s+name="description"\s+content="([^"]*)"', text)
    if meta:
        line = html.unescape(meta.group(1))
    else:
        comment = re.search(r"<!--(.*?)-->", text, re.DOTALL)
        if comment:
            line = comment.group(1)
        else:                                   # Classic: '#' lines after the header
            lines = text.splitlines()[1:]
            hashes = []
            for ln in lines:
                if not ln.startswith("#"):
                    break
                hashes.append(ln[1:])
            line = " ".join(hashes)
    # "(issue 8 coverage…)" is the project's bookkeeping, not news for a reader.
    line = re.sub(r"\s*\(issue \d+ coverage[^)]*\)", "", line)
    line = _first_sentence(line)
    return line or path.name


def encode_png(rgb) -> bytes:
    """(h, w, 3) uint8 → PNG bytes: no metadata, fixed compression, so reproducible."""
    buffer = io.BytesIO()
    Image.fromarray(rgb, "RGB").save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def render(path: Path, rel: str, size: tuple[int, int], spp: int) -> tuple[bytes, list[str]]:
    """The scene's PNG bytes and the warnings its load and render gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", X3DWarning)
        scene = x3dtrace.load(path)
        image = scene.render(size[0], size[1], spp=spp, time=TIMES.get(rel, 0.0))
    notes = [str(w.message) for w in caught if issubclass(w.category, X3DWarning)]
    return encode_png(x3dtrace.to_8bit(image)), notes


def index_md(rows: list[tuple[str, str, str, float]], size, spp) -> str:
    """docs/gallery/index.md: (scene path, image name, caption, time) rows, 3 to a line."""
    out = [
        "# Gallery",
        "",
        (f"Every scene in [`scenes/`](../../scenes), rendered at {size[0]}×{size[1]}, "
         f"spp {spp}, by `python tools/gallery.py` (which writes this page; do not edit it "
         "by hand). Animated scenes are shown at the time given under the name. "
         "Back to the [README](../../README.md)."),
        "",
        "| | | |",
        "|---|---|---|",
    ]
    cells = []
    for rel, name, text, t in rows:
        when = f" (t = {t:g} s)" if t else ""
        text = text.replace("|", "\\|")
        cells.append(f"![{rel}]({name})<br>[`{rel.removeprefix('scenes/')}`](../../{rel})"
                     f"{when}<br>{text}")
    for i in range(0, len(cells), 3):
        line = cells[i:i + 3] + [""] * (3 - len(cells[i:i + 3]))
        out.append("| " + " | ".join(line) + " |")
    out += ["", "Not rendered: " + "; ".join(f"`{k.removeprefix('scenes/')}` ({v})"
                                           for k, v in SKIP.items()) + ".", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery")
    parser.add_argument("--size", default="240x180", help="WIDTHxHEIGHT (default 240x180)")
    parser.add_argument("--spp", type=int, default=4, help="samples per pixel (default 4)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the committed files differ")
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    files: dict[str, bytes] = {}
    rows, failed = [], 0
    for rel_path in scene_files():
        rel = rel_path.as_posix()
        try:
            data, notes = render(ROOT / rel_path, rel, size, args.spp)
        except (X3DError, OSError) as exc:
            print(f"error: {rel}: {exc}", file=sys.stderr)
            failed += 1
            continue
        for note in notes:
            print(f"warning: {note}", file=sys.stderr)
        name = image_name(rel_path)
        files[name] = data
        rows.append((rel, name, caption(ROOT / rel_path, rel), TIMES.get(rel, 0.0)))
        print(f"{rel} → {name} ({len(data):,} bytes)", file=sys.stderr)
        if rel in HERO:
            hero_name, hero_size = HERO[rel]
            files[hero_name], _ = render(ROOT / rel_path, rel, hero_size, args.spp)
    files["index.md"] = index_md(rows, size, args.spp).encode("utf-8")
    if args.check:
        have = {p.name for p in args.out.glob("*")} if args.out.is_dir() else set()
        stale = sorted(n for n, b in files.items()
                       if not (args.out / n).is_file() or (args.out / n).read_bytes() != b)
        extra = sorted(have - set(files))
        for name in stale + extra:
            print(f"differs: {args.out / name}", file=sys.stderr)
        return 2 if failed else (1 if stale or extra else 0)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        path = args.out / name
        if not path.is_file() or path.read_bytes() != data:
            path.write_bytes(data)
    total = sum(len(b) for b in files.values())
    print(f"{len(rows)} scenes, {total:,} bytes in {args.out}", file=sys.stderr)
    return 2 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
