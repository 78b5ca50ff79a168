"""URLs in scene files (Inline, ExternProto, Script, textures): local files only.

One rule for all of them: network URLs are never fetched (a warning), ``file:``
prefixes are stripped, percent escapes are decoded (RFC 3986 2.1: ``a%20b.png`` is the
file ``a b.png``, as UTF-8), and the decoded path is resolved against the containing
file's folder (``..`` and symlinks included) and must lie under one of the allowed
folders — the scene's own and any given with ``--allow-outside``.  So the folder rule
sees the real path: ``%2e%2e/`` is ``../``.  A malformed escape (``%`` not followed by
two hexadecimal digits), an escape that is not UTF-8 and a NUL byte (``%00``) are
warned about and the URL is not read.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from urllib.parse import unquote

from x3dtrace.model.errors import FileLoc, warn


def is_under(path: Path, folder: Path) -> bool:
    """Is ``path`` inside ``folder`` (both already resolved)?"""
    try:
        path.relative_to(folder)
    except ValueError:
        return False
    return True


def local_part(url: str) -> str | None:
    """The path part of a local URL (``file:`` / ``file://`` stripped); None for a
    network URL."""
    low = url.lower()
    if "://" in url and not low.startswith("file://"):
        return None
    return url[7:] if low.startswith("file://") else url[5:] if low.startswith("file:") \
        else url


_BAD_ESCAPE = re.compile(r"%(?![0-9A-Fa-f]{2})")


class URLError(ValueError):
    """A local URL whose path cannot be decoded (the reason is the message)."""


def decode_path(path: str) -> str:
    """The path part of a local URL with its percent escapes decoded (RFC 3986 2.1,
    UTF-8).  Raises :class:`URLError` for a malformed escape, bytes that are not
    UTF-8, or a NUL character (no file name holds one)."""
    bad = _BAD_ESCAPE.search(path)
    if bad:
        raise URLError(f"malformed percent escape {path[bad.start():bad.start() + 3]!r} "
                       "(a '%' must be followed by two hexadecimal digits; write a '%' as "
                       "'%25')")
    if "%" in path:
        try:
            path = unquote(path, encoding="utf-8", errors="strict")
        except UnicodeDecodeError:
            raise URLError("its percent escapes are not UTF-8") from None
    if "\x00" in path:
        raise URLError("it holds a NUL character (%00)")
    return path


def local_path(url: str) -> str | None:
    """The decoded file path of a local URL (:func:`local_part`, then
    :func:`decode_path`); None for a network URL.  Raises :class:`URLError`."""
    path = local_part(url)
    return None if path is None else decode_path(path)


def resolve_local(url: str, base: Path, roots, loc, label, report=warn) -> Path | None:
    """``url`` as a resolved local path under one of ``roots``, or None with a warning.

    roots : resolved folders files may be read from.  The path need not exist.
    report : called as :func:`~x3dtrace.model.errors.warn` is for each problem (a
        no-op to resolve quietly, as listing a scene's files does)
    """
    path = local_part(url)
    if path is None:
        report(f"URL {url[:80]!r} is not fetched (x3dtrace never uses the network)", loc,
               label, "url")
        return None
    try:
        path = decode_path(path)
    except URLError as exc:
        report(f"URL {url[:80]!r} cannot be read: {exc}", loc, label, "url")
        return None
    try:
        target = (base / path).resolve()
    except (OSError, RuntimeError, ValueError) as exc:     # a symlink loop, a NUL byte
        report(f"URL {url[:60]!r} cannot be resolved ({exc.__class__.__name__}); not read",
               loc, label, "url")
        return None
    if not any(is_under(target, Path(root)) for root in roots):
        report(f"URL {url[:80]!r} reaches outside the scene's folder; not read (allow it with "
               "--allow-outside DIR)", loc, label, "url")
        return None
    return target


def is_file(path: Path, url: str, loc, label, report=warn) -> bool:
    """``path.is_file()``, with a warning instead of an OSError (e.g. a name over NAME_MAX)."""
    try:
        return path.is_file()
    except (OSError, ValueError) as exc:
        report(f"URL {url[:60]!r} cannot be a file here ({exc.__class__.__name__})", loc,
               label, "url")
        return False


def quiet(*_args, **_kwargs) -> None:
    """A ``report`` for :func:`resolve_local` that says nothing."""


@dataclasses.dataclass(frozen=True)
class FileRead:
    """One file read on behalf of a scene, as the code that opens it records it (the
    loader, the Script loader; texture URLs as rendering resolves them).

    path : the resolved file
    url : the URL that named it, as written ("" for the scene file itself)
    base : the (resolved) folder ``url`` was resolved against; None for the scene file
    loc, label, field : where ``url`` is written (file:line, node, field), for messages
    """

    path: Path
    url: str = ""
    base: Path | None = None
    loc: FileLoc | None = None
    label: str | None = None
    field: str = "url"

    def copy_problem(self) -> str | None:
        """Why ``url`` would name another file in a copy of the folders (it is absolute, or
        it passes through a symbolic link), or None when a copy resolves it the same."""
        if not self.url or self.base is None:
            return None
        try:
            local = local_path(self.url) or ""
        except URLError:
            local = local_part(self.url) or ""
        if os.path.isabs(local):
            return "is absolute"
        if os.path.normpath(os.path.join(self.base, local)) != str(self.path):
            return f"reaches {self.path} through a symbolic link"
        return None
