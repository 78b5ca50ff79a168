"""The X3D lighting equation over a batch of surface points (X3D-NOTES 1.1).

    I = OE + Σ_i on_i·att_i·spot_i·IL_i·(amb_i + dif_i + spec_i)
    amb = Ia·OD·Oa,  dif = I·OD·(N ⊙ L),  spec = I·OS·(N ⊙ H)^(128·shininess)

with ⊙ = max(dot, 0), H = (L+V)/|L+V|, 0⁰ = 1, specular not gated by N·L,
and no clamp before output.  The seed's simplified equation is the case of
one directional light.  Unlit points take their colour as it is.
One numpy pass per light; float64 throughout.  :func:`light_terms` exposes
each light's terms, for ``probe`` and tests; :func:`shade` sums them.

PhysicalMaterial points follow glTF 2.0's metallic-roughness model as the
Khronos sample viewer (and X_ITE's PBR shader) evaluate it for punctual
lights, in linear light, then encoded to sRGB (:mod:`x3dtrace.model.colorspace`):

    α = r², D = α²/(π((N·H)²(α²−1)+1)²),
    Vis = 0.5/(N·L·√((N·V)²(1−α²)+α²) + N·V·√((N·L)²(1−α²)+α²)),
    F(f0) = f0 + (1−f0)(1−V·H)⁵,
    dielectric = (1−F(0.04))·base/π + F(0.04)·D·Vis,  metal = F(base)·D·Vis,
    I = emissive + Σ_i on·att·spot·I_i·IL_i·(N·L)·((1−m)·dielectric + m·metal)

with r clamped to at least :data:`MIN_ROUGHNESS` (r = 0 makes D a 0/0 at
N·H = 1).  Light ambientIntensity and occlusion weigh image-based light only
in that model, so neither applies here; shadows scale a light as for
Material.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.frame.lights import light_factors
from x3dtrace.frame.types import FrameScene
from x3dtrace.model import transforms as tf
from x3dtrace.model.colorspace import linear_to_srgb
from x3dtrace.shading.surface import Surface


@dataclasses.dataclass(frozen=True)
class LightTerms:
    """One light's contribution at m lit points (arrays (m, 3) or (m,) float64).

    L, H : unit vectors; n_dot_l, n_dot_h : clamped at 0
    factor : on·att·spot (0 outside the light's scope or radius)
    ambient, diffuse, specular : the equation's terms before ``factor·IL``
    contribution : factor·IL·(ambient + diffuse + specular)
    """

    index: int
    L: np.ndarray
    H: np.ndarray
    n_dot_l: np.ndarray
    n_dot_h: np.ndarray
    factor: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    contribution: np.ndarray


def _lights_reaching(frame: FrameScene, s: Surface, idx: np.ndarray,
                     visibility: np.ndarray | None):
    """Yield (index, light, L, factor, lit_share) for each light whose scope holds some
    of the points ``idx``: L (m, 3) unit toward the light, factor (m,) on·att·spot (0
    outside the scope), lit_share (m,) 1 − shadowIntensity·(1 − visibility) for a
    shadow-casting light, else None."""
    scope = frame.light_scope[s.shape[idx]]                         # (m, n_lights)
    for index, light in enumerate(frame.lights):
        in_scope = scope[:, index]
        if not in_scope.any():
            continue
        L, factor = light_factors(light, s.points[idx])
        lit_share = None
        if visibility is not None and light.shadows:
            lit_share = 1.0 - light.shadow_intensity * (1.0 - visibility[idx, index])
        yield index, light, L, factor * in_scope, lit_share


def light_terms(frame: FrameScene, s: Surface, lit: np.ndarray,
                visibility: np.ndarray | None = None):
    """Yield :class:`LightTerms` of every light for the points ``lit`` (indices into s).

    visibility : (len(s), n_lights) fraction of each light reaching each point
    (shadow rays; None = all).  A shadow scales the diffuse and specular terms
    by 1 − shadowIntensity·(1 − visibility); the ambient term is not shadowed.
    """
    N, V = s.normals[lit], s.view[lit]
    OD, OS = s.diffuse[lit], s.specular[lit]
    Oa = s.ambient[lit]
    exponent = 128.0 * s.shininess[lit]
    for index, light, L, factor, lit_share in _lights_reaching(frame, s, lit, visibility):
        # Clamped dot products (⊙); H undefined when L = −V: N·H is then 0.
        n_dot_l = np.maximum(np.einsum("ij,ij->i", N, L), 0.0)
        H = tf.unitize(L + V)
        n_dot_h = np.maximum(np.einsum("ij,ij->i", N, H), 0.0)
        ambient = light.ambient * OD * Oa
        diffuse = light.intensity * OD * n_dot_l[:, None]
        specular = light.intensity * OS * np.power(n_dot_h, exponent)[:, None]  # 0**0 == 1
        if lit_share is not None:
            diffuse = diffuse * lit_share[:, None]
            specular = specular * lit_share[:, None]
        contribution = (factor[:, None] * light.color) * (ambient + diffuse + specular)
        yield LightTerms(index, L, H, n_dot_l, n_dot_h, factor, ambient, diffuse, specular,
                         contribution)


def shade(frame: FrameScene, s: Surface, visibility: np.ndarray | None = None) -> np.ndarray:
    """Linear RGB (m, 3) float64 of surface points ``s`` (before fog)."""
    color = np.where(s.lit[:, None], s.emissive, s.diffuse)
    lit = np.flatnonzero(s.lit & ~s.physical)
    if len(lit):
        total = np.zeros((len(lit), 3))
        for terms in light_terms(frame, s, lit, visibility):
            total += terms.contribution
        color[lit] += s.occlusion[lit][:, None] * total
    return shade_physical_into(frame, s, color, visibility)


#: Smallest perceptual roughness PhysicalMaterial is shaded with (Filament's bound).
MIN_ROUGHNESS = 0.045


@dataclasses.dataclass(frozen=True)
class PhysicalTerms:
    """One light's glTF terms at m PhysicalMaterial points ((m,) or (m, 3) float64).

    n_dot_l, n_dot_v, n_dot_h, v_dot_h : clamped at 0; factor : on·att·spot
    D, Vis : the GGX distribution and visibility; diffuse : (1−F(0.04))·base/π;
    specular_dielectric : F(0.04)·D·Vis; specular_metal : F(base)·D·Vis (the three
    BRDF parts scaled by the shadow's 1 − shadowIntensity·(1 − visibility))
    contribution : factor·I·IL·(N·L)·mix(dielectric, metal, metallic), linear
    """

    index: int
    L: np.ndarray
    H: np.ndarray
    n_dot_l: np.ndarray
    n_dot_v: np.ndarray
    n_dot_h: np.ndarray
    v_dot_h: np.ndarray
    factor: np.ndarray
    D: np.ndarray
    Vis: np.ndarray
    diffuse: np.ndarray
    specular_dielectric: np.ndarray
    specular_metal: np.ndarray
    contribution: np.ndarray


def _schlick(f0, v_dot_h):
    return f0 + (1.0 - f0) * ((1.0 - v_dot_h) ** 5)[:, None]


def physical_terms(frame: FrameScene, s: Surface, idx: np.ndarray,
                   visibility: np.ndarray | None = None):
    """Yield :class:`PhysicalTerms` of every light for PhysicalMaterial points ``idx``."""
    N, V, base = s.normals[idx], s.view[idx], s.diffuse[idx]
    metallic = s.metallic[idx][:, None]
    alpha = np.maximum(s.roughness[idx], MIN_ROUGHNESS) ** 2
    a2 = alpha * alpha
    n_dot_v = np.clip(np.einsum("ij,ij->i", N, V), 0.0, 1.0)
    for index, light, L, factor, lit_share in _lights_reaching(frame, s, idx, visibility):
        if lit_share is None:
            lit_share = np.ones(len(idx))
        H = tf.unitize(L + V)
        n_dot_l = np.clip(np.einsum("ij,ij->i", N, L), 0.0, 1.0)
        n_dot_h = np.clip(np.einsum("ij,ij->i", N, H), 0.0, 1.0)
        v_dot_h = np.clip(np.einsum("ij,ij->i", V, H), 0.0, 1.0)
        D = a2 / (np.pi * (n_dot_h ** 2 * (a2 - 1.0) + 1.0) ** 2)
        ggx = (n_dot_l * np.sqrt(n_dot_v ** 2 * (1.0 - a2) + a2)
               + n_dot_v * np.sqrt(n_dot_l ** 2 * (1.0 - a2) + a2))
        Vis = np.where(ggx > 0.0, 0.5 / np.where(ggx > 0.0, ggx, 1.0), 0.0)
        f_dielectric = _schlick(np.full((len(idx), 3), 0.04), v_dot_h)
        specular = (D * Vis * lit_share)[:, None]
        diffuse = (1.0 - f_dielectric) * base / np.pi * lit_share[:, None]
        spec_dielectric = f_dielectric * specular
        spec_metal = _schlick(base, v_dot_h) * specular
        brdf = (1.0 - metallic) * (diffuse + spec_dielectric) + metallic * spec_metal
        contribution = (factor * n_dot_l)[:, None] * light.intensity * light.color * brdf
        yield PhysicalTerms(index, L, H, n_dot_l, n_dot_v, n_dot_h, v_dot_h, factor, D, Vis,
                            diffuse, spec_dielectric, spec_metal, contribution)


def shade_physical_into(frame: FrameScene, s: Surface, color: np.ndarray,
                        visibility: np.ndarray | None = None) -> np.ndarray:
    """Write the PhysicalMaterial points' colours (sRGB-encoded) into ``color`` (m, 3);
    the other rows are left alone.  Returns ``color``."""
    idx = np.flatnonzero(s.physical)
    if len(idx):
        linear = s.emissive[idx].copy()
        for terms in physical_terms(frame, s, idx, visibility):
            linear += terms.contribution
        color[idx] = linear_to_srgb(linear)
    return color


def _f0(fog, eye_world: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(m,) f0 of one Fog at world points: LINEAR (vis − dV)/vis, EXPONENTIAL
    exp(−dV/(vis − dV)), 0 beyond vis; dV measured in the fog's frame."""
    eye = tf.apply_points(fog.fog_from_world, eye_world[None])[0]
    d = np.linalg.norm(tf.apply_points(fog.fog_from_world, points) - eye, axis=1)
    vis = fog.visibility_range
    inside = d < vis
    if fog.exponential:
        with np.errstate(divide="ignore", over="ignore"):
            f0 = np.exp(-d / np.where(inside, vis - d, 1.0))
    else:
        f0 = (vis - d) / vis
    return np.where(inside, f0, 0.0)


def _fogs_of(frame: FrameScene, shape: np.ndarray | None):
    """(fog, selection) pairs covering the points: each LocalFog its shapes' points,
    the bound Fog the rest (fog None: those points are not fogged)."""
    if shape is None or not len(frame.local_fogs):
        return [(frame.fog, slice(None))]
    which = frame.shape_fog[shape]
    out = [(frame.fog, np.flatnonzero(which < 0))]
    for k, fog in enumerate(frame.local_fogs):
        out.append((fog, np.flatnonzero(which == k)))
    return out


def fog_factor(frame: FrameScene, points: np.ndarray,
               shape: np.ndarray | None = None) -> np.ndarray | None:
    """(m,) f0 at world points (None: no fog anywhere).

    The bound Fog, or for points of a shape under a LocalFog (``shape`` (m,) gives
    each point's shape) that LocalFog (X3D-NOTES 1.1 for the formula)."""
    parts = [(fog, sel) for fog, sel in _fogs_of(frame, shape) if fog is not None]
    if not parts:
        return None
    f0 = np.ones(len(points))
    for fog, sel in parts:
        f0[sel] = _f0(fog, frame.camera.position, points[sel])
    return f0


def apply_fog(frame: FrameScene, color: np.ndarray, points: np.ndarray,
              shape: np.ndarray | None = None) -> np.ndarray:
    """I = IF·(1 − f0) + f0·I for every shaded point, lit or not (each point with
    its fog: see :func:`fog_factor`)."""
    parts = [(fog, sel) for fog, sel in _fogs_of(frame, shape) if fog is not None]
    if not parts:
        return color
    out = color.copy()
    for fog, sel in parts:
        f0 = _f0(fog, frame.camera.position, points[sel])
        out[sel] = fog.color * (1.0 - f0)[:, None] + f0[:, None] * color[sel]
    return out
