"""Compiled kernels: declared once, compiled ahead of time at install or just in time.

A kernel is a numba-compatible Python function in a stage's ``kernels.py``, declared
with its argument types::

    @kernel("f4[:,:] f4[:,:] f4[:] f4[:] f4[:] f4[:,:,:,:]", writes="out")
    def _perspective_directions(sx, sy, right, up, back, out): ...

and helpers it calls with ``@helper`` (``inline=True`` for numba's ``inline="always"``).
Types are ``b1 u1 u2 i4 i8 f4 f8``, arrays written ``dtype[:,:]`` (always
C-contiguous) and an optional ``-> type`` for the result.  Several signature strings
may be given; a call uses the first whose array dtypes and ranks match its arguments
exactly (no implicit casts: a float32 input stays float32, as the kernel was written
for it).

Two routes compile the same source:

* **ahead of time** (:mod:`x3dtrace.kernel_aot`): ``pip install`` compiles every
  declared signature with ``numba.pycc`` into the extension ``x3dtrace._kernels``.
  A process then imports neither numba nor llvmlite, and nothing compiles.  The
  extension records a hash of each stage's ``kernels.py``; if the source changed since
  (an editable install after an edit) the stage falls back to the JIT with a
  :class:`StaleKernelsWarning` (rebuild: ``pip install -e .``).
* **just in time**: ``numba.njit(cache=True, nogil=True)``; the first call of each
  kernel compiles it for the declared types (seconds) and caches it in ``__pycache__`` (numba moves the cache to the
  user's cache folder where the package folder is read-only; ``NUMBA_CACHE_DIR``
  overrides).

``X3DTRACE_KERNELS`` chooses: ``auto`` (default: the extension where present and
current, else JIT), ``aot`` (the extension or an error) or ``jit``.  Both routes
compile with the same flags (no fastmath, the GIL released), so they give the same
bits; ``tests/unit/test_kernel.py`` checks it.

Calls are guarded, because a compiled function trusts its argument types (a
non-contiguous or wrongly typed array would be read as garbage, or crash): inputs that
are not C-contiguous are copied; a dtype or rank that matches no signature, or an
output that is not a writeable C-contiguous array, raises ``TypeError``.  The guard
costs a few microseconds per call; kernels are called once per tile, not per ray.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import re
import threading
import types
import warnings
from pathlib import Path

import numpy as np

#: Type codes of the signature strings → numpy dtypes.
DTYPES = {"b1": np.dtype(np.bool_), "u1": np.dtype(np.uint8), "u2": np.dtype(np.uint16),
          "i4": np.dtype(np.int32), "i8": np.dtype(np.int64), "f4": np.dtype(np.float32),
          "f8": np.dtype(np.float64)}
_TOKEN = re.compile(r"^(b1|u1|u2|i4|i8|f4|f8)(?:\[(:(?:,:)*)\])?$")

#: Name of the ahead-of-time extension module.
EXTENSION = "x3dtrace._kernels"


class StaleKernelsWarning(UserWarning):
    """The ahead-of-time kernels were built from other sources than these."""


class ArgType:
    """One argument or result type: a scalar (``ndim == 0``) or a C-contiguous array."""

    __slots__ = ("code", "dtype", "ndim")

    def __init__(self, token: str):
        m = _TOKEN.match(token.replace(" ", ""))
        if not m:
            raise ValueError(f"bad kernel type {token!r} (want e.g. f8, i4[:], f8[:,:])")
        self.code = m.group(1)
        self.dtype = DTYPES[self.code]
        self.ndim = 0 if m.group(2) is None else m.group(2).count(":")

    def __repr__(self):
        return self.code + ("[" + ",".join(":" * self.ndim) + "]" if self.ndim else "")

    def numba_type(self):
        """The numba type (imports numba: only the JIT and the build call this)."""
        from numba.core import types as nt

        scalar = {"b1": nt.boolean, "u1": nt.uint8, "u2": nt.uint16, "i4": nt.int32,
                  "i8": nt.int64, "f4": nt.float32, "f8": nt.float64}[self.code]
        return nt.Array(scalar, self.ndim, "C") if self.ndim else scalar


class Signature:
    """Argument types and the result type (None: no result) of one compiled variant."""

    def __init__(self, text: str):
        args, _, result = text.partition("->")
        self.text = " ".join(text.split())
        self.args = tuple(ArgType(t) for t in args.split())
        self.result = ArgType(result.strip()) if result.strip() else None

    def numba_signature(self):
        from numba.core import types as nt

        result = self.result.numba_type() if self.result else nt.void
        return result(*(a.numba_type() for a in self.args))

    def matches(self, args) -> bool:
        """Whether every array argument has this signature's dtype and rank."""
        for a, t in zip(args, self.args):
            if t.ndim:
                if not isinstance(a, np.ndarray) or a.dtype != t.dtype or a.ndim != t.ndim:
                    return False
            elif isinstance(a, np.ndarray):
                return False
        return True


