"""Surface values at hit points: position, shading normal, and material terms.

Table 17.2/17.3 of the standard (X3D-NOTES section 1.3): a Color node gives
the diffuse colour OD of lit shapes and the colour of unlit ones; without
Material a shape is unlit (white, or its Color).  Textures modulate (X3D 4)
or replace (X3D 3 tables, ``texture_mode="replace"``):

    1 channel  OD = IT·(IC or ID)                 alpha unchanged
    2 channels OD = IT·(IC or ID)                 A = AT·(1−TM) (replace: AT)
    3 channels OD = IT_rgb·(IC or ID) (replace: IT_rgb)
    4 channels as 3, and A = AT·(1−TM) (replace: AT)

and X3D 4 Material textures multiply their factors (emissive, specular,
shininess by the texture's alpha or intensity, ambient, occlusion).

PhysicalMaterial (glTF 2.0 channels): baseTexture and emissiveTexture are
decoded from sRGB to linear and multiply baseColor and emissiveColor;
metallicRoughnessTexture's blue channel multiplies metallic and its green
channel roughness; occlusionTexture's red channel is kept (it weighs
image-based light only, which x3dtrace has none of).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.frame.types import SLOTS, TEXGEN_MODES, FrameScene
from x3dtrace.model import transforms as tf
from x3dtrace.model.colorspace import srgb_to_linear

DIFFUSE, EMISSIVE, SPECULAR, SHININESS, AMBIENT, OCCLUSION, METALLIC_ROUGHNESS = \
    range(len(SLOTS))


@dataclasses.dataclass(frozen=True)
class Differentials:
    """How a primary ray moves from one pixel to the next (world units per pixel).

    do_dx, do_dy : (3,) origin change; dd_dx, dd_dy : (3,) direction change
    (directions unnormalised, as the camera makes them).
    """

    do_dx: np.ndarray
    do_dy: np.ndarray
    dd_dx: np.ndarray
    dd_dy: np.ndarray


@dataclasses.dataclass(frozen=True)
class Surface:
    """m hit points.  Arrays are (m, 3) float64 unless noted.

    points, normals (unit, facing the viewer on two-sided shapes), view (unit, to the eye)
    shape : (m,) int64; lit : (m,) bool
    diffuse (OD), specular (OS), emissive (OE), ambient (Oa, per channel once an
    ambient texture applies); shininess, alpha, occlusion (multiplies the lit sum) : (m,)
    physical : (m,) bool, PhysicalMaterial points: ``diffuse`` is the linear base
    colour, ``emissive`` linear; metallic, roughness : (m,) (0 elsewhere)
    """

    points: np.ndarray
    normals: np.ndarray
    view: np.ndarray
    shape: np.ndarray
    lit: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emissive: np.ndarray
    ambient: np.ndarray
    shininess: np.ndarray
    alpha: np.ndarray
    occlusion: np.ndarray
    physical: np.ndarray
    metallic: np.ndarray
    roughness: np.ndarray


def shading_normals(frame: FrameScene, directions, tri, u, v, ng) -> np.ndarray:
    """(m, 3) unit shading normals: barycentric blend of the corner normals,
    turned toward the viewer on two-sided shapes (X3D-NOTES 1.1)."""
    mesh, mat = frame.mesh, frame.materials
    w = np.stack([1.0 - u - v, u, v], axis=1)
    ng_unit = tf.unitize(ng, -directions)
    normals = tf.unitize(np.einsum("mk,mki->mi", w, mesh.normals[tri]), ng_unit)
    back = np.einsum("ij,ij->i", ng, directions) > 0
    flip = back & ~mat.solid[mesh.tri_shape[tri]]
    return np.where(flip[:, None], -normals, normals)


def _texcoords(frame, tri, u, v):
    uv = frame.mesh.texcoords
    if uv is None:
        return np.zeros((len(tri), 2))
    c = uv[tri]
    return c[:, 0] * (1.0 - u - v)[:, None] + c[:, 1] * u[:, None] + c[:, 2] * v[:, None]


def generated_texcoords(frame: FrameScene, points, normals, modes) -> np.ndarray:
    """(k, 2) texture coordinates of TextureCoordinateGenerator camera-space modes
    (ISO/IEC 19775-1 18.4.8) at world points and unit normals (k, 3); ``modes`` (k,)
    indexes :data:`~x3dtrace.frame.types.TEXGEN_MODES`.

    In camera space (x right, y up, the eye at 0 looking down −z): SPHERE is the
    sphere map of the reflected view vector r, (rx/m + ½, ry/m + ½) with
    m = 2·√(rx² + ry² + (rz + 1)²); CAMERASPACENORMAL, CAMERASPACEPOSITION,
    CAMERASPACEREFLECTIONVECTOR and COORD-EYE take x and y of the normal, the
    position, r and the position.
    """
    basis = frame.camera.basis
    position = (points - frame.camera.position) @ basis
    normal = normals @ basis
    view = tf.unitize(position)
    r = view - 2.0 * np.einsum("ij,ij->i", normal, view)[:, None] * normal
    m = 2.0 * np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + (r[:, 2] + 1.0) ** 2)
    sphere = np.stack([r[:, 0], r[:, 1]], axis=1) / np.where(m > 0, m, 1.0)[:, None] + 0.5
    choices = {"SPHERE": sphere, "CAMERASPACENORMAL": normal[:, :2],
               "CAMERASPACEPOSITION": position[:, :2],
               "CAMERASPACEREFLECTIONVECTOR": r[:, :2], "COORD-EYE": position[:, :2]}
    out = np.zeros((len(points), 2))
    for name, st in choices.items():
        sel = modes == TEXGEN_MODES.index(name)
        out[sel] = st[sel]
    return out


def footprint(frame: FrameScene, tri, points, origins, directions, diff: Differentials,
              compiled: bool = False):
    """(m,) size in texture-coordinate units of each hit's pixel (ray differentials).

    The neighbouring pixels' rays are intersected with the hit triangle's plane
    and the offsets mapped to texture space by the triangle's (s, t) gradient.
    origins (m, 3) and directions (m, 3) are the hits' primary rays; compiled:
    :func:`x3dtrace.textures.kernels.footprint` computes the same.
    """
    mesh = frame.mesh
    if mesh.texcoords is None:
        return np.zeros(len(tri))
    if compiled:
        from x3dtrace.textures import kernels as texture_kernels
        return texture_kernels.footprint(mesh.positions, mesh.triangles, mesh.texcoords, tri,
                                         points, origins, directions, diff.do_dx, diff.do_dy,
                                         diff.dd_dx, diff.dd_dy)
    p = mesh.positions[mesh.triangles[tri]]                        # (m, 3, 3)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    n = np.cross(e1, e2)
    uv = mesh.texcoords[tri]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    g11 = np.einsum("ij,ij->i", e1, e1)
    g12 = np.einsum("ij,ij->i", e1, e2)
    g22 = np.einsum("ij,ij->i", e2, e2)
    det = g11 * g22 - g12 * g12
    safe = np.where(np.abs(det) > 0, det, 1.0)
    sizes = []
    for do, dd in ((diff.do_dx, diff.dd_dx), (diff.do_dy, diff.dd_dy)):
        o2, d2_ = origins + do, directions + dd
        denom = np.einsum("ij,ij->i", d2_, n)
        t2 = np.einsum("ij,ij->i", points - o2, n) / np.where(np.abs(denom) > 0, denom, 1e-300)
        dp = o2 + t2[:, None] * d2_ - points
        b1 = np.einsum("ij,ij->i", dp, e1)
        b2 = np.einsum("ij,ij->i", dp, e2)
        a = (g22 * b1 - g12 * b2) / safe
        b = (g11 * b2 - g12 * b1) / safe
        duv = a[:, None] * d1 + b[:, None] * d2
        sizes.append(np.sqrt(np.einsum("ij,ij->i", duv, duv)))
    size = np.maximum(sizes[0], sizes[1])
    return np.where(np.isfinite(size) & (np.abs(det) > 0), size, 0.0)


def surface(frame: FrameScene, points: np.ndarray, directions: np.ndarray, tri: np.ndarray,
            u: np.ndarray, v: np.ndarray, ng: np.ndarray, normals: np.ndarray | None = None,
            origins: np.ndarray | None = None, raw_directions: np.ndarray | None = None,
            diff: Differentials | None = None, compiled: bool = False) -> Surface:
    """Surface values for hits on triangles ``tri`` (m,) at barycentrics (u, v).

    directions : (m, 3) unit ray directions; ng : (m, 3) geometric normals;
    normals : precomputed shading normals (else :func:`shading_normals`);
    origins, raw_directions, diff : the primary rays and their differentials,
    for filtered texture lookups (without them textures use their finest level);
    compiled : footprints and lookups by :mod:`x3dtrace.textures.kernels` (same values).
    """
    mesh, mat = frame.mesh, frame.materials
    shape = mesh.tri_shape[tri]
    if normals is None:
        normals = shading_normals(frame, directions, tri, u, v, ng)
    m = len(tri)
    diffuse = mat.diffuse[shape]
    specular = mat.specular[shape]
    emissive = mat.emissive[shape]
    ambient_1 = mat.ambient[shape]
    shininess = mat.shininess[shape]
    transparency = mat.transparency[shape]
    back = mat.has_back[shape]
    if back.any():
        back &= np.einsum("ij,ij->i", ng, directions) > 0
    if back.any():
        # Back faces of two-sided shapes with a backMaterial or TwoSidedMaterial.
        b = shape[back]
        diffuse, specular, emissive = diffuse.copy(), specular.copy(), emissive.copy()
        ambient_1, shininess, transparency = ambient_1.copy(), shininess.copy(), \
            transparency.copy()
        diffuse[back], specular[back] = mat.back_diffuse[b], mat.back_specular[b]
        emissive[back], ambient_1[back] = mat.back_emissive[b], mat.back_ambient[b]
        shininess[back], transparency[back] = mat.back_shininess[b], mat.back_transparency[b]
    alpha = 1.0 - transparency
    if mesh.colors is not None:
        colored = mat.has_color[shape]
        if np.any(colored):
            c = mesh.colors[tri[colored]]
            uu, vv = u[colored][:, None], v[colored][:, None]
            rgba = c[:, 0] * (1 - uu - vv) + c[:, 1] * uu + c[:, 2] * vv
            diffuse = diffuse.copy()
            diffuse[colored] = rgba[:, :3]
            with_alpha = mat.rgba[shape[colored]]
            if with_alpha.any():
                idx = np.flatnonzero(colored)[with_alpha]
                a = rgba[with_alpha, 3]
                # ColorRGBA: its alpha replaces (X3D 3 tables) or multiplies (X_ITE, 4.0).
                alpha[idx] = a if frame.texture_mode == "replace" else a * alpha[idx]
    ambient = np.repeat(ambient_1[:, None], 3, axis=1)
    occlusion = np.ones(m)
    physical = mat.physical[shape]
    metallic, roughness = mat.metallic[shape], mat.roughness[shape]
    slots = mat.texture[shape]                                      # (m, n_slots)
    if frame.textures and (slots >= 0).any():
        st = _texcoords(frame, tri, u, v)
        size = None
        if diff is not None and origins is not None:
            size = footprint(frame, tri, points, origins, raw_directions, diff, compiled)
        texgen = mat.texgen[shape]
        if texgen.any():
            generated = np.flatnonzero(texgen)
            st[generated] = generated_texcoords(frame, points[generated],
                                                normals[generated], texgen[generated])
            if size is not None:
                size[generated] = 0.0          # no footprint: the finest level
        diffuse, specular, emissive = diffuse.copy(), specular.copy(), emissive.copy()
        for slot in range(slots.shape[1]):
            column = slots[:, slot]
            low, high = column.min(), column.max()
            if high < 0:
                continue                                    # no texture in this slot
            for index in ((high,) if low == high else np.unique(column)):
                if index < 0:
                    continue
                sel = np.arange(m) if low == high else np.flatnonzero(column == index)
                texture = frame.textures[index]
                value = texture.sample(st[sel], None if size is None else size[sel],
                                       frame.texture_filter, compiled)
                rgb = value[:, :3] if value.shape[1] >= 3 else np.repeat(value[:, :1], 3, 1)
                t_alpha = value[:, -1] if value.shape[1] in (2, 4) else None
                if slot in (DIFFUSE, EMISSIVE) and physical[sel].any():
                    rgb = np.where(physical[sel, None], srgb_to_linear(rgb), rgb)
                if slot == METALLIC_ROUGHNESS:
                    # glTF: roughness in green, metallic in blue (a grey image: both).
                    metallic, roughness = metallic.copy(), roughness.copy()
                    metallic[sel] *= rgb[:, 2]
                    roughness[sel] *= rgb[:, 1]
                elif slot == DIFFUSE:
                    if frame.texture_mode == "replace" and value.shape[1] >= 3:
                        diffuse[sel] = rgb
                    else:
                        diffuse[sel] = rgb * diffuse[sel]
                    if t_alpha is not None:
                        alpha[sel] = t_alpha if frame.texture_mode == "replace" else \
                            t_alpha * alpha[sel]
                elif slot == EMISSIVE:
                    emissive[sel] *= rgb
                elif slot == SPECULAR:
                    specular[sel] *= rgb
                elif slot == SHININESS:
                    shininess = shininess.copy()
                    shininess[sel] *= t_alpha if t_alpha is not None else rgb[:, 0]
                elif slot == AMBIENT:
                    ambient[sel] *= rgb
                elif slot == OCCLUSION:
                    strength = mat.occlusion_strength[shape[sel]]
                    occlusion[sel] = 1.0 + strength * (rgb[:, 0] - 1.0)
    return Surface(points, normals, -directions, shape, mat.lit[shape], diffuse, specular,
                   emissive, ambient, shininess, np.clip(alpha, 0.0, 1.0), occlusion, physical,
                   metallic, roughness)


def alpha_at(frame: FrameScene, tri: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(m,) alpha of hits, for shadow rays through translucent surfaces (finest texture level)."""
    m = len(tri)
    z = np.zeros((m, 3))
    s = surface(frame, z, np.tile([0.0, 0.0, -1.0], (m, 1)), tri, u, v, z + [0.0, 0.0, 1.0],
                normals=z)
    return s.alpha
