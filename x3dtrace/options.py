"""How to render: :class:`RenderOptions`, the one declaration of every render option.

The CLI's flags, the flatten stage's options and the cluster's option digest are
derived from these fields.
"""

from __future__ import annotations

import dataclasses

from x3dtrace.frame.types import DEFAULT_TOLERANCE_PX, FlattenOptions
from x3dtrace.model.errors import X3DError


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """How to render.

    spp : samples per pixel (1 = one ray through each pixel centre; k² = a k×k grid)
    viewpoint : DEF name or description of the viewpoint (None: the first bound)
    tessellation : fixed segments for Sphere/Cone/Cylinder (None: chosen per shape
        from its size on screen so the silhouette is within ``tolerance_px``)
    threads : worker threads; tile_rays : rays per tile
    max_layers : surfaces a ray may pass (culled back faces) before it stops
    seed_splines : spline interpolators in the course seed's form (no F± factors)
    straighten_horizon : remove the viewpoint's roll (X_ITE's default behaviour)
    kernel : "compiled" (numba, :mod:`x3dtrace.shading.kernels`) or "numpy" (the term-by-term
        reference in :mod:`x3dtrace.shading.equation`); both give the same values
    flat_normals : face normals instead of interpolated ones (speed/accuracy studies)
    texture_mode : "modulate" (X3D 4, default) or "replace" (the X3D 3 colour tables)
    texture_filter : "trilinear" (default) or "xite" (X_ITE's reference renders'
        filter, for comparisons; it aliases: :mod:`x3dtrace.textures.texture`)
    shadows : "x3d" (lights with shadows TRUE cast them), "all" or "none"
    resource_roots : folders texture files may be read from (set by :class:`Scene`)
    """

    spp: int = 1
    viewpoint: str | None = None
    tessellation: int | None = None
    tolerance_px: float = DEFAULT_TOLERANCE_PX
    threads: int = 2
    tile_rays: int = 1 << 16
    max_layers: int = 16
    seed_splines: bool = False
    straighten_horizon: bool = False
    kernel: str = "compiled"
    flat_normals: bool = False
    texture_mode: str = "modulate"
    texture_filter: str = "trilinear"
    shadows: str = "x3d"
    resource_roots: tuple = ()

    def flatten_options(self) -> FlattenOptions:
        from x3dtrace.textures.texture import FILTERS
        for name, value, allowed in (("texture_mode", self.texture_mode, ("modulate", "replace")),
                                     ("texture_filter", self.texture_filter, FILTERS),
                                     ("shadows", self.shadows, ("x3d", "all", "none")),
                                     ("kernel", self.kernel, ("compiled", "numpy"))):
            if value not in allowed:
                raise X3DError(f"{name} must be one of {', '.join(allowed)}, not {value!r}")
        return FlattenOptions(self.viewpoint, self.tessellation, self.tolerance_px,
                              straighten_horizon=self.straighten_horizon,
                              flat_normals=self.flat_normals,
                              resource_roots=self.resource_roots,
                              texture_mode=self.texture_mode,
                              texture_filter=self.texture_filter, shadows=self.shadows)
