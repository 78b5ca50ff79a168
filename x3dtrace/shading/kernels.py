"""Compiled per-hit kernels (:mod:`x3dtrace.kernel`): shading normals and the lighting sum.

The readable, term-by-term implementation of the X3D lighting equation is
:func:`x3dtrace.shading.equation.light_terms` (with :func:`x3dtrace.shading.surface.surface`);
it is what ``probe`` prints and what the tests check against the standard.
This module computes the same values in one pass per hit, without the
(m, 3) temporaries numpy needs for every operation, so that shading costs
less than casting.  :mod:`x3dtrace.shading.compiled` packs a frame's arrays for them;
``tests/unit/shading/test_kernels.py`` holds the two paths to 1e-12.
Kernels release the GIL, so the render's worker threads shade in parallel.

This file is compiled source (numba, ahead of time at install): it imports only
numpy, math and :mod:`x3dtrace.kernel`.
"""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.kernel import helper, kernel

#: Light kinds the light loop branches on: each ``LightKind.kernel_id`` of
#: :data:`x3dtrace.frame.lights.LIGHT_KINDS` (a test holds the two equal).
DIRECTIONAL, POINT, SPOT = 0, 1, 2
_DIRECTIONAL, _SPOT = DIRECTIONAL, SPOT


@helper(inline=True)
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


@kernel("f8[:,:] i8[:] f8[:] f8[:] f8[:,:] f8[:,:,:] i8[:] b1[:] f8[:,:]", writes="out")
def _normals(dirs, tri, u, v, ng, normals, tri_shape, m_solid, out):  # pragma: no cover
    for i in range(tri.shape[0]):
        t = tri[i]
        nx, ny, nz = _normal_at(i, t, dirs[i, 0], dirs[i, 1], dirs[i, 2], u, v, ng, normals,
                                not m_solid[tri_shape[t]])
        out[i, 0], out[i, 1], out[i, 2] = nx, ny, nz


# Packed light table (built by x3dtrace.shading.compiled.pack_lights) (one row per light), so the inlined light loop takes few arguments.
_COLOR, _INTENSITY, _AMBIENT, _LOCATION, _DIRECTION, _ATTEN = 0, 3, 4, 5, 8, 11
_RADIUS, _BEAM, _CUTOFF, _FROM_WORLD, _LOCAL, _SHADOW, _WIDTH = 14, 15, 16, 17, 29, 32, 33


@helper(inline=True)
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


@kernel("f8[:,:] f8[:,:] f8[:,:] i8[:] b1[:] f8[:,:] f8[:,:] f8[:,:] f8[:,:] f8[:] f8[:] "
        "i8[:] f8[:,:] b1[:,:] f8[:,:] f8[:,:]", writes="out")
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


@kernel("f8[:,:] f4[:,:] i8[:] f8[:] f8[:] f8[:,:] f8[:,:,:] f8[:,:,:] i8[:] f8[:,:] f8[:,:] "
        "f8[:,:] f8[:] f8[:] b1[:] b1[:] b1[:] i8[:] f8[:,:] b1[:,:] f8[:,:]", writes="out")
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


_PRIMARY_INPUTS = ("f4[:] i4[:] i4[:] f4[:] f4[:] f4[:,:] f4[:,:] f8[:,:] f8[:] f8 f8[:,:,:] "
                   "f8[:,:,:] i8[:] f8[:,:] f8[:,:] f8[:,:] f8[:] f8[:] b1[:] b1[:] b1[:] i8[:] "
                   "f8[:,:] b1[:,:] f8[:] i8")


@kernel(_PRIMARY_INPUTS + " f4[:,:] f4[:] i4[:] f8[:] i8[:] -> i8",   # the image's float32 planes
        _PRIMARY_INPUTS + " f8[:,:] f8[:] i8[:] f8[:] i8[:] -> i8",   # float64 ones
        writes=("out_color", "out_alpha", "out_tri", "out_depth", "culled"))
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