_SCALARS = {"b1": bool, "u1": int, "u2": int, "i4": int, "i8": int, "f4": float, "f8": float}


class Helper:
    """A function compiled kernels call (never called from Python directly)."""

    def __init__(self, fn, inline: bool):
        self.fn = fn
        self.inline = inline


class Kernel:
    """A declared kernel: call it like the function; the first call picks the route."""

    def __init__(self, fn, signatures: tuple[str, ...], writes: tuple[str, ...]):
        self.fn = fn
        self.name = fn.__name__
        self.module = fn.__module__
        self.signatures = tuple(Signature(s) for s in signatures)
        names = fn.__code__.co_varnames[:fn.__code__.co_argcount]
        self.arg_names = names
        for s in self.signatures:
            if len(s.args) != len(names):
                raise ValueError(f"{self.module}.{self.name}: {len(s.args)} types for "
                                 f"{len(names)} arguments")
        unknown = set(writes) - set(names)
        if unknown:
            raise ValueError(f"{self.module}.{self.name}: writes {sorted(unknown)}?")
        self.writes = tuple(i for i, n in enumerate(names) if n in writes)
        self._impls = None          # one compiled callable per signature, once resolved
        self.route = None           # "aot" or "jit", once resolved
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn

    def symbol(self, index: int) -> str:
        """The extension's name for signature ``index``."""
        return f"{self.module.replace('.', '_')}__{self.name}__{index}"

    def __call__(self, *args):
        impls = self._impls or _resolve(self)
        for sig, impl in zip(self.signatures, impls):
            if sig.matches(args):
                return impl(*self._checked(sig, args))
        got = ", ".join(f"{n}={_describe(a)}" for n, a in zip(self.arg_names, args))
        raise TypeError(f"{self.module}.{self.name}: no signature matches ({got}); "
                        f"declared: {'; '.join(s.text for s in self.signatures)}")

    def _checked(self, sig: Signature, args) -> list:
        out = list(args)
        for i, (a, t) in enumerate(zip(args, sig.args)):
            if t.ndim:
                if not a.flags.c_contiguous:
                    if i in self.writes:
                        raise TypeError(f"{self.module}.{self.name}: output "
                                        f"{self.arg_names[i]} is not C-contiguous")
                    out[i] = np.ascontiguousarray(a)
                elif i in self.writes and not a.flags.writeable:
                    raise TypeError(f"{self.module}.{self.name}: output "
                                    f"{self.arg_names[i]} is read-only")
            else:
                out[i] = _SCALARS[t.code](a)
        return out

    def jit_dispatcher(self):
        """The numba dispatcher of this kernel (compiles nothing until called)."""
        return _jit_namespace(self.module)[self.name]


def _describe(a) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype}{list(a.shape)}"
    return type(a).__name__


def kernel(*signatures: str, writes: str | tuple[str, ...] = ()):
    """Declare a compiled kernel (see the module docstring)."""
    writes = (writes,) if isinstance(writes, str) else tuple(writes)

    def declare(fn):
        return Kernel(fn, signatures, writes)
    return declare


def helper(fn=None, *, inline: bool = False):
    """Declare a function kernels call; ``inline=True``: numba's ``inline="always"``."""
    if fn is None:
        return lambda f: Helper(f, inline)
    return Helper(fn, inline)


# -- routes -----------------------------------------------------------------------------
_LOCK = threading.RLock()


