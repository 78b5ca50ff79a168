"""The compiled shading path: a frame's arrays packed for :mod:`x3dtrace.shading.kernels`.

Each function here computes what its numpy counterpart in
:mod:`x3dtrace.shading.surface` / :mod:`x3dtrace.shading.equation` computes, by calling
the kernels with contiguous arrays of the declared types.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.frame.lights import kind_of
from x3dtrace.frame.types import FrameScene
from x3dtrace.shading.kernels import (
    _AMBIENT,
    _ATTEN,
    _BEAM,
    _COLOR,
    _CUTOFF,
    _DIRECTION,
    _FROM_WORLD,
    _INTENSITY,
    _LOCAL,
    _LOCATION,
    _RADIUS,
    _SHADOW,
    _WIDTH,
    _normals,
    _shade,
    _shade_opaque,
    _shade_primary,
)


@dataclasses.dataclass(frozen=True)
class ShadingTables:
    """Everything the kernel reads, as contiguous arrays (built once per frame).

    Lights: kind (L,) int64 (each light's ``LightKind.kernel_id``), color (L, 3),
    intensity, ambient, radius, beam, cutoff (L,), location and direction
    (L, 3) world, attenuation (L, 3), location_local (L, 3) and from_world
    (L, 4, 4) for distances in the light's frame; scope (S, L) bool.
    """

    kind: np.ndarray
    color: np.ndarray
    intensity: np.ndarray
    ambient: np.ndarray
    location: np.ndarray
    direction: np.ndarray
    attenuation: np.ndarray
    radius: np.ndarray
    beam: np.ndarray
    cutoff: np.ndarray
    from_world: np.ndarray
    location_local: np.ndarray
    scope: np.ndarray

    @staticmethod
    def of(frame: FrameScene) -> ShadingTables:
        lights = frame.lights
        f = lambda get, shape: np.ascontiguousarray(
            np.array([get(li) for li in lights], np.float64).reshape(shape))
        n = len(lights)
        from_world = f(lambda li: li.light_from_world, (n, 4, 4))
        location = f(lambda li: li.location, (n, 3))
        local = np.einsum("lij,lj->li", from_world[:, :3, :3], location) + from_world[:, :3, 3] \
            if n else np.zeros((0, 3))
        return ShadingTables(
            np.array([kind_of(li).kernel_id for li in lights], np.int64), f(lambda li: li.color, (n, 3)),
            f(lambda li: li.intensity, (n,)), f(lambda li: li.ambient, (n,)), location,
            f(lambda li: li.direction, (n, 3)), f(lambda li: li.attenuation, (n, 3)),
            f(lambda li: li.radius, (n,)), f(lambda li: li.beam_width, (n,)),
            f(lambda li: li.cutoff, (n,)), from_world, np.ascontiguousarray(local),
            np.ascontiguousarray(frame.light_scope))


def shading_normals(frame: FrameScene, directions, tri, u, v, ng) -> np.ndarray:
    """Compiled :func:`x3dtrace.shading.surface.shading_normals`: (k, 3) unit normals."""
    out = np.empty((len(tri), 3))
    _normals(directions, tri, u, v, ng, frame.mesh.normals, frame.mesh.tri_shape,
             frame.materials.solid, out)
    return out


def shade_surface(frame: FrameScene, tables: ShadingTables, s,
                  visibility: np.ndarray | None = None) -> np.ndarray:
    """Compiled :func:`x3dtrace.shading.equation.shade`: linear RGB (k, 3) of a Surface."""
    out = np.empty((len(s.shape), 3))
    n_lights = len(tables.kind)
    vis = visibility if visibility is not None else np.ones((1, n_lights))   # all visible
    share = np.array([light.shadow_intensity if light.shadows else 0.0
                      for light in frame.lights], np.float64).reshape(n_lights)
    _shade(s.points, s.normals, s.view, s.shape, s.lit, s.diffuse, s.specular, s.emissive,
           s.ambient, s.shininess, s.occlusion, tables.kind, pack_lights(tables, share),
           tables.scope, np.ascontiguousarray(vis, np.float64), out)
    return out


def pack_lights(tables: ShadingTables, shadow_share: np.ndarray) -> np.ndarray:
    """(L, _WIDTH) float64: each light's fields in one row (see the _COLOR… offsets)."""
    n = len(tables.kind)
    lf = np.zeros((n, _WIDTH))
    lf[:, _COLOR:_COLOR + 3] = tables.color
    lf[:, _INTENSITY] = tables.intensity
    lf[:, _AMBIENT] = tables.ambient
    lf[:, _LOCATION:_LOCATION + 3] = tables.location
    lf[:, _DIRECTION:_DIRECTION + 3] = tables.direction
    lf[:, _ATTEN:_ATTEN + 3] = tables.attenuation
    lf[:, _RADIUS] = tables.radius
    lf[:, _BEAM] = tables.beam
    lf[:, _CUTOFF] = tables.cutoff
    lf[:, _FROM_WORLD:_FROM_WORLD + 12] = tables.from_world[:, :3, :].reshape(n, 12)
    lf[:, _LOCAL:_LOCAL + 3] = tables.location_local
    lf[:, _SHADOW] = shadow_share
    return lf


def shade_opaque(frame: FrameScene, tables: ShadingTables, points, directions, tri, u, v, ng,
                 out: np.ndarray) -> None:
    """The whole per-hit pipeline in one compiled pass, for frames without textures,
    translucency, shadows or fog: normals, Color or material, lights.

    directions : (k, 3) ray directions of any length (float32 or float64);
    out : (k, 3) float64 written in place.  Same values as surface + shade.
    """
    mesh, mat = frame.mesh, frame.materials
    colors = mesh.colors if mesh.colors is not None else np.zeros((0, 3, 4))
    lf = pack_lights(tables, np.zeros(len(tables.kind)))
    _shade_opaque(points, directions, tri, u, v, ng, mesh.normals, colors, mesh.tri_shape,
                  mat.diffuse, mat.specular, mat.emissive, mat.ambient, mat.shininess, mat.lit,
                  mat.solid, mat.has_color, tables.kind, lf, tables.scope, out)


def shade_primary(frame: FrameScene, tables: ShadingTables, hits, directions, origins,
                  offset: int, out_color, out_alpha, out_tri, out_depth,
                  sky: np.ndarray | None) -> np.ndarray:
    """Classify and shade the first hits of primary rays straight into the image.

    hits : :meth:`Accelerator.intersect_dense` output (every ray of the batch, misses
    with geom −1); directions (n, 3) float32; origins (n, 3) float64 or None (all
    from the camera).  Every pixel ``offset + i`` of the batch is written: misses and
    culled rays get alpha 0, triangle −1, depth inf and, if ``sky`` (3,) float64 is
    given, that colour (otherwise their colour is left as the caller filled it).
    Hits nearer than the near plane or on the back face of a solid shape are *not*
    shaded; their ray indices (n_culled,) int64 are returned for the general path.
    Same values as :func:`shade_opaque`.
    """
    t, tri, geom, u, v, ng = hits
    mesh, mat = frame.mesh, frame.materials
    colors = mesh.colors if mesh.colors is not None else np.zeros((0, 3, 4))
    lf = pack_lights(tables, np.zeros(len(tables.kind)))
    culled = np.empty(len(t), np.int64)
    o = origins if origins is not None else np.zeros((0, 3))
    depth = out_depth if out_depth is not None else np.zeros(0)
    fill = np.zeros(0) if sky is None else np.asarray(sky, np.float64).reshape(3)
    n_culled = _shade_primary(t, tri, geom, u, v, ng, directions, o, frame.camera.position,
                              frame.camera.near, mesh.normals, colors, mesh.tri_shape,
                              mat.diffuse, mat.specular, mat.emissive, mat.ambient,
                              mat.shininess, mat.lit, mat.solid, mat.has_color, tables.kind, lf,
                              tables.scope, fill, offset, out_color, out_alpha, out_tri, depth,
                              culled)
    return culled[:n_culled]


def shade_hits(frame: FrameScene, tables: ShadingTables, points: np.ndarray,
               directions: np.ndarray, tri: np.ndarray, u: np.ndarray, v: np.ndarray,
               ng: np.ndarray) -> np.ndarray:
    """Linear RGB (k, 3) of hits, lit without shadow rays (normals, surface, lights)."""
    from x3dtrace.shading.surface import surface

    normals = shading_normals(frame, directions, tri, u, v, ng)
    s = surface(frame, points, directions, tri, u, v, ng, normals=normals)
    return shade_surface(frame, tables, s)
