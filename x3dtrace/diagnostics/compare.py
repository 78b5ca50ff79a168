"""Compare a render of a scene with a reference image of the same view.

Pixels are split by what x3dtrace's ray hit: meshes and Box faces (where two
correct renderers agree to a level or two), Sphere/Cone/Cylinder (whose
tessellations differ between renderers, reported apart), and only pixels that
both images cover count (the reference's coverage is read as "differs from
the background").

Comparing two image files needs numpy and pillow only: the renderer is imported
by :func:`compare_scene`.

Image files are untrusted input: each is sized from its header before it is decoded
(:func:`load_image`, :func:`check_input`: at most :func:`max_input_pixels`), and the
comparison's planes are charged to the
render's memory budget (:data:`COMPARE_BYTES_PER_PIXEL`, ``max_memory_bytes``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import UnidentifiedImageError

from x3dtrace.diagnostics import metrics
from x3dtrace.model import memory
from x3dtrace.model.errors import FileLoc, X3DError
from x3dtrace.options import MAX_PIXELS
from x3dtrace.output.image import encode, load_png, to_8bit, write_image
from x3dtrace.textures.image import ImageHeader, check_image_size

if TYPE_CHECKING:
    from x3dtrace.scene import Scene


@dataclasses.dataclass(frozen=True)
class SceneComparison:
    flat: metrics.ImageErrors       # meshes and Box faces covered by both
    curved: metrics.ImageErrors     # Sphere, Cone, Cylinder covered by both
    whole: metrics.ImageErrors      # every pixel
    coverage_mismatch: float        # fraction of pixels covered by exactly one image
    #: (h, w, 3) uint8: the render the figures come from (for a heat map), or None
    rendered: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)


#: Bytes per pixel of a comparison besides the render: the two 8-bit images, the
#: background's rays and colours, the masks, the differences, a heat map (measured 125
#: comparing a 1024×768 scene with its render, up to 79 comparing two images and writing
#: a side-by-side), charged to the memory budget before the images are decoded.
COMPARE_BYTES_PER_PIXEL = 160


def charge_comparison(header: ImageHeader) -> None:
    """Charge the active memory budget with the planes of comparing images of
    ``header``'s size (an X3DError naming the size when over)."""
    memory.charge("planes", header.width * header.height * COMPARE_BYTES_PER_PIXEL,
                  f"comparing {header.width}x{header.height} images")


def compare_scene(scene: Scene, reference_path, time: float = 0.0, tolerance: int = 2,
                  spp: int = 1, **options) -> SceneComparison:
    """Render ``scene`` at the reference's size (``spp`` and ``options``: RenderOptions
    keywords) and split the errors as the module docstring says.  The reference is
    sized from its header (:func:`check_input`) and the comparison's planes charged to
    the memory budget with the render's (``options["max_memory_bytes"]``) before
    anything is decoded or rendered."""
    from x3dtrace.render import RenderOptions

    header = check_input(reference_path, "reference image")
    limit = options.get("max_memory_bytes", RenderOptions.max_memory_bytes)
    with memory.budget(limit):
        charge_comparison(header)
        return _compare_scene(scene, load_image(reference_path, "reference image"), time,
                              tolerance, spp, **options)


def _compare_scene(scene: Scene, ref: np.ndarray, time, tolerance, spp, **options):
    from x3dtrace.geometry.tessellate import CURVED
    from x3dtrace.render import background_image

    h, w = ref.shape[:2]
    result = scene.render_result(w, h, spp=spp, time=time, **options)
    ours = to_8bit(result.color)
    background = to_8bit(background_image(result.frame, w, h))
    ref_covered = metrics.covered(ref, background)
    our_covered = result.tri >= 0
    both = ref_covered & our_covered
    shape_of = np.full(h * w, -1, np.int64)
    hit = result.tri.ravel() >= 0
    shape_of[hit] = result.frame.mesh.tri_shape[result.tri.ravel()[hit]]
    curved_shape = np.array([inst.geometry.type_name in CURVED for inst in result.frame.shapes]
                            + [False], bool)
    is_curved = curved_shape[shape_of].reshape(h, w) & our_covered
    return SceneComparison(
        metrics.image_errors(ours, ref, both & ~is_curved, tolerance),
        metrics.image_errors(ours, ref, both & is_curved, tolerance),
        metrics.image_errors(ours, ref, None, tolerance),
        float(np.mean(ref_covered ^ our_covered)), ours)


