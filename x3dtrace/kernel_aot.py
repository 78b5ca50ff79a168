"""Ahead-of-time compilation of every declared kernel into ``x3dtrace._kernels``.

``setup.py`` calls :func:`build` when the package is installed (``pip install .`` or
``pip install -e .``), in a build environment that has numpy and numba but none of the
package's other dependencies, so this module and the kernel sources import only
numpy, numba and :mod:`x3dtrace.kernel`.  It can also be run by hand:
``python -m x3dtrace.kernel_aot [OUTPUT.so]`` rebuilds the extension in place.

The compiler is numba's own (``numba.pycc``), given the same flags as the JIT route:
no fastmath, and the GIL released around each call (``nogil``; pycc has no switch
for it, so :func:`build` sets numba's ``release_gil`` flag on the compiler's flags
class), so both routes give the same bits and render threads shade in parallel.  The
code targets the building machine's CPU, as the JIT does.  numba marks ``pycc`` as
pending deprecation; where it is gone or fails, the install goes on without the
extension and kernels compile just in time (x3dtrace.kernel).
"""

from __future__ import annotations

import importlib
import sys
import sysconfig
import time
from pathlib import Path

from x3dtrace.kernel import EXTENSION, declared, hash_symbol, numba_namespace, source_hash

#: The modules holding kernel sources, one per stage that has compiled code.
STAGES = ("x3dtrace.frame.kernels", "x3dtrace.geometry.kernels",
          "x3dtrace.shading.kernels", "x3dtrace.textures.kernels")


def default_output() -> Path:
    """Where the extension goes in place: next to this file."""
    return Path(__file__).with_name("_kernels" + sysconfig.get_config_var("EXT_SUFFIX"))


def build(output: Path | None = None, verbose: bool = False) -> Path:
    """Compile every signature of every kernel of :data:`STAGES` into ``output``
    (default :func:`default_output`); returns the path written."""
    import numba.pycc.compiler as pycc_compiler
    from numba.core.compiler import Flags
    from numba.pycc import CC

    class _NoGilFlags(Flags):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.release_gil = True

    output = Path(output) if output is not None else default_output()
    started = time.perf_counter()
    cc = CC(EXTENSION.rpartition(".")[2])
    cc.output_dir = str(output.parent)
    cc.output_file = output.name
    cc.target_cpu = "host"
    cc.verbose = False
    count = 0
    for module_name in STAGES:
        module = importlib.import_module(module_name)
        namespace = numba_namespace(vars(module), cache=False)
        for k in declared(vars(module)):
            for i, signature in enumerate(k.signatures):
                cc.export(k.symbol(i), signature.numba_signature())(namespace[k.name].py_func)
                count += 1
        digest = source_hash(Path(module.__file__))
        recorded = eval(f"lambda: {digest}")     # a constant function the extension keeps
        cc.export(hash_symbol(module_name), "i8()")(recorded)
    saved, pycc_compiler.Flags = pycc_compiler.Flags, _NoGilFlags
    try:
        cc.compile()
    finally:
        pycc_compiler.Flags = saved
    if verbose:
        print(f"x3dtrace: {count} kernels compiled into {output} in "
              f"{time.perf_counter() - started:.1f} s", file=sys.stderr)
    return output


if __name__ == "__main__":
    build(Path(sys.argv[1]) if len(sys.argv) > 1 else None, verbose=True)
