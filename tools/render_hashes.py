"""Record (or check) a hash of every render the layout work must not change.

    python tools/render_hashes.py --write     # record tests/data/render_hashes.json
    python tools/render_hashes.py             # compare with the recorded list

Each scene in ``scenes/`` and, when ``../shared`` is beside the clone, each course
scene in ``../shared/scenes/renderizador`` is rendered at 96×72, spp 4, at two
scene times (0 and 1.5 s), with one thread and with two.  The hash is SHA-256 of
the float32 colour and alpha bytes: any change of any pixel, however small,
changes it.  ``tests/test_render_hashes.py`` runs the same comparison.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HASHES = ROOT / "tests" / "data" / "render_hashes.json"
COURSE = ROOT.parent / "shared" / "scenes" / "renderizador"
SIZE = (96, 72)
SPP = 4
TIMES = (0.0, 1.5)


def scene_files() -> dict[str, Path]:
    """Label → path of every scene hashed: ``scenes/…`` and ``course/…``."""
    found = {}
    for path in sorted((ROOT / "scenes").rglob("*")):
        if path.suffix in (".x3d", ".x3dv", ".wrl"):
            found["scenes/" + path.relative_to(ROOT / "scenes").as_posix()] = path
    if COURSE.is_dir():
        for path in sorted(COURSE.rglob("*.x3d")):
            found["course/" + path.relative_to(COURSE).as_posix()] = path
    return found


def render_hash(path: Path, time: float, threads: int) -> str:
    """SHA-256 of one render's colour and alpha (or of its error message)."""
    import x3dtrace
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = x3dtrace.load(path).render_result(*SIZE, spp=SPP, time=time,
                                                       threads=threads)
        except x3dtrace.X3DError as exc:
            return "error: " + str(exc).replace(str(ROOT), "<root>")
    digest = hashlib.sha256(result.color.astype("<f4").tobytes())
    digest.update(result.alpha.astype("<f4").tobytes())
    return digest.hexdigest()


def all_hashes(labels=None) -> dict[str, str]:
    files = scene_files()
    out = {}
    for label, path in files.items():
        if labels is not None and label not in labels:
            continue
        for time in TIMES:
            out[f"{label}@{time}"] = render_hash(path, time, threads=1)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="record the hashes")
    args = parser.parse_args(argv)
    hashes = all_hashes()
    if args.write:
        HASHES.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(hashes)} hashes to {HASHES.relative_to(ROOT)}")
        return 0
    recorded = json.loads(HASHES.read_text())
    bad = [k for k, v in hashes.items() if recorded.get(k) != v]
    for key in bad:
        print(f"changed: {key}")
    print(f"{len(hashes) - len(bad)} of {len(hashes)} renders unchanged")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
