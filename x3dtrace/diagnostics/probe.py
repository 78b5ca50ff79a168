"""Look inside a render: what one pixel's ray hit and every term of its colour,
and the value of any field at time t.

``probe_pixel`` casts the pixel-centre ray (spp 1) through exactly the
renderer's pipeline — ``evaluate → flatten → Accelerator →
Camera.primary_rows`` — takes the pixel's value from the renderer's own
``integrator.shade_rays`` on that image row, and the breakdown of its first
visible surface from ``integrator.trace``, ``materials.surface``,
``integrator.shadow_visibility`` and ``shade.light_terms``, so the numbers it
prints are the numbers the renderer computes (``tests/unit/diagnostics/test_probe.py``
holds its total equal to the rendered pixel, bit for bit in float32, and the
sum of the terms to the kernel's colour within 1e-12).

``probe_field`` reads ``DEF.field`` after the event cascade at t
(``animate.evaluate(graph, t).get(node, field)``); output-only and
input-only events, which are not stored fields, are read from a record of
the cascade's events at that timestamp.

:func:`prepare`, :func:`cast_rows` and :func:`hit_normals` are shared with
:mod:`x3dtrace.diagnostics.passes`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.diagnostics.numbers import jsonable, num, vec
from x3dtrace.frame.types import FrameScene
from x3dtrace.model.errors import X3DError
from x3dtrace.output.image import to_8bit
from x3dtrace.render import PreparedFrame, RenderOptions, prepare_frame, sample_offsets
from x3dtrace.shading import integrator
from x3dtrace.shading.compiled import shade_surface
from x3dtrace.shading.compiled import shading_normals as fast_normals
from x3dtrace.shading.equation import (
    LightTerms,
    apply_fog,
    fog_factor,
    light_terms,
    physical_terms,
    shade,
    shade_physical_into,
)
from x3dtrace.shading.surface import Surface, shading_normals, surface

# -- casting rays as the renderer does ----------------------------------------------------


#: What :func:`prepare` returns: the renderer's own prepared frame.
FrameSetup = PreparedFrame


def prepare(scene, width: int, height: int, time: float = 0.0, **options) -> PreparedFrame:
    """Evaluate, flatten and build the accelerator of ``scene`` with the renderer's own
    :func:`~x3dtrace.render.prepare_frame`.

    scene : a :class:`~x3dtrace.scene.Scene`; options : RenderOptions keywords
    (viewpoint, tessellation, seed_splines, straighten_horizon, kernel, spp, …).
    """
    options.setdefault("resource_roots", getattr(scene, "resource_roots", ()))
    return prepare_frame(scene.graph, width, height, time, RenderOptions(**options))


@dataclasses.dataclass(frozen=True)
class RowHits:
    """The pixel-centre rays of image rows ``row0:row1`` and their first visible
    surfaces, built exactly as ``render._render_tile`` builds them at spp 1.

    n = (row1 − row0)·width rays, row-major.  origins : (n, 3) float64 or None
    (perspective: every ray starts at the eye); directions : (n, 3) float32 with
    d·forward = 1 (``Camera.primary_rows``); hits : ``integrator.SurfaceHits`` of
    the k rays that hit (``hits.ray`` indexes the n rays; back faces of solid
    shapes and geometry before the near plane passed); unit : (k, 3) float64
    unit directions of those rays, normalised as the renderer does.
    """

    row0: int
    row1: int
    width: int
    origins: np.ndarray | None
    directions: np.ndarray
    hits: integrator.SurfaceHits
    unit: np.ndarray


def cast_rows(setup: FrameSetup, row0: int, row1: int) -> RowHits:
    """Trace the centre rays of image rows ``row0:row1`` ((0, 0) is the top-left pixel)."""
    camera = setup.frame.camera
    origins, directions = camera.primary_rows(row0, row1, setup.width, setup.height,
                                              sample_offsets(1))
    hits = integrator.trace(setup.frame, setup.accel, origins, directions, camera.near,
                            camera.far, setup.options.max_layers)
    unit = directions[hits.ray].astype(np.float64)
    unit /= np.sqrt(np.einsum("ij,ij->i", unit, unit))[:, None]
    return RowHits(row0, row1, setup.width, origins, directions, hits, unit)


def hit_normals(setup: FrameSetup, rows: RowHits, which=slice(None)) -> np.ndarray:
    """(k, 3) unit shading normals of the hits ``which``, by the render's kernel."""
    h = rows.hits
    normals = fast_normals if setup.tables is not None else shading_normals
    return normals(setup.frame, rows.unit[which], h.tri[which], h.u[which], h.v[which],
                   h.ng[which])


