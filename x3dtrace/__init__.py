"""x3dtrace: a ray tracer for X3D scenes.

>>> import x3dtrace
>>> scene = x3dtrace.load("scenes/cube.x3d")
>>> image = scene.render(320, 240, spp=4)          # (240, 320, 3) float32, linear
>>> x3dtrace.save(image, "cube.png")               # or .exr, .tif, .jpg, .webp
>>> x3dtrace.read_metadata("cube.png")             # {"x3dtrace": version}; render's say more
>>> x3dtrace.render_many(["a.x3d", "b.x3d"], "out/{stem}.png", 320, 240)   # [StillResult, …]

The public API is the names in ``__all__``.  ``import x3dtrace`` loads only the
version and the error types: every other public name (the pipeline behind
:func:`load` included) is imported on first use (PEP 562), and so is a stage
module reached as an attribute (``x3dtrace.render``), so a command that needs
no renderer never imports one.  Everything else lives in the stage folders
(docs/ARCHITECTURE.md).
"""

import importlib

from x3dtrace._version import __version__
from x3dtrace.model.errors import FileLoc, X3DError, X3DWarning

#: Public names imported on first use: name → module that defines it.
_LAZY = {
    "RenderOptions": "x3dtrace.options",
    "Scene": "x3dtrace.scene",
    "load": "x3dtrace.scene",
    "loads": "x3dtrace.scene",
    "save": "x3dtrace.output.image",
    "save_png": "x3dtrace.output.image",
    "read_metadata": "x3dtrace.output.image",
    "to_8bit": "x3dtrace.output.image",
    "render_many": "x3dtrace.output.stills",
    "StillResult": "x3dtrace.output.stills",
    "render_pass": "x3dtrace.diagnostics.passes",
    "render_passes": "x3dtrace.diagnostics.passes",
    "render_analytic": "x3dtrace.diagnostics.analytic",
    "split_errors": "x3dtrace.diagnostics.metrics",
    "probe_pixel": "x3dtrace.diagnostics.probe",
    "probe_field": "x3dtrace.diagnostics.fields",
    "SequenceJob": "x3dtrace.output.sequence",
    "render_sequence": "x3dtrace.output.sequence",
}

#: Modules and packages of x3dtrace that ``x3dtrace.NAME`` imports on first use.
_SUBMODULES = frozenset({
    "animation", "cli", "commands", "diagnostics", "frame", "geometry", "loader", "model",
    "options", "output", "render", "scene", "shading", "testing", "textures", "trace"})

__all__ = ["__version__", "FileLoc", "X3DError", "X3DWarning", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module 'x3dtrace' has no attribute {name!r}")
    globals()[name] = value               # later look-ups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | _SUBMODULES)
