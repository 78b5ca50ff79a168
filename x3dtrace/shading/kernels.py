"""Compiled per-hit kernels (numba): shading normals and the lighting sum.

The readable, term-by-term implementation of the X3D lighting equation is
:func:`x3dtrace.shading.equation.light_terms` (with :func:`x3dtrace.shading.surface.surface`);
it is what ``probe`` prints and what the tests check against the standard.
This module computes the same values in one pass per hit, without the
(m, 3) temporaries numpy needs for every operation, so that shading costs
less than casting.  ``tests/unit/shading/test_kernels.py`` holds the two to 1e-12.
Kernels release the GIL, so the render's worker threads shade in parallel.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from x3dtrace.frame.lights import LIGHT_KINDS, kind_of
from x3dtrace.frame.types import FrameScene

#: Kernel ids the light loop branches on (each light kind's ``kernel_id``).
_DIRECTIONAL = LIGHT_KINDS["DirectionalLight"].kernel_id
_SPOT = LIGHT_KINDS["SpotLight"].kernel_id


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
    def of(frame: FrameScene) -> "ShadingTables":
        lights = frame.lights
        f = lambda get, shape: np.ascontiguousarray(  # noqa: E731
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


@njit(nogil=True, inline="always")
def _normal_at(i, t, dx, dy, dz, u, v, ng, normals, two_sided):  # pragma: no cover
    """Unit shading normal of hit i on triangle t: barycentric blend of the corner
    normals (fallback: the geometric normal), turned to the viewer if two-sided."""
    back = ng[i, 0] * dx + ng[i, 1] * dy + ng[i, 2] * dz > 0.0
    w0 = 1.0 - u[i] - v[i]
    w1 = u[i]
    w2 = v[i]
    nx = w0 * normals[t, 0, 0] + w1 * normals[t, 1, 0] + w2 * normals[t, 2, 0]
    ny = w0 * normals[t, 0, 1] + w1 * normals[t, 1, 1] + w2 * normals[t, 2, 1]
    nz = w0 * normals[t, 0, 2] + w1 * normals[t, 1, 2] + w2 * normals[t, 2, 2]
    n_len = math.sqrt(nx * nx + ny * ny + nz * nz)
    if n_len > 0.0 and n_len < math.inf:
        nx, ny, nz = nx / n_len, ny / n_len, nz / n_len
    else:       # the unit geometric normal (rarely needed: computed only here)
        gx, gy, gz = ng[i, 0], ng[i, 1], ng[i, 2]
        g_len = math.sqrt(gx * gx + gy * gy + gz * gz)
        if g_len > 0.0 and g_len < math.inf:
            nx, ny, nz = gx / g_len, gy / g_len, gz / g_len
        else:
            nx, ny, nz = -dx, -dy, -dz
    if back and two_sided:
        nx, ny, nz = -nx, -ny, -nz
    return nx, ny, nz


@njit(nogil=True, cache=True)
def _normals(dirs, tri, u, v, ng, normals, tri_shape, m_solid, out):  # pragma: no cover
    for i in range(tri.shape[0]):
        t = tri[i]
        nx, ny, nz = _normal_at(i, t, dirs[i, 0], dirs[i, 1], dirs[i, 2], u, v, ng, normals,
                                not m_solid[tri_shape[t]])
        out[i, 0], out[i, 1], out[i, 2] = nx, ny, nz


# Packed light table (one row per light), so the inlined light loop takes few arguments.
_COLOR, _INTENSITY, _AMBIENT, _LOCATION, _DIRECTION, _ATTEN = 0, 3, 4, 5, 8, 11
_RADIUS, _BEAM, _CUTOFF, _FROM_WORLD, _LOCAL, _SHADOW, _WIDTH = 14, 15, 16, 17, 29, 32, 33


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


@njit(nogil=True, inline="always")
def _light_sum(s, nx, ny, nz, vx, vy, vz, px, py, pz, odr, odg, odb, osr, osg, osb, oar, oag,
               oab, exponent, vis, vi, lk, lf, scope):  # pragma: no cover (compiled)
    """Σ over lights of on·att·spot·IL·(amb + dif + spec) at one point (X3D-NOTES 1.1).

    N, V, P, OD, OS, Oa as scalars (few enough arguments for numba to inline the
    call, which keeps them in registers); vis[vi] : (L,) visibility of each light
    (a lights' share ``lf[:, _SHADOW]`` is 0 unless it casts shadows, so an all-ones
    row leaves every term exactly as it is).
    """
    r = 0.0
    g = 0.0
    b = 0.0
    # No ``continue`` in this loop: with early exits numba keeps an incref/decref of
    # every table array around the inlined loop, per hit (atomic, ~40% of the kernel).
    for j in range(lk.shape[0]):
        on = scope[s, j]
        factor = 1.0
        if lk[j] == _DIRECTIONAL:
            lx, ly, lz = -lf[j, _DIRECTION], -lf[j, _DIRECTION + 1], -lf[j, _DIRECTION + 2]
        else:
            lx = lf[j, _LOCATION] - px
            ly = lf[j, _LOCATION + 1] - py
            lz = lf[j, _LOCATION + 2] - pz
            l_len = math.sqrt(lx * lx + ly * ly + lz * lz)
            if l_len > 0.0:
                lx, ly, lz = lx / l_len, ly / l_len, lz / l_len
            elif lk[j] == _SPOT:
                lx, ly, lz = -lf[j, _DIRECTION], -lf[j, _DIRECTION + 1], -lf[j, _DIRECTION + 2]
            else:
                lx, ly, lz = 0.0, 0.0, 1.0
            # dL in the light's frame; attenuation 1/max(a1 + a2·d + a3·d², 1); radius.
            m = _FROM_WORLD
            qx = lf[j, m] * px + lf[j, m + 1] * py + lf[j, m + 2] * pz + lf[j, m + 3] - lf[j, _LOCAL]
            qy = lf[j, m + 4] * px + lf[j, m + 5] * py + lf[j, m + 6] * pz + lf[j, m + 7] - lf[j, _LOCAL + 1]
            qz = lf[j, m + 8] * px + lf[j, m + 9] * py + lf[j, m + 10] * pz + lf[j, m + 11] - lf[j, _LOCAL + 2]
            dl = math.sqrt(qx * qx + qy * qy + qz * qz)
            on = on & (not dl > lf[j, _RADIUS])
            factor = 1.0 / max(lf[j, _ATTEN] + lf[j, _ATTEN + 1] * dl + lf[j, _ATTEN + 2] * dl * dl, 1.0)
            if lk[j] == _SPOT:
                c = -(lx * lf[j, _DIRECTION] + ly * lf[j, _DIRECTION + 1] + lz * lf[j, _DIRECTION + 2])
                angle = math.acos(min(1.0, max(-1.0, c)))
                on = on & (not angle >= lf[j, _CUTOFF])
                if on & (angle > lf[j, _BEAM]):
                    factor *= (angle - lf[j, _CUTOFF]) / (lf[j, _BEAM] - lf[j, _CUTOFF])
        if on:
            n_dot_l = max(nx * lx + ny * ly + nz * lz, 0.0)
            hx, hy, hz = lx + vx, ly + vy, lz + vz
            h_len = math.sqrt(hx * hx + hy * hy + hz * hz)
            n_dot_h = max((nx * hx + ny * hy + nz * hz) / h_len, 0.0) if h_len > 0.0 else 0.0
            # 0 ** 0 == 1; a black specular colour needs no power (ks·0 adds exactly 0)
            spec = n_dot_h ** exponent if osr != 0.0 or osg != 0.0 or osb != 0.0 else 0.0
            kd = lf[j, _INTENSITY] * n_dot_l
            ks = lf[j, _INTENSITY] * spec
            # Unconditional (1.0 when the share is 0 or the light visible): a branch here
            # brings back the per-hit reference counting (see the loop above).
            share = 1.0 - lf[j, _SHADOW] * (1.0 - vis[vi, j])
            kd *= share
            ks *= share
            ia = lf[j, _AMBIENT]
            r += factor * lf[j, _COLOR] * (ia * odr * oar + kd * odr + ks * osr)
            g += factor * lf[j, _COLOR + 1] * (ia * odg * oag + kd * odg + ks * osg)
            b += factor * lf[j, _COLOR + 2] * (ia * odb * oab + kd * odb + ks * osb)
    return r, g, b


@njit(nogil=True, cache=True)
def _shade(points, normals, view, shape, lit, diffuse, specular, emissive, ambient, shininess,
           occlusion, lk, lf, scope, vis, out):  # pragma: no cover (compiled)
    vstep = 1 if vis.shape[0] > 1 else 0      # one row: the same visibility for all
    for i in range(shape.shape[0]):           # no ``continue``: see _light_sum
        if lit[i]:
            r, g, b = _light_sum(
                shape[i], normals[i, 0], normals[i, 1], normals[i, 2], view[i, 0], view[i, 1],
                view[i, 2], points[i, 0], points[i, 1], points[i, 2], diffuse[i, 0],
                diffuse[i, 1], diffuse[i, 2], specular[i, 0], specular[i, 1], specular[i, 2],
                ambient[i, 0], ambient[i, 1], ambient[i, 2], 128.0 * shininess[i], vis,
                i * vstep, lk, lf, scope)
            occ = occlusion[i]
            out[i, 0] = emissive[i, 0] + occ * r
            out[i, 1] = emissive[i, 1] + occ * g
            out[i, 2] = emissive[i, 2] + occ * b
        else:
            out[i, 0], out[i, 1], out[i, 2] = diffuse[i, 0], diffuse[i, 1], diffuse[i, 2]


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


@njit(nogil=True, cache=True)
def _shade_opaque(points, dirs, tri, u, v, ng, normals, colors, tri_shape, m_diffuse,
                  m_specular, m_emissive, m_ambient, m_shininess, m_lit, m_solid, m_has_color,
                  lk, lf, scope, out):  # pragma: no cover (compiled)
    have_colors = colors.shape[0] > 0
    all_visible = np.ones((1, lk.shape[0]))
    for i in range(tri.shape[0]):
        t = tri[i]
        s = tri_shape[t]
        dx, dy, dz = np.float64(dirs[i, 0]), np.float64(dirs[i, 1]), np.float64(dirs[i, 2])
        d_len = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / d_len, dy / d_len, dz / d_len
        w0 = 1.0 - u[i] - v[i]
        w1 = u[i]
        w2 = v[i]
        nx, ny, nz = _normal_at(i, t, dx, dy, dz, u, v, ng, normals, not m_solid[s])
        if have_colors and m_has_color[s]:
            odr = w0 * colors[t, 0, 0] + w1 * colors[t, 1, 0] + w2 * colors[t, 2, 0]
            odg = w0 * colors[t, 0, 1] + w1 * colors[t, 1, 1] + w2 * colors[t, 2, 1]
            odb = w0 * colors[t, 0, 2] + w1 * colors[t, 1, 2] + w2 * colors[t, 2, 2]
        else:
            odr, odg, odb = m_diffuse[s, 0], m_diffuse[s, 1], m_diffuse[s, 2]
        if m_lit[s]:                        # no ``continue``: see _light_sum
            oa = m_ambient[s]
            r, g, b = _light_sum(
                s, nx, ny, nz, -dx, -dy, -dz, points[i, 0], points[i, 1], points[i, 2], odr,
                odg, odb, m_specular[s, 0], m_specular[s, 1], m_specular[s, 2], oa, oa, oa,
                128.0 * m_shininess[s], all_visible, 0, lk, lf, scope)
            out[i, 0] = m_emissive[s, 0] + r
            out[i, 1] = m_emissive[s, 1] + g
            out[i, 2] = m_emissive[s, 2] + b
        else:
            out[i, 0], out[i, 1], out[i, 2] = odr, odg, odb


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


@njit(nogil=True, cache=True)
def _shade_primary(t_hit, tri, geom, u, v, ng, dirs, origins, eye, near, normals, colors,
                   tri_shape, m_diffuse, m_specular, m_emissive, m_ambient, m_shininess, m_lit,
                   m_solid, m_has_color, lk, lf, scope, sky, offset, out_color, out_alpha,
                   out_tri, out_depth, culled):  # pragma: no cover (compiled)
    have_colors = colors.shape[0] > 0
    have_origins = origins.shape[0] > 0
    have_depth = out_depth.shape[0] > 0
    have_sky = sky.shape[0] > 0
    all_visible = np.ones((1, lk.shape[0]))
    limit = 3.4028234663852886e38
    n_culled = 0
    for i in range(t_hit.shape[0]):      # one ``continue``, after _light_sum (see there)
        k = offset + i
        t = tri[i]
        if geom[i] >= 0:
            s = tri_shape[t]
            # np.float64, not float(): numba's float() keeps a float32 a float32.
            th = np.float64(t_hit[i])
            rx, ry, rz = np.float64(dirs[i, 0]), np.float64(dirs[i, 1]), np.float64(dirs[i, 2])
            back = ng[i, 0] * rx + ng[i, 1] * ry + ng[i, 2] * rz > 0.0
            if th < near or (back and m_solid[s]):
                culled[n_culled] = i
                n_culled += 1
            else:
                if have_origins:
                    ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
                else:
                    ox, oy, oz = eye[0], eye[1], eye[2]
                px, py, pz = ox + th * rx, oy + th * ry, oz + th * rz
                d_len = math.sqrt(rx * rx + ry * ry + rz * rz)
                dx, dy, dz = rx / d_len, ry / d_len, rz / d_len
                w0 = 1.0 - u[i] - v[i]
                w1 = np.float64(u[i])
                w2 = np.float64(v[i])
                nx, ny, nz = _normal_at(i, t, dx, dy, dz, u, v, ng, normals, not m_solid[s])
                if have_colors and m_has_color[s]:
                    odr = w0 * colors[t, 0, 0] + w1 * colors[t, 1, 0] + w2 * colors[t, 2, 0]
                    odg = w0 * colors[t, 0, 1] + w1 * colors[t, 1, 1] + w2 * colors[t, 2, 1]
                    odb = w0 * colors[t, 0, 2] + w1 * colors[t, 1, 2] + w2 * colors[t, 2, 2]
                else:
                    odr, odg, odb = m_diffuse[s, 0], m_diffuse[s, 1], m_diffuse[s, 2]
                if m_lit[s]:
                    oa = m_ambient[s]
                    r, g, b = _light_sum(
                        s, nx, ny, nz, -dx, -dy, -dz, px, py, pz, odr, odg, odb,
                        m_specular[s, 0], m_specular[s, 1], m_specular[s, 2], oa, oa, oa,
                        128.0 * m_shininess[s], all_visible, 0, lk, lf, scope)
                    r += m_emissive[s, 0]
                    g += m_emissive[s, 1]
                    b += m_emissive[s, 2]
                else:
                    r, g, b = odr, odg, odb
                out_color[k, 0] = min(max(r, -limit), limit)
                out_color[k, 1] = min(max(g, -limit), limit)
                out_color[k, 2] = min(max(b, -limit), limit)
                out_alpha[k] = 1.0
                out_tri[k] = t
                if have_depth:
                    out_depth[k] = th
                continue
        # a miss, or a culled first hit (the general path may still find a surface)
        if have_sky:
            out_color[k, 0] = sky[0]
            out_color[k, 1] = sky[1]
            out_color[k, 2] = sky[2]
        out_alpha[k] = 0.0
        out_tri[k] = -1
        if have_depth:
            out_depth[k] = math.inf
    return n_culled


def shade_hits(frame: FrameScene, tables: ShadingTables, points: np.ndarray,
               directions: np.ndarray, tri: np.ndarray, u: np.ndarray, v: np.ndarray,
               ng: np.ndarray) -> np.ndarray:
    """Linear RGB (k, 3) of hits, lit without shadow rays (normals, surface, lights)."""
    from x3dtrace.shading.surface import surface

    normals = shading_normals(frame, directions, tri, u, v, ng)
    s = surface(frame, points, directions, tri, u, v, ng, normals=normals)
    return shade_surface(frame, tables, s)
