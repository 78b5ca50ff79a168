"""x3dtrace.kernel: one declaration per kernel, two compilers that must agree.

References: the ahead-of-time extension and numba's JIT compile the same source with
the same flags, so their outputs must be equal bit for bit (render bytes compared);
the call guard's rules are those of the module docstring.
"""

import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import x3dtrace
from x3dtrace import kernel as K
from x3dtrace.kernel_aot import STAGES

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"


def all_kernels():
    return [k for name in STAGES for k in K.declared(vars(importlib.import_module(name)))]


@pytest.fixture
def route(monkeypatch):
    """Switch every kernel to a route (resolution is redone on the next call)."""
    def use(value):
        monkeypatch.setenv("X3DTRACE_KERNELS", value)
        for k in all_kernels():
            k._impls = None
            k.route = None
    yield use
    for k in all_kernels():
        k._impls = None
        k.route = None


# -- declarations ---------------------------------------------------------------------
def test_signature_text_parses_to_types():
    s = K.Signature("f4[:,:] i8 b1[:] -> i8")
    assert [(a.code, a.ndim) for a in s.args] == [("f4", 2), ("i8", 0), ("b1", 1)]
    assert (s.result.code, s.result.ndim) == ("i8", 0)
    assert K.Signature("f8[:]").result is None
    with pytest.raises(ValueError, match="bad kernel type"):
        K.Signature("f8[:, ::1]")


def test_a_signature_must_cover_every_argument():
    with pytest.raises(ValueError, match="2 types for 3 arguments"):
        K.kernel("f8 f8")(lambda a, b, c: None)


def test_every_kernel_module_is_compiled_source_only():
    """Kernel sources import only numpy, math and x3dtrace.kernel (the build
    environment has nothing else), and nothing in the package calls numba directly."""
    for name in STAGES:
        tree = ast.parse(Path(importlib.import_module(name).__file__).read_text())
        imported = {alias.name.split(".")[0] for node in ast.walk(tree)
                    if isinstance(node, ast.Import) for alias in node.names}
        imported |= {node.module for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.level == 0}
        assert imported <= {"__future__", "math", "numpy", "x3dtrace.kernel"}, (name, imported)
    for path in (ROOT / "x3dtrace").rglob("*.py"):
        if path.name in ("kernel.py", "kernel_aot.py"):
            continue
        assert "njit" not in path.read_text(), f"{path}: use x3dtrace.kernel, not numba.njit"


def test_every_jit_kernel_caches_on_disk():
    """The JIT route's dispatchers write numba's on-disk cache (no compile per process)."""
    from numba.core.caching import NullCache

    kernels = all_kernels()
    assert len(kernels) >= 8
    for k in kernels:
        dispatcher = k.jit_dispatcher()
        assert dispatcher._cache is not None and not isinstance(dispatcher._cache, NullCache), k


# -- the extension ----------------------------------------------------------------------
def test_the_extension_is_built_and_current():
    """``pip install`` built x3dtrace._kernels with every declared signature, from
    these sources (if this fails after editing a kernels.py: ``pip install -e .``)."""
    ext = importlib.import_module(K.EXTENSION)
    for name in STAGES:
        module = importlib.import_module(name)
        assert getattr(ext, K.hash_symbol(name))() == K.source_hash(Path(module.__file__)), name
    for k in all_kernels():
        for i in range(len(k.signatures)):
            assert callable(getattr(ext, k.symbol(i))), k.symbol(i)


def test_rendering_imports_no_numba_with_the_extension():
    code = ("import sys, x3dtrace\n"
            f"x3dtrace.load({str(SCENES / 'cube.x3d')!r}).render(32, 24, spp=1)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite')))")
    env = {k: v for k, v in os.environ.items() if k != "X3DTRACE_KERNELS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("scene", ["cube.x3d", "demo.x3d", "spline.x3d"])
def test_aot_and_jit_render_the_same_bits(route, scene):
    path = SCENES / scene
    images = {}
    for which in ("aot", "jit"):
        route(which)
        result = x3dtrace.load(path).render_result(48, 36, time=0.7, spp=4)
        images[which] = (np.asarray(result.color).tobytes(), np.asarray(result.alpha).tobytes())
        assert all(k.route in (None, which) for k in all_kernels())
    assert images["aot"] == images["jit"]


def test_sources_changed_since_the_build_fall_back_to_jit(route, monkeypatch):
    route("auto")
    monkeypatch.setattr(K, "_EXTENSION_STATE", {})
    monkeypatch.setattr(K, "source_hash", lambda path: -1)
    from x3dtrace.geometry.kernels import _union_find

    with pytest.warns(K.StaleKernelsWarning, match="x3dtrace.geometry.kernels"):
        parent = _union_find(3, np.array([2], np.int64), np.array([1], np.int64))
    assert _union_find.route == "jit"
    np.testing.assert_array_equal(parent, [0, 1, 1])


def test_aot_required_but_stale_is_an_error(route, monkeypatch):
    route("aot")
    monkeypatch.setattr(K, "_EXTENSION_STATE", {})
    monkeypatch.setattr(K, "source_hash", lambda path: -1)
    from x3dtrace.geometry.kernels import _union_find

    with pytest.raises(ImportError, match="another x3dtrace.geometry.kernels"):
        _union_find(3, np.array([2], np.int64), np.array([1], np.int64))


def test_an_unknown_route_is_refused(route):
    route("fast")
    from x3dtrace.geometry.kernels import _union_find

    with pytest.raises(ValueError, match="X3DTRACE_KERNELS='fast'"):
        _union_find(1, np.zeros(0, np.int64), np.zeros(0, np.int64))


# -- the call guard (both routes) ------------------------------------------------------
@pytest.mark.parametrize("which", ["aot", "jit"])
def test_guard_copies_strided_inputs_and_refuses_wrong_types(route, which):
    route(which)
    from x3dtrace.frame.kernels import _perspective_directions as pd

    rng = np.random.default_rng(1)
    sx = rng.random((5, 2), dtype=np.float32)
    sy = rng.random((3, 2), dtype=np.float32)
    right, up, back = (rng.random(3, dtype=np.float32) for _ in range(3))
    out = np.empty((3, 5, 2, 3), np.float32)
    pd(np.asfortranarray(sx), sy, right, up, back, out)      # a strided input is copied
    # reference: the float32 expression of the docstring, by numpy
    expected = sx[None, :, :, None] * right + (sy[:, None, :, None] * up - back)
    np.testing.assert_array_equal(out, expected.astype(np.float32))
    with pytest.raises(TypeError, match="no signature matches"):
        pd(sx.astype(np.float64), sy, right, up, back, out)
    with pytest.raises(TypeError, match="output out is not C-contiguous"):
        pd(sx, sy, right, up, back, np.empty((3, 5, 2, 6), np.float32)[..., ::2])
    frozen = np.empty_like(out)
    frozen.flags.writeable = False
    with pytest.raises(TypeError, match="output out is read-only"):
        pd(sx, sy, right, up, back, frozen)
