"""Errors and warnings that name where in a scene file the problem is.

Every diagnostic x3dtrace gives about a scene carries a :class:`FileLoc`
(file and line) and, where it applies, the node type, its DEF name and the
field.  The command line prints ``str(error)`` as its one-line message.
"""

from __future__ import annotations

import dataclasses
import warnings


@dataclasses.dataclass(frozen=True)
class FileLoc:
    """A place in a scene file: ``path`` and 1-based ``line`` (0 = unknown)."""

    path: str = "<string>"
    line: int = 0

    def __str__(self) -> str:
        return f"{self.path}:{self.line}" if self.line else self.path


def _where(loc: FileLoc | None, node: str | None, field: str | None) -> str:
    parts = []
    if loc is not None:
        parts.append(str(loc))
    subject = ""
    if node:
        subject = node
    if field:
        subject = f"{subject}.{field}" if subject else field
    if subject:
        parts.append(subject)
    return ": ".join(parts)


class X3DError(ValueError):
    """A scene that cannot be rendered as written (bad XML, bad field value, …).

    Attributes ``loc``, ``node`` and ``field`` say where; ``reason`` says what.
    """

    def __init__(self, reason: str, loc: FileLoc | None = None,
                 node: str | None = None, field: str | None = None):
        self.reason = reason
        self.loc = loc
        self.node = node
        self.field = field
        where = _where(loc, node, field)
        super().__init__(f"{where}: {reason}" if where else reason)


class X3DWarning(UserWarning):
    """Something in a scene that x3dtrace ignores or approximates."""


class GeometryError(ValueError):
    """Raised by geometry builders that see plain arrays, not nodes.

    ``field`` names the X3D field at fault; the caller, which knows the node
    and its file location, turns it into an :class:`X3DError`.
    """

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


def warn(reason: str, loc: FileLoc | None = None, node: str | None = None,
         field: str | None = None) -> None:
    """Issue an :class:`X3DWarning` naming file:line, node and field."""
    where = _where(loc, node, field)
    warnings.warn(X3DWarning(f"{where}: {reason}" if where else reason), stacklevel=2)
