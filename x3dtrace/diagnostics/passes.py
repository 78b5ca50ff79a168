"""Render passes: what each pixel's centre ray hit, as exact arrays and as images.

kind : array (h = height, w = width); value where there is nothing

* ``color`` : (h, w, 3) float32 linear, unclamped, the render itself (honours
  spp); the background
* ``normal`` : (h, w, 3) float64 (N + 1)/2 of the unit shading normal (facing
  the viewer); 0
* ``depth`` : (h, w) float64 distance from the eye along the ray, |P − eye|
  (perspective) or from the viewpoint's plane (orthographic); inf
* ``position`` : (h, w, 3) float64 world hit point; 0, mask False
* ``id`` : (h, w) int32 index of the shape instance in ``FrameScene.shapes``
  (file order; a USEd shape has one per occurrence); −1
* ``uv`` : (h, w, 2) float64 texture coordinates (s, t), interpolated as the
  renderer does (a mesh without TextureCoordinate has the standard's default
  mapping); 0, mask False (a miss, or a mesh without coordinates)

Every pass but ``color`` samples the pixel centre only (spp 1, whatever the
render's spp): an average of normals, depths or ids is not a normal, depth
or id.  The rays, hits and normals are the renderer's own
(:func:`x3dtrace.diagnostics.probe.cast_rows`: ``Camera.primary_rows``, ``integrator.trace``,
the kernel's shading normals).  A pass shows the first visible surface, even a
translucent one (the colour pass composites what lies behind it).

On disk (:func:`save_pass`): ``FILE.png`` is a picture of the pass and
``FILE.npy`` the exact array above; ``position`` and ``uv`` also write
``FILE.mask.npy``, (h, w) bool, True where the pass has a value (their 0 is
a valid value).  Pictures: normal = the values (the classic normal-map
colours; black background); depth = grey, white at the nearest hit down to
10 % at the farthest, black background; position = each axis scaled to the
hits' bounding box; id = one colour per shape, black background; uv =
(s, t, 0) clipped to [0, 1]; position and uv are RGBA, transparent where the
mask is False (black where the format has no alpha: JPEG).

The picture's suffix says its format, as for a still (.png 8 or 16 bits, .jpg,
.webp, .tif 8 or 16 bits: the picture above quantised; checked before anything is
written).  ``FILE.exr`` holds the values themselves instead, float32 (half at 16
bits), one channel per component (:data:`EXR_CHANNELS`): color and normal R, G, B;
depth Z (inf where nothing is hit); position R, G, B = x, y, z and uv R, G = s, t,
each with A = the mask (1 where the pass has a value); id a channel ``id`` (float32
whatever the depth: exact below 2^24, −1 where nothing is hit).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from x3dtrace.diagnostics.probe import FrameSetup, cast_rows, eye_distance, hit_normals, prepare
from x3dtrace.frame.types import FrameScene
from x3dtrace.model.errors import X3DError
from x3dtrace.output.image import (
    atomic_write,
    output_spec,
    to_8bit,
    to_16bit,
    write_channels,
    write_image,
)
from x3dtrace.render import run_tiles, tile_bounds

KINDS = ("color", "normal", "depth", "position", "id", "uv")
#: Passes whose values cannot mark "no value" themselves: they get a mask file.
MASKED = ("position", "uv")
#: The EXR channels of each pass, in the order of its components (then A = the mask).
EXR_CHANNELS = {"color": ("R", "G", "B"), "normal": ("R", "G", "B"), "depth": ("Z",),
                "position": ("R", "G", "B"), "id": ("id",), "uv": ("R", "G")}


@dataclasses.dataclass(frozen=True)
class Passes:
    """All passes of one frame.  Arrays as in the module table; masks (h, w) bool.

    hit : the centre ray hit a surface; uv_valid : hit, on a mesh with texture
    coordinates; color : None unless asked for; frame : the flattened frame.
    """

    hit: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    position: np.ndarray
    id: np.ndarray
    uv: np.ndarray
    uv_valid: np.ndarray
    frame: FrameScene
    color: np.ndarray | None = None

    def values(self, kind: str) -> np.ndarray:
        check_kind(kind)
        value = getattr(self, kind)
        if value is None:
            raise X3DError("the color pass was not rendered (render_passes(..., color=True))")
        return value

    def mask(self, kind: str) -> np.ndarray:
        """(h, w) bool: where pass ``kind`` has a value (``color``: everywhere)."""
        check_kind(kind)
        if kind == "color":
            return np.ones(self.hit.shape, bool)
        return self.uv_valid if kind == "uv" else self.hit


def check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise X3DError(f"unknown pass {kind!r} (passes: {', '.join(KINDS)})")


def render_pass(scene, width: int, height: int, kind: str, time: float = 0.0,
                **options) -> np.ndarray:
    """One pass of ``scene`` at ``time`` as its exact array (module table).

    options : RenderOptions keywords; ``spp`` matters to ``color`` only.
    """
    check_kind(kind)
    if kind == "color":
        return scene.render_result(width, height, time=time, **options).color
    return render_passes(scene, width, height, time, **options).values(kind)


def render_passes(scene, width: int, height: int, time: float = 0.0, color: bool = False,
                  **options) -> Passes:
    """Every geometric pass of one frame in one cast (and the render if ``color``)."""
    setup = prepare(scene, width, height, time, **options)
    mesh = setup.frame.mesh
    n = width * height
    hit = np.zeros(n, bool)
    normal = np.zeros((n, 3))
    depth = np.full(n, np.inf)
    position = np.zeros((n, 3))
    ids = np.full(n, -1, np.int32)
    uv = np.zeros((n, 2))
    uv_valid = np.zeros(n, bool)
    has_uv = shapes_with_texcoords(setup)

    def tile(row0: int, row1: int) -> None:
        rows = cast_rows(setup, row0, row1)
        h = rows.hits
        if len(h.ray) == 0:
            return
        idx = row0 * width + h.ray
        shape = mesh.tri_shape[h.tri]
        hit[idx] = True
        normal[idx] = (hit_normals(setup, rows) + 1.0) / 2.0
        depth[idx] = eye_distance(setup, h.points)
        position[idx] = h.points
        ids[idx] = shape
        if mesh.texcoords is not None:
            # Barycentric blend of the corner coordinates, as materials.surface blends colours.
            w = np.stack([1.0 - h.u - h.v, h.u, h.v], axis=1)
            st = np.einsum("mk,mki->mi", w, mesh.texcoords[h.tri])
            ok = has_uv[shape]
            uv[idx[ok]] = st[ok]
            uv_valid[idx[ok]] = True

    run_tiles(tile, tile_bounds(width, height, 1, setup.options.tile_rays), setup.options.threads)
    image = None
    if color:
        image = scene.render_result(width, height, time=time, **options).color
    shape2, shape3 = (height, width), (height, width, 3)
    return Passes(hit.reshape(shape2), normal.reshape(shape3), depth.reshape(shape2),
                  position.reshape(shape3), ids.reshape(shape2), uv.reshape(height, width, 2),
                  uv_valid.reshape(shape2), setup.frame, image)


def shapes_with_texcoords(setup: FrameSetup) -> np.ndarray:
    """(n_shapes,) bool: the shape's mesh has texture coordinates.

    ``WorldMesh.texcoords`` holds zeros for meshes without them, so ask the
    tessellation cache the frame was built with (a lookup, not a rebuild).
    """
    return np.array([setup.cache.get(inst.geometry, setup.values, inst.segments).texcoords
                     is not None for inst in setup.frame.shapes], bool)


# -- pictures and files -------------------------------------------------------------------


def _default_mask(kind: str, values: np.ndarray) -> np.ndarray:
    return (np.isfinite(values) if kind == "depth" else values >= 0 if kind == "id"
            else np.ones(values.shape[:2], bool))


def visualise(kind: str, values: np.ndarray, mask: np.ndarray | None = None,
              bit_depth: int = 8) -> np.ndarray:
    """(h, w, 3) or (h, w, 4) uint8 picture of a pass's ``values`` (module docstring);
    uint16 with ``bit_depth`` 16 (the same picture, :func:`~x3dtrace.output.image.to_16bit`).

    mask : (h, w) bool where the pass has a value (default: depth finite, id ≥ 0,
    else everywhere).
    """
    return (to_16bit if bit_depth == 16 else to_8bit)(picture(kind, values, mask))


def picture(kind: str, values: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """The picture of :func:`visualise` before quantisation: (h, w, 3|4) float, [0, 1]
    but for color and normal (clamped when quantised)."""
    check_kind(kind)
    if mask is None:
        mask = _default_mask(kind, values)
    if kind in ("color", "normal"):
        return values
    if kind == "depth":
        grey = np.zeros(values.shape)
        if mask.any():
            d = values[mask]
            lo, hi = float(d.min()), float(d.max())
            grey[mask] = 1.0 - 0.9 * (d - lo) / (hi - lo) if hi > lo else 1.0
        return np.repeat(grey[..., None], 3, axis=-1)
    if kind == "id":
        return id_colors(values)
    if kind == "position":
        rgb = np.zeros(values.shape)
        if mask.any():
            p = values[mask]
            lo, hi = p.min(axis=0), p.max(axis=0)
            span = hi - lo
            rgb[mask] = np.where(span > 0, (p - lo) / np.where(span > 0, span, 1.0), 0.5)
    else:                                                   # uv
        rgb = np.concatenate([values, np.zeros(values.shape[:2] + (1,))], axis=-1)
    return np.concatenate([rgb, mask[..., None].astype(np.float64)], axis=-1)


def id_colors(ids: np.ndarray) -> np.ndarray:
    """(…, 3) float64 colour per shape index: golden-ratio hues, black for −1."""
    hue = np.mod(ids * 0.6180339887498949 + 0.1, 1.0)
    s, v = 0.7, 0.95
    sector = np.floor(hue * 6.0)
    f = hue * 6.0 - sector
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    sector = sector.astype(np.int64) % 6
    r = np.choose(sector, [v, q, p, p, t, v])
    g = np.choose(sector, [t, v, v, q, p, p])
    b = np.choose(sector, [p, p, t, v, v, q])
    rgb = np.stack(np.broadcast_arrays(r, g, b), axis=-1)
    return np.where((ids >= 0)[..., None], rgb, 0.0)


def pass_paths(png_path, kind: str) -> list[Path]:
    """[FILE.png, FILE.npy] (+ FILE.mask.npy for position and uv) for ``-o FILE.png``
    (or FILE.exr, FILE.tif, …)."""
    png = Path(png_path)
    paths = [png, png.with_suffix(".npy")]
    if kind in MASKED:
        paths.append(png.with_suffix(".mask.npy"))
    return paths


def save_pass(passes: Passes, kind: str, png_path, **output) -> list[Path]:
    """Write pass ``kind`` of ``passes``: picture, exact values, mask (position, uv);
    output : :func:`save_arrays`'s bit_depth, quality, metadata."""
    return save_arrays(kind, passes.values(kind), passes.mask(kind), png_path, **output)


