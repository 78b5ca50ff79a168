"""The triangle mesh every geometry node becomes, in its local coordinates.

Tessellation (``tessellate.py``, ``meshes.py``) produces a :class:`LocalMesh`;
``flatten.py`` transforms it to world space.  Attributes are stored per
triangle corner, so per-face and per-vertex colours, normals and texture
coordinates all take one form.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True, eq=False)
class LocalMesh:
    """Triangles of one geometry node in its local frame.

    positions : (nv, 3) float64   vertex positions
    triangles : (nt, 3) int64     vertex indices; counter-clockwise seen from the front
    normals   : (nt, 3, 3) float64  unit shading normal at each corner (front side)
    colors    : (nt, 3, 4) float64 or None   RGBA at each corner (Color gives alpha 1)
    texcoords : (nt, 3, 2) float64 or None   texture coordinates at each corner
    solid     : back faces may be culled (X3D ``solid``)
    """

    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None = None
    texcoords: np.ndarray | None = None
    solid: bool = True

    def __post_init__(self):
        for name in ("positions", "triangles", "normals", "colors", "texcoords"):
            value = getattr(self, name)
            if value is not None:
                value.flags.writeable = False

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @staticmethod
    def empty(solid: bool = True) -> "LocalMesh":
        return LocalMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3, 3)),
                         solid=solid)
