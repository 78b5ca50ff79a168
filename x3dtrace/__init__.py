"""x3dtrace: a ray tracer for X3D scenes.

>>> import x3dtrace
>>> scene = x3dtrace.load("scenes/cube.x3d")
>>> image = scene.render(320, 240, spp=4)          # (240, 320, 3) float32, linear
>>> x3dtrace.save_png(image, "cube.png")
"""

from x3dtrace._version import __version__
from x3dtrace.model.errors import FileLoc, X3DError, X3DWarning
from x3dtrace.output.image import save_png, to_8bit
from x3dtrace.render import RenderOptions
from x3dtrace.scene import Scene, load, loads

__all__ = ["__version__", "FileLoc", "RenderOptions", "Scene", "X3DError", "X3DWarning", "load", "loads",
           "save_png", "to_8bit"]
