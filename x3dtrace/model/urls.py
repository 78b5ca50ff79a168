"""URLs in scene files (Inline, ExternProto, ImageTexture): local files only.

One rule for all of them: network URLs are never fetched (a warning), ``file:``
prefixes are stripped, the path is resolved against the containing file's folder
(``..`` and symlinks included) and must lie under one of the allowed folders —
the scene's own and any given with ``--allow-outside``.
"""

from __future__ import annotations

from pathlib import Path

from x3dtrace.model.errors import warn


def is_under(path: Path, folder: Path) -> bool:
    """Is ``path`` inside ``folder`` (both already resolved)?"""
    try:
        path.relative_to(folder)
    except ValueError:
        return False
    return True


def resolve_local(url: str, base: Path, roots, loc, label) -> Path | None:
    """``url`` as a resolved local path under one of ``roots``, or None with a warning.

    roots : resolved folders files may be read from.  The path need not exist.
    """
    low = url.lower()
    if "://" in url and not low.startswith("file://"):
        warn(f"URL {url[:80]!r} is not fetched (x3dtrace never uses the network)", loc, label,
             "url")
        return None
    path = url[7:] if low.startswith("file://") else url[5:] if low.startswith("file:") \
        else url
    try:
        target = (base / path).resolve()
    except (OSError, RuntimeError, ValueError) as exc:     # a symlink loop, a NUL byte
        warn(f"URL {url[:60]!r} cannot be resolved ({exc.__class__.__name__}); not read",
             loc, label, "url")
        return None
    if not any(is_under(target, Path(root)) for root in roots):
        warn(f"URL {url[:80]!r} reaches outside the scene's folder; not read (allow it with "
             "--allow-outside DIR)", loc, label, "url")
        return None
    return target


def is_file(path: Path, url: str, loc, label) -> bool:
    """``path.is_file()``, with a warning instead of an OSError (e.g. a name over NAME_MAX)."""
    try:
        return path.is_file()
    except (OSError, ValueError) as exc:
        warn(f"URL {url[:60]!r} cannot be a file here ({exc.__class__.__name__})", loc, label,
             "url")
        return False