def route_setting() -> str:
    """``X3DTRACE_KERNELS``: auto, aot or jit."""
    value = os.environ.get("X3DTRACE_KERNELS", "auto").strip().lower() or "auto"
    if value not in ("auto", "aot", "jit"):
        raise ValueError(f"X3DTRACE_KERNELS={value!r}: want auto, aot or jit")
    return value


def _resolve(k: Kernel) -> list:
    with _LOCK:
        if k._impls is None:
            setting = route_setting()
            impls = None
            if setting != "jit":
                impls = _aot_impls(k, required=setting == "aot")
            if impls is None:
                dispatcher = k.jit_dispatcher()
                impls = [dispatcher] * len(k.signatures)
                k.route = "jit"
            else:
                k.route = "aot"
            k._impls = impls
        return k._impls


def source_file(module_name: str) -> Path:
    """The ``kernels.py`` file of a stage module (found without importing it anew)."""
    import sys

    return Path(sys.modules[module_name].__file__)


def source_hash(path: Path) -> int:
    """63-bit hash of a kernels source file (what the extension records per stage)."""
    return int(hashlib.sha256(Path(path).read_bytes()).hexdigest()[:15], 16)


def hash_symbol(module_name: str) -> str:
    return f"{module_name.replace('.', '_')}__source_hash"


_EXTENSION_STATE: dict = {}      # "module" → the extension or None; stage → verdict


def _extension():
    if "module" not in _EXTENSION_STATE:
        try:
            _EXTENSION_STATE["module"] = importlib.import_module(EXTENSION)
        except ImportError:
            _EXTENSION_STATE["module"] = None
    return _EXTENSION_STATE["module"]


def _aot_impls(k: Kernel, required: bool):
    ext = _extension()
    if ext is None:
        if required:
            raise ImportError(f"X3DTRACE_KERNELS=aot but {EXTENSION} is not built "
                              "(pip install -e . builds it)")
        return None
    current = _EXTENSION_STATE.get(k.module)
    if current is None:
        recorded = getattr(ext, hash_symbol(k.module), None)
        current = recorded is not None and recorded() == source_hash(source_file(k.module))
        _EXTENSION_STATE[k.module] = current
        if not current:
            message = (f"{EXTENSION} was built from another {k.module} than this one; "
                       "its kernels compile just in time (rebuild: pip install -e .)")
            if required:
                raise ImportError(message)
            warnings.warn(message, StaleKernelsWarning, stacklevel=4)
    if not current:
        return None
    try:
        return [getattr(ext, k.symbol(i)) for i in range(len(k.signatures))]
    except AttributeError as e:
        if required:
            raise ImportError(f"{EXTENSION} lacks {e.name}") from None
        return None


_NAMESPACES: dict = {}


def _jit_namespace(module_name: str) -> dict:
    """The module's globals with every Kernel and Helper replaced by a numba dispatcher
    (compiled on first call, cached on disk): what numba compiles the sources against."""
    with _LOCK:
        ns = _NAMESPACES.get(module_name)
        if ns is None:
            ns = _NAMESPACES[module_name] = numba_namespace(
                importlib.import_module(module_name).__dict__, cache=True)
        return ns


def numba_namespace(module_globals: dict, cache: bool) -> dict:
    """A copy of a kernels module's globals whose kernels and helpers are numba
    dispatchers bound to the copy (so they call each other compiled)."""
    from numba import njit

    ns = dict(module_globals)
    for name, value in module_globals.items():
        if isinstance(value, (Kernel, Helper)):
            fn = value.fn
            rebound = types.FunctionType(fn.__code__, ns, fn.__name__, fn.__defaults__,
                                         fn.__closure__)
            rebound.__qualname__ = fn.__qualname__
            rebound.__module__ = fn.__module__
            rebound.__doc__ = fn.__doc__
            if isinstance(value, Helper):
                ns[name] = njit(nogil=True, cache=cache and not value.inline,
                                inline="always" if value.inline else "never")(rebound)
            else:       # compiled lazily: the call guard makes numba's types the declared
                ns[name] = njit(nogil=True, cache=cache)(rebound)
    return ns


def declared(module_globals: dict) -> list[Kernel]:
    """The kernels a module declares, in source order."""
    return [v for v in module_globals.values() if isinstance(v, Kernel)]