def hit_surface(setup: FrameSetup, rows: RowHits, which=slice(None)) -> Surface:
    """``materials.surface`` of the hits ``which`` (default all), with the arguments
    the renderer gives it (its normals, the rays and their differentials)."""
    h = rows.hits
    frame = setup.frame
    d = rows.directions[h.ray[which]]
    ray_origins = (rows.origins[h.ray[which]] if rows.origins is not None
                   else np.broadcast_to(frame.camera.position, d.shape))
    diff = integrator.differentials(frame, setup.width, setup.height, 1)
    return surface(frame, h.points[which], rows.unit[which], h.tri[which], h.u[which],
                   h.v[which], h.ng[which], normals=hit_normals(setup, rows, which),
                   origins=ray_origins, raw_directions=d, diff=diff)


def eye_distance(setup: FrameSetup, points: np.ndarray) -> np.ndarray:
    """(m,) float64 distance from the eye to world points (m, 3) along their rays.

    Perspective: |P − eye|.  Orthographic (parallel rays): the distance from
    the viewpoint's plane, (P − eye)·forward.
    """
    camera = setup.frame.camera
    rel = points - camera.position
    if camera.ortho is not None:
        return rel @ camera.forward
    return np.sqrt(np.einsum("ij,ij->i", rel, rel))


# -- one pixel ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LightReport:
    """One light at the probed point (X3D-NOTES 1.1); vectors (3,) float64.

    in_scope False: the light does not reach this shape (its group, or a
    non-global light elsewhere) and the remaining fields are None.
    ambient, diffuse, specular : the terms before ``factor·IL`` (diffuse and
    specular already scaled by ``lit_share`` when the light casts shadows);
    total_terms = ambient + diffuse + specular; contribution = factor·IL·total_terms.
    visibility : fraction of the light its shadow rays let through (None: the
    light casts no shadows); lit_share = 1 − shadowIntensity·(1 − visibility).
    """

    index: int
    label: str
    kind: str
    color: np.ndarray
    intensity: float
    ambient_intensity: float
    in_scope: bool
    L: np.ndarray | None = None
    H: np.ndarray | None = None
    n_dot_l: float | None = None
    n_dot_h: float | None = None
    factor: float | None = None
    ambient: np.ndarray | None = None
    diffuse: np.ndarray | None = None
    specular: np.ndarray | None = None
    total_terms: np.ndarray | None = None
    contribution: np.ndarray | None = None
    visibility: float | None = None
    lit_share: float | None = None


@dataclasses.dataclass(frozen=True)
class PixelProbe:
    """Everything about one pixel's centre ray.  Vectors are (3,) float64.

    The first visible surface: ``surface_color`` is the lighting equation's
    I_rgb there (OE + occlusion·Σ contributions, or the unlit colour),
    ``fogged`` the same after the Fog blend (``fog`` = f0, None without Fog),
    ``alpha`` its opacity.  ``total`` is the renderer's pixel in float64 —
    ``fogged`` itself for an opaque surface, else composited with what lies
    behind it, and the background on a miss; the image holds
    ``float32(total)``.  clamped = clip(total, 0, 1); rgb8 = the PNG's value,
    round(clamp(float32(total))·255).
    """

    scene: str
    pixel: tuple[int, int]
    size: tuple[int, int]
    time: float
    origin: np.ndarray
    direction: np.ndarray
    hit: bool
    total: np.ndarray
    clamped: np.ndarray
    rgb8: tuple[int, int, int]
    background: np.ndarray | None = None
    shape_index: int | None = None
    path: tuple[str, ...] = ()
    geometry: str | None = None
    triangle: int | None = None
    triangle_in_shape: int | None = None
    barycentric: tuple[float, float] | None = None
    point: np.ndarray | None = None
    distance: float | None = None
    normal: np.ndarray | None = None
    view: np.ndarray | None = None
    lit: bool | None = None
    diffuse_color: np.ndarray | None = None
    specular_color: np.ndarray | None = None
    emissive: np.ndarray | None = None
    ambient_intensity: np.ndarray | None = None
    shininess: float | None = None
    occlusion: float | None = None
    alpha: float | None = None
    lights: tuple[LightReport, ...] = ()
    surface_color: np.ndarray | None = None
    fog: float | None = None
    fog_color: np.ndarray | None = None
    fogged: np.ndarray | None = None
    physical: bool = False                 # PhysicalMaterial (glTF metallic-roughness)
    metallic: float | None = None
    roughness: float | None = None

    @property
    def exponent(self) -> float | None:
        return None if self.shininess is None else 128.0 * self.shininess

    def as_dict(self) -> dict:
        """JSON-ready dict (lists and floats; keys as in the dataclass)."""
        return jsonable(dataclasses.asdict(self) | {"exponent": self.exponent})

    def text(self) -> str:
        return format_pixel(self)


