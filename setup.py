"""Build hook: compiles the kernels ahead of time into ``x3dtrace._kernels``.

Everything else about the package is declared in pyproject.toml.  The extension is
built by :mod:`x3dtrace.kernel_aot` from the kernel sources (numba.pycc); if that
fails (no C compiler, a numba without pycc), the install goes on without it and the
kernels compile just in time on first use (a few seconds, cached).
"""

import sys
import types
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
KERNELS = "x3dtrace._kernels"


class BuildKernels(build_ext):
    """build_ext that compiles the kernel extension with numba.pycc."""

    def build_extension(self, ext):
        if ext.name != KERNELS:
            return super().build_extension(ext)
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        # Import the kernel sources without x3dtrace/__init__.py, whose dependencies
        # (lxml, embreex, …) the build environment does not have.
        if "x3dtrace" not in sys.modules:
            package = types.ModuleType("x3dtrace")
            package.__path__ = [str(ROOT / "x3dtrace")]
            sys.modules["x3dtrace"] = package
        try:
            from x3dtrace.kernel_aot import build

            build(target, verbose=True)
        except Exception as error:  # the JIT route remains: never fail the install
            print(f"x3dtrace: ahead-of-time kernels not built ({type(error).__name__}: "
                  f"{error}); they will compile just in time on first use", file=sys.stderr)


setup(ext_modules=[Extension(KERNELS, sources=[])], cmdclass={"build_ext": BuildKernels})
