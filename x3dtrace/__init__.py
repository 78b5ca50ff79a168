"""x3dtrace: a ray tracer for X3D scenes.

>>> import x3dtrace
>>> scene = x3dtrace.load("scenes/cube.x3d")
>>> image = scene.render(320, 240, spp=4)          # (240, 320, 3) float32, linear
>>> x3dtrace.save_png(image, "cube.png")

The public API is the names in ``__all__``; the diagnostics and sequence functions
among them are imported on first use, so ``import x3dtrace`` loads only the
pipeline.  Everything else lives in the stage folders (docs/ARCHITECTURE.md).
"""

import importlib

from x3dtrace._version import __version__
from x3dtrace.model.errors import FileLoc, X3DError, X3DWarning
from x3dtrace.options import RenderOptions
from x3dtrace.output.image import save_png, to_8bit
from x3dtrace.scene import Scene, load, loads

#: Public names imported on first use: name → module that defines it.
_LAZY = {
    "render_pass": "x3dtrace.diagnostics.passes",
    "render_passes": "x3dtrace.diagnostics.passes",
    "render_analytic": "x3dtrace.diagnostics.analytic",
    "split_errors": "x3dtrace.diagnostics.metrics",
    "probe_pixel": "x3dtrace.diagnostics.probe",
    "probe_field": "x3dtrace.diagnostics.fields",
    "SequenceJob": "x3dtrace.output.sequence",
    "render_sequence": "x3dtrace.output.sequence",
}

__all__ = ["__version__", "FileLoc", "RenderOptions", "Scene", "X3DError", "X3DWarning", "load",
           "loads", "save_png", "to_8bit", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'x3dtrace' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