def probe_pixel(scene, x: int, y: int, width: int = 640, height: int = 480,
                time: float = 0.0, **options) -> PixelProbe:
    """Probe pixel (x, y) — (0, 0) top-left — of a ``width``×``height`` render at ``time``.

    options : RenderOptions keywords (viewpoint, tessellation, seed_splines,
    straighten_horizon, …); spp must be 1 (the probe follows the centre ray).
    Raises :class:`X3DError` for a pixel outside the image.
    """
    if options.get("spp", 1) != 1:
        raise X3DError("probe --pixel follows the pixel's centre ray (spp 1); spp applies "
                       "to --pass color only")
    options.pop("spp", None)
    if not (0 <= x < width and 0 <= y < height):
        raise X3DError(f"pixel ({x}, {y}) is outside the {width}x{height} image "
                       f"(x 0..{width - 1}, y 0..{height - 1}, (0, 0) top-left)")
    setup = prepare(scene, width, height, time, **options)
    return probe_setup(setup, x, y, scene.path)


def probe_setup(setup: FrameSetup, x: int, y: int, scene_path: str = "") -> PixelProbe:
    """:func:`probe_pixel` on a prepared frame."""
    frame = setup.frame
    rows = cast_rows(setup, y, y + 1)                 # the whole row, as a render tile casts it
    # The pixel's value, by the renderer's own function on the same rays.
    color, _, _, _ = integrator.shade_rays(
        frame, setup.accel, setup.tables, rows.origins, rows.directions,
        integrator.differentials(frame, setup.width, setup.height, 1),
        setup.options.max_layers)
    total = color[x]
    direction = rows.directions[x].astype(np.float64)
    direction /= np.linalg.norm(direction)
    origin = rows.origins[x] if rows.origins is not None else frame.camera.position
    common = dict(scene=str(scene_path), pixel=(int(x), int(y)),
                  size=(setup.width, setup.height), time=setup.time,
                  origin=np.asarray(origin, dtype=np.float64), direction=direction,
                  **_finish(total))
    found = np.flatnonzero(rows.hits.ray == x)
    if len(found) == 0:
        return PixelProbe(hit=False, background=total, **common)
    # The first visible surface, term by term, as integrator._shade_hits computes it.
    k = found[:1]
    h = rows.hits
    s = hit_surface(setup, rows, k)
    visibility = integrator.shadow_visibility(frame, setup.accel, h.points[k], h.ng[k],
                                              rows.unit[k], s.shape, setup.options.max_layers)
    c = (shade_physical_into(frame, s, shade_surface(frame, setup.tables, s, visibility),
                             visibility) if setup.tables is not None
         else shade(frame, s, visibility))
    f0 = fog_factor(frame, h.points[k], s.shape)
    tri = int(h.tri[k[0]])
    shape = int(s.shape[0])
    inst = frame.shapes[shape]
    first = int(np.searchsorted(frame.mesh.tri_shape, shape))   # tri_shape ascends
    lights = _light_reports(frame, s, visibility) if s.lit[0] else ()
    return PixelProbe(
        hit=True, shape_index=shape, path=inst.path, geometry=inst.geometry.label(),
        triangle=tri, triangle_in_shape=tri - first,
        barycentric=(float(h.u[k[0]]), float(h.v[k[0]])), point=s.points[0],
        distance=float(eye_distance(setup, s.points)[0]), normal=s.normals[0],
        view=s.view[0], lit=bool(s.lit[0]), diffuse_color=s.diffuse[0],
        specular_color=s.specular[0], emissive=s.emissive[0], ambient_intensity=s.ambient[0],
        shininess=float(s.shininess[0]), occlusion=float(s.occlusion[0]),
        alpha=float(s.alpha[0]), lights=lights, surface_color=c[0],
        fog=None if f0 is None else float(f0[0]),
        fog_color=_fog_color(frame, shape),
        fogged=apply_fog(frame, c, h.points[k], s.shape)[0], physical=bool(s.physical[0]),
        metallic=float(s.metallic[0]), roughness=float(s.roughness[0]), **common)


def _fog_color(frame: FrameScene, shape: int):
    """The colour of the fog on ``shape``: its LocalFog's, else the bound Fog's."""
    index = int(frame.shape_fog[shape]) if len(frame.shape_fog) else -1
    fog = frame.local_fogs[index] if index >= 0 else frame.fog
    return None if fog is None else fog.color


