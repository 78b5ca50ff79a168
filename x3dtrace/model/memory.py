"""The memory budget of one render: what its large arrays will take, counted before they
are allocated, so that the limit stops a render and not the operating system.

Each of x3dtrace's limits holds one quantity (texels per image, triangles, pixels);
together, at their limits, they would need far more memory than a machine has (one
8192² texture is 2.9 GB, 50 M triangles 25 GB, a 16384² image 10 GB).  So a render
counts, before allocating them, the bytes of:

* the image: its output planes and the tiles in flight (``x3dtrace.render``);
* each texture it shows (``x3dtrace.textures.texture``): texels × 4 channels × 8 bytes
  × 4/3 for the mip levels, from the file's header before a pixel is decoded;
* each mesh (``x3dtrace.frame.shapes``): triangles × the bytes per triangle of the
  local mesh, the world mesh, Embree's copy and its tree (measured, see
  :data:`x3dtrace.frame.shapes.LOCAL_BYTES_PER_TRIANGLE`), from a bound on the triangle
  count read from the node's fields before tessellating;

and raises an :class:`~x3dtrace.model.errors.X3DError` naming what crossed the limit and
the figures when the sum would exceed :data:`DEFAULT_MAX_MEMORY_BYTES` (or the
``max_memory_bytes`` render option, ``--max-memory``).

The budget is the one :func:`budget` made active for the current thread (a context
variable): the pipeline opens it once per frame and the stages below charge it with
:func:`charge`, which does nothing when no budget is active (a stage used on its own).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
from pathlib import Path

from x3dtrace.model.errors import X3DError

#: A cgroup v2 memory limit (a container's), read by :func:`physical_memory`.
CGROUP_MEMORY_MAX = Path("/sys/fs/cgroup/memory.max")
#: The largest default budget: 4 GiB.
DEFAULT_CAP = 4 << 30


def physical_memory() -> int | None:
    """Bytes of memory this process's machine has (``SC_PHYS_PAGES × SC_PAGE_SIZE``),
    capped by a cgroup v2 memory limit when one is set; None where neither can be read."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        total = None
    try:
        text = CGROUP_MEMORY_MAX.read_text().strip()
        if text != "max":
            limit = int(text)
            total = limit if total is None else min(total, limit)
    except (OSError, ValueError):
        pass
    return total if total is None or total > 0 else None


def default_max_memory() -> int:
    """The default budget: the smaller of 4 GiB and half the machine's memory."""
    total = physical_memory()
    return DEFAULT_CAP if total is None else min(DEFAULT_CAP, total // 2)


#: The default ``max_memory_bytes`` of a render (computed once, at import).
DEFAULT_MAX_MEMORY_BYTES = default_max_memory()


def human(nbytes: float) -> str:
    """``nbytes`` as a short figure: "512 B", "3.2 MiB", "2.86 GiB"."""
    value = float(nbytes)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(value) < 1024 or unit == "TiB":
            if unit == "B":
                return f"{int(value)} B"
            return f"{value:.3g} {unit}"
        value /= 1024
    return f"{value:.3g} TiB"           # pragma: no cover (the loop returns)


#: How the error's breakdown names what each kind of charge is (a key's first element,
#: or the key itself when it is a string).
KINDS = {"image": "image", "depth plane": "image", "planes": "image", "texture": "textures",
         "PixelTexture": "textures", "mesh": "meshes", "instance": "meshes",
         "world mesh padding": "meshes"}


def _kind(key) -> str:
    kind = key if isinstance(key, str) else key[0]
    return KINDS.get(kind, str(kind))


class MemoryBudget:
    """The bytes one render may allocate (``limit``) and what it has counted so far.

    Each charge has a key, ``"kind"`` or ``("kind", …)`` (:data:`KINDS`): charging a key
    again replaces its figure (the same texture shown by two nodes counts once), so a
    charge says "this much is needed for that".
    """

    def __init__(self, limit: int):
        if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
            raise X3DError(f"max_memory_bytes must be a whole number of bytes, at least 1, "
                           f"not {limit!r}")
        self.limit = limit
        self._items: dict = {}            # key → bytes
        self._used = 0                    # their sum (a frame makes a charge per instance)
        #: The most :attr:`used` has been (a charge replaced by a smaller one, such as a
        #: texture's decoding peak by its size, leaves it where it was).
        self.peak = 0

    @property
    def used(self) -> int:
        """Bytes charged so far."""
        return self._used

    def items(self) -> dict:
        """``{key: bytes}`` of every charge (a copy)."""
        return dict(self._items)

    def by_kind(self) -> dict[str, int]:
        """``{kind: bytes}`` charged so far ("image", "textures", "meshes" …)."""
        out: dict[str, int] = {}
        for key, nbytes in self._items.items():
            out[_kind(key)] = out.get(_kind(key), 0) + nbytes
        return out

    def charge(self, key, nbytes: int, what, loc=None, node=None,
               field: str | None = None) -> None:
        """Count ``nbytes`` for ``key``, or raise an X3DError naming ``what`` (and the
        file place ``loc``, ``node``, ``field`` where given), its size, what is counted
        already and the limit, when the total would exceed :attr:`limit`; nothing is
        counted then.  ``what`` and ``node`` may be functions of no argument returning
        the text (called only for the error: a frame makes a charge per instance)."""
        nbytes = max(0, int(nbytes))
        before = self._used - self._items.get(key, 0)
        if before + nbytes > self.limit:
            what = what() if callable(what) else what
            node = node() if callable(node) else node
            others = dict(self.by_kind())
            if key in self._items:
                others[_kind(key)] -= self._items[key]
            parts = ", ".join(f"{kind} {human(n)}" for kind, n in others.items() if n)
            already = f" beside the {human(before)} this render needs already ({parts})" \
                if before else ""
            raise X3DError(f"{what} would take {human(nbytes)}{already}, over the memory "
                           f"budget of {human(self.limit)} (raise it with --max-memory or "
                           "the max_memory_bytes option)", loc, node, field)
        self._items[key] = nbytes
        self._used = before + nbytes
        self.peak = max(self.peak, self._used)


_ACTIVE: contextvars.ContextVar[MemoryBudget | None] = contextvars.ContextVar(
    "x3dtrace_memory_budget", default=None)


def current() -> MemoryBudget | None:
    """The budget active in this thread, or None."""
    return _ACTIVE.get()


@contextlib.contextmanager
def budget(limit: int):
    """Make a :class:`MemoryBudget` of ``limit`` bytes active while the block runs, and
    yield it; inside another budget's block, yield that one (an outer caller that
    charged its own planes first keeps them counted)."""
    active = _ACTIVE.get()
    if active is not None:
        yield active
        return
    made = MemoryBudget(limit)
    token = _ACTIVE.set(made)
    try:
        yield made
    finally:
        _ACTIVE.reset(token)


def charge(key, nbytes: int, what, loc=None, node=None, field: str | None = None) -> None:
    """:meth:`MemoryBudget.charge` on the active budget; nothing without one."""
    active = _ACTIVE.get()
    if active is not None:
        active.charge(key, nbytes, what, loc, node, field)