def check_pass_output(path, kind: str, bit_depth: int | None = None,
                      quality: int | None = None):
    """The :class:`~x3dtrace.output.image.OutputSpec` of pass ``kind``'s picture at
    ``path``; X3DError naming the path for a suffix, bit depth or quality that does not
    fit (before any work)."""
    check_kind(kind)
    return output_spec(path, bit_depth, quality)


def exr_channels(kind: str, values: np.ndarray, mask: np.ndarray | None,
                 bit_depth: int = 32) -> dict:
    """{EXR channel name: (h, w) array} of a pass (module docstring; :data:`EXR_CHANNELS`)."""
    dtype = np.float32 if bit_depth == 32 or kind == "id" else np.float16
    values = np.asarray(values)
    parts = values[..., None] if values.ndim == 2 else values
    channels = {name: parts[..., i].astype(dtype) for i, name in enumerate(EXR_CHANNELS[kind])}
    if kind in MASKED:
        channels["A"] = (np.ones(values.shape[:2], bool) if mask is None else mask).astype(dtype)
    return channels


def save_arrays(kind: str, values: np.ndarray, mask: np.ndarray | None, png_path, *,
                bit_depth: int | None = None, quality: int | None = None,
                metadata: dict | None = None) -> list[Path]:
    """Write the picture FILE.png (:func:`visualise`; or the format of the suffix, EXR
    holding the values: module docstring), FILE.npy (``values`` as they are) and, for
    position and uv, FILE.mask.npy; return the paths.  The picture's format is checked
    before anything is written, and each file is written whole under a temporary name,
    then renamed.

    bit_depth, quality : as :func:`x3dtrace.save`; metadata : a dict stored in the
    picture (:func:`x3dtrace.output.image.read_metadata`).
    """
    spec = check_pass_output(png_path, kind, bit_depth, quality)
    paths = pass_paths(png_path, kind)
    if spec.format.floats:
        channels = exr_channels(kind, values, mask, spec.bit_depth)
        atomic_write(paths[0], lambda tmp: _write_exr(tmp, channels, metadata))
    else:
        image = visualise(kind, values, mask, spec.bit_depth)
        if image.shape[-1] == 4 and not spec.format.alpha:
            image = image[..., :3]                      # black where there is no value
        write_image(paths[0], image, spec.suffix, metadata=metadata, quality=spec.quality)
    _save_npy(paths[1], values)
    if kind in MASKED:
        _save_npy(paths[2], mask if mask is not None else np.ones(values.shape[:2], bool))
    return paths


def _write_exr(tmp, channels: dict, metadata: dict | None) -> None:
    with open(tmp, "wb") as fh:
        write_channels(fh, channels, metadata)


def _save_npy(path: Path, array: np.ndarray) -> None:
    def write(tmp):
        with open(tmp, "wb") as fh:          # a file object: np.save would append ".npy"
            np.save(fh, np.ascontiguousarray(array))
    atomic_write(path, write)