def _finish(total: np.ndarray) -> dict:
    """total, clamped and the 8-bit value the PNG gets (from the float32 image value)."""
    total = np.asarray(total, dtype=np.float64)
    stored = total.astype(np.float32)
    return dict(total=total, clamped=np.clip(total, 0.0, 1.0),
                rgb8=tuple(int(c) for c in to_8bit(stored[None, None])[0, 0]))


def _physical_as_terms(frame: FrameScene, s: Surface, visibility) -> dict:
    """PhysicalMaterial's per-light terms in the shape :func:`light_terms` reports:
    ambient 0, diffuse = I·(N·L)·(1−m)·(1−F)·base/π, specular = I·(N·L)·
    ((1−m)·F(0.04) + m·F(base))·D·Vis, so contribution = factor·IL·(sum) still holds."""
    out = {}
    m = float(s.metallic[0])
    for t in physical_terms(frame, s, np.array([0]), visibility):
        scale = frame.lights[t.index].intensity * t.n_dot_l[:, None]
        out[t.index] = LightTerms(
            t.index, t.L, t.H, t.n_dot_l, t.n_dot_h, t.factor, np.zeros((1, 3)),
            scale * (1.0 - m) * t.diffuse,
            scale * ((1.0 - m) * t.specular_dielectric + m * t.specular_metal), t.contribution)
    return out


def _light_reports(frame: FrameScene, s: Surface, visibility) -> tuple[LightReport, ...]:
    terms = _physical_as_terms(frame, s, visibility) if s.physical[0] else \
        {t.index: t for t in light_terms(frame, s, np.array([0]), visibility)}
    reports = []
    for index, light in enumerate(frame.lights):
        base = dict(index=index, label=light.label, kind=light.kind, color=light.color,
                    intensity=light.intensity, ambient_intensity=light.ambient)
        t = terms.get(index)
        if t is None:
            reports.append(LightReport(in_scope=False, **base))
            continue
        vis = share = None
        if visibility is not None and light.shadows:
            vis = float(visibility[0, index])
            share = 1.0 - light.shadow_intensity * (1.0 - vis)
        reports.append(LightReport(
            in_scope=True, L=np.array(t.L[0]), H=t.H[0], n_dot_l=float(t.n_dot_l[0]),
            n_dot_h=float(t.n_dot_h[0]), factor=float(t.factor[0]), ambient=t.ambient[0],
            diffuse=t.diffuse[0], specular=t.specular[0],
            total_terms=t.ambient[0] + t.diffuse[0] + t.specular[0],
            contribution=t.contribution[0], visibility=vis, lit_share=share, **base))
    return tuple(reports)


# -- text ---------------------------------------------------------------------------------


def _scalar_or_vec(v) -> str:
    v = np.asarray(v, dtype=np.float64).ravel()
    return num(v[0]) if np.all(v == v[0]) else vec(v)


def format_pixel(p: PixelProbe) -> str:
    """The probe as text, laid out like the course seed's worked example."""
    w, h = p.size
    out = [f"{p.scene or 'scene'}  pixel ({p.pixel[0]}, {p.pixel[1]}) of {w}x{h}, "
           f"t = {num(p.time)} s",
           f"ray        from {vec(p.origin)} along {vec(p.direction)}  (pixel centre, spp 1)"]
    if not p.hit:
        out += ["hit        nothing: the ray misses every shape",
                f"background = {vec(p.background)}"]
        return "\n".join(out + _final_lines(p)) + "\n"
    out += [f"hit        {' > '.join(p.path)}: {p.geometry}, triangle {p.triangle} "
            f"({p.triangle_in_shape} of this shape), barycentric u, v = "
            f"{num(p.barycentric[0])}, {num(p.barycentric[1])}",
            f"           P = {vec(p.point)}, distance {num(p.distance)} from the eye",
            f"N          = {vec(p.normal)}   (unit shading normal, facing the viewer)",
            f"v          = {vec(p.view)}   (unit, from P to the eye)"]
    if not p.lit:
        out += [f"unlit      (no Material, or UnlitMaterial): the colour is "
                f"{vec(p.diffuse_color)} as it is, no lights (X3D-NOTES 1.3)"]
    else:
        out += _physical_lines(p) if p.physical else _lit_lines(p)
    if p.fog is not None:
        out.append(f"fog        f0 = {num(p.fog)}: I = I_F × (1 − f0) + f0 × I = "
                   f"{vec(p.fogged)}   (I_F = {vec(p.fog_color)})")
    if p.alpha < 1:
        out.append(f"alpha      {num(p.alpha)}: composited front to back with what lies "
                   "behind (surfaces, background)")
    return "\n".join(out + _final_lines(p)) + "\n"