# -- image files ----------------------------------------------------------------------------


def max_input_pixels() -> int:
    """The most pixels an input image may have: :data:`~x3dtrace.options.MAX_PIXELS`, the
    largest image x3dtrace renders, or fewer where pillow decodes fewer (twice its
    ``Image.MAX_IMAGE_PIXELS``, 178,956,970 by default: its decompression-bomb error)."""
    from PIL import Image

    bomb = Image.MAX_IMAGE_PIXELS
    return MAX_PIXELS if not bomb else min(MAX_PIXELS, 2 * int(bomb))


def check_input(path, what: str = "image") -> ImageHeader:
    """The size an input image declares, from its header alone
    (:func:`x3dtrace.textures.image.check_image_size`), or an X3DError naming the file:
    missing, unreadable, or over :func:`max_input_pixels` (a PNG whose header claims
    gigapixels is refused before a byte of it is decoded)."""
    path = Path(path)
    if not path.is_file():
        raise X3DError("no such image file", FileLoc(str(path)))
    return check_image_size(path, max_input_pixels(), f"the {what}", max_side=None)


def load_image(path, what: str = "image") -> np.ndarray:
    """(h, w, 3) uint8 of an image file, its size checked from its header first
    (:func:`check_input`); a missing, unreadable or oversized file is an X3DError."""
    import warnings

    from PIL import Image

    path = Path(path)
    check_input(path, what)
    try:
        with warnings.catch_warnings():
            # Sized by check_input already (pillow's warning is an exception under pytest).
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            return load_png(path)
    except (UnidentifiedImageError, OSError) as exc:
        raise X3DError(f"cannot read the {what} ({exc.__class__.__name__}: {exc})",
                       FileLoc(str(path))) from None


def compare_images(a: np.ndarray, b: np.ndarray, tolerance: int = 2,
                   names=("A", "B")) -> metrics.ImageErrors:
    """:func:`metrics.image_errors` over every pixel of two (h, w, 3) uint8 images;
    different sizes are an X3DError naming both sizes."""
    if a.shape != b.shape:
        raise X3DError(f"image sizes differ: {names[0]} is {a.shape[1]}x{a.shape[0]}, "
                       f"{names[1]} is {b.shape[1]}x{b.shape[0]}")
    return metrics.image_errors(a, b, None, tolerance)


def compare_png_files(a_path, b_path, tolerance: int = 2) -> metrics.ImageErrors:
    """Compare two image files pixel by pixel (8-bit levels, every pixel); both are sized
    from their headers (:func:`check_input`) before either is decoded."""
    check_input(a_path)
    check_input(b_path)
    return compare_images(load_image(a_path), load_image(b_path), tolerance,
                          names=(str(a_path), str(b_path)))


def write_heatmap(a: np.ndarray, b: np.ndarray, path, scale: float = 8.0) -> None:
    """Write :func:`metrics.diff_heatmap` of two (h, w, 3) uint8 images as a PNG
    (atomically: a temporary name, then renamed)."""
    write_image(path, metrics.diff_heatmap(a, b, scale), ".png")


#: Pixels of neutral grey between the panels of :func:`side_by_side`.
GAP = 4


def side_by_side(a: np.ndarray, b: np.ndarray, scale: float = 8.0) -> np.ndarray:
    """(h, 3w + 2·GAP, 3) uint8: A, B and :func:`metrics.diff_heatmap` of the two, left to
    right, with :data:`GAP` columns of grey (128) between them.  a, b : (h, w, 3) uint8 of
    the same size."""
    h, w = a.shape[:2]
    out = np.full((h, 3 * w + 2 * GAP, 3), 128, np.uint8)
    for k, panel in enumerate((a, b, metrics.diff_heatmap(a, b, scale))):
        out[:, k * (w + GAP):k * (w + GAP) + w] = panel[..., :3]
    return out


def check_image_name(path) -> None:
    """An X3DError naming ``path`` now, before any work, when its suffix names no image
    format."""
    try:
        encode(np.zeros((1, 1, 3), np.uint8), path)
    except X3DError as exc:
        raise X3DError(f"{path}: {exc}") from None


def write_side_by_side(a: np.ndarray, b: np.ndarray, path, scale: float = 8.0) -> None:
    """Write :func:`side_by_side` atomically, in the format ``path``'s suffix names."""
    write_image(path, side_by_side(a, b, scale))