def _light_lines(p: PixelProbe, intensity_note, terms, contribution: str) -> list[str]:
    """Each light's block: header, vectors and dot products, shadow, then the model's
    ``terms(lt, shadow)`` rows and the ``contribution`` line."""
    out = [] if p.lights else ["lights     none"]
    for lt in p.lights:
        out += ["", f"light {lt.index}    {lt.label} ({lt.kind}): I_L = {vec(lt.color)}, "
                    f"I = {num(lt.intensity)}{intensity_note(lt)}"]
        if not lt.in_scope:
            out.append("  not in this shape's scope: contributes nothing")
            continue
        shadow = "" if lt.visibility is None else f" × {num(lt.lit_share)}"
        rows = [("L", vec(lt.L)), ("H = (L + v) / |L + v|", vec(lt.H)),
                ("N·L", num(lt.n_dot_l)), ("N·H", num(lt.n_dot_h)),
                ("on·att·spot", num(lt.factor))]
        if lt.visibility is not None:
            rows.append(("shadow: light let through", f"{num(lt.visibility)} → lit share "
                         f"1 − shadowIntensity × (1 − {num(lt.visibility)}) = "
                         f"{num(lt.lit_share)}"))
        rows += terms(lt, shadow)
        width = max(34, *(len(label) for label, _ in rows))
        out += [f"  {label:<{width}} = {value}" for label, value in rows]
        out.append(f"  contribution = {contribution} = {vec(lt.contribution)}")
    return out


def _lit_lines(p: PixelProbe) -> list[str]:
    exp = num(p.exponent)
    out = [f"material   O_D = {vec(p.diffuse_color)}  O_S = {vec(p.specular_color)}  "
           f"O_E = {vec(p.emissive)}  O_a = {_scalar_or_vec(p.ambient_intensity)}  "
           f"shininess = {num(p.shininess)} (exponent 128·shininess = {exp})"]

    def terms(lt, shadow):
        return [("ambient  = I_a × O_D × O_a", vec(lt.ambient)),
                (f"diffuse  = I × O_D × (N·L){shadow}", vec(lt.diffuse)),
                (f"specular = I × O_S × (N·H)^{exp}{shadow}", vec(lt.specular)),
                ("ambient + diffuse + specular", vec(lt.total_terms))]
    out += _light_lines(p, lambda lt: f", I_a = {num(lt.ambient_intensity)}", terms,
                        "on·att·spot × I_L × (ambient + diffuse + specular)")
    parts = [vec(lt.contribution) for lt in p.lights if lt.in_scope] or ["0"]
    occ = "" if p.occlusion == 1 else f"{num(p.occlusion)} × "
    sum_text = " + ".join(parts) if not occ else f"{occ}({' + '.join(parts)})"
    out += ["", f"I_rgb = O_E + {'occlusion × ' if occ else ''}Σ contributions = "
                f"{vec(p.emissive)} + {sum_text}",
            f"      = {vec(p.surface_color)}"]
    return out


def _physical_lines(p: PixelProbe) -> list[str]:
    """PhysicalMaterial: the glTF terms of :mod:`x3dtrace.shading.equation`, summed in linear light."""
    out = [f"material   PhysicalMaterial: base = {vec(p.diffuse_color)} (linear)  "
           f"metallic m = {num(p.metallic)}  roughness r = {num(p.roughness)}  "
           f"emissive = {vec(p.emissive)}"]

    def terms(lt, shadow):
        return [(f"diffuse  = I (N·L) (1−m)(1−F)·base/π{shadow}", vec(lt.diffuse)),
                (f"specular = I (N·L) ((1−m)F(0.04) + m·F(base)) D·Vis{shadow}",
                 vec(lt.specular))]
    out += _light_lines(p, lambda lt: " (ambientIntensity does not apply)", terms,
                        "on·att·spot × I_L × (diffuse + specular), linear")
    parts = [vec(lt.contribution) for lt in p.lights if lt.in_scope] or ["0"]
    out += ["", f"I_rgb = sRGB(emissive + Σ contributions) = sRGB({vec(p.emissive)} + "
                f"{' + '.join(parts)})",
            f"      = {vec(p.surface_color)}"]
    return out


def _final_lines(p: PixelProbe) -> list[str]:
    return [f"total      = {vec(p.total)}   (linear, unclamped: the image's value)",
            f"clamped    = {vec(p.clamped)}   (to [0, 1])",
            f"8 bit      = ({', '.join(str(c) for c in p.rgb8)})   (round(clamped × 255))"]


# -- fields ---------------------------------------------------------------------------------
