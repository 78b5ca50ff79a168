"""Assertions for tests of scenes — a course's autograder, or x3dtrace's own tests.

>>> from x3dtrace.testing import assert_pixel, assert_field, assert_images_close
>>> assert_pixel("scenes/cube.x3d", (75, 50), (168, 168, 15), size=(151, 101))
>>> assert_field("scenes/spline.x3d", "esfera.translation", 4.0, (0, 0, 0))

``scene`` arguments take a :class:`~x3dtrace.scene.Scene`, a path to an X3D
file, or X3D text (a string starting with ``<``).  Pixels are probed with
:func:`x3dtrace.diagnostics.probe.probe_pixel` — the renderer's own numbers — and a
failing pixel assertion prints the probe's term-by-term breakdown.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from x3dtrace.diagnostics import metrics
from x3dtrace.diagnostics.compare import compare_images, load_image, write_heatmap
from x3dtrace.diagnostics.fields import probe_field
from x3dtrace.diagnostics.numbers import format_value
from x3dtrace.diagnostics.probe import probe_pixel
from x3dtrace.output.image import to_8bit
from x3dtrace.scene import Scene, load, loads

#: Default tolerances: 8-bit values must be exact; linear values agree to 1e-6
#: (the image is float32, whose spacing near 1 is 6e-8); fields to 1e-9.
ATOL_8BIT = 0
ATOL_LINEAR = 1e-6
ATOL_FIELD = 1e-9


def as_scene(scene) -> Scene:
    """A Scene from a Scene, a path (str or Path) or X3D text (starting with ``<``)."""
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, str) and scene.lstrip().startswith("<"):
        return loads(scene)
    return load(Path(scene))


def assert_pixel(scene, xy, expected, atol: float | None = None, size=(640, 480),
                 time: float = 0.0, **options) -> None:
    """Assert the colour of pixel ``xy = (x, y)`` ((0, 0) top-left) of a render at spp 1.

    expected : three numbers.  Integers (Python ints, or an integer numpy dtype)
    are 8-bit values, compared with the PNG's round(clamp(I)·255), default
    ``atol`` 0 levels; otherwise linear values, compared with the unclamped
    rendered value, default ``atol`` 1e-6.  Write linear white as
    ``(1.0, 1.0, 1.0)``: ``(1, 1, 1)`` means 8-bit (1, 1, 1).
    options : RenderOptions keywords (viewpoint, straighten_horizon, …).
    """
    expected_arr = np.asarray(expected)
    if expected_arr.shape != (3,):
        raise ValueError("expected must be three numbers (R, G, B), got shape "
                         f"{expected_arr.shape}")
    eight_bit = expected_arr.dtype.kind in "iu"
    x, y = xy
    width, height = size
    probe = probe_pixel(as_scene(scene), int(x), int(y), width, height, time, **options)
    if eight_bit:
        actual = np.array(probe.rgb8, np.int64)
        tol = ATOL_8BIT if atol is None else atol
        what = "8-bit"
    else:
        actual = np.asarray(probe.total, np.float32).astype(np.float64)
        tol = ATOL_LINEAR if atol is None else atol
        what = "linear"
    message = (f"pixel ({x}, {y}) of {width}x{height} at t = {time:g} s: {what} value "
               f"{tuple(actual.tolist())}, expected {tuple(expected_arr.tolist())} "
               f"(atol {tol:g}).  The probe:\n{probe.text()}")
    assert_allclose(actual, expected_arr.astype(np.float64), rtol=0, atol=tol, err_msg=message)


def assert_field(scene, spec: str, time: float, expected, atol: float = ATOL_FIELD,
                 seed_splines: bool = False) -> None:
    """Assert field ``DEF.field`` after the event cascade at ``time``.

    Numbers and vectors are compared with ``atol`` (rtol 0); booleans, strings
    and nodes (by DEF name or label) exactly.
    """
    probe = probe_field(as_scene(scene), spec, time, seed_splines)
    value = probe.value
    message = f"{spec} at t = {time:g} s is {format_value(value)}, expected {expected!r}"
    if probe.event and value is None:
        raise AssertionError(f"{spec}: no event at t = {time:g} s, expected {expected!r}")
    if isinstance(value, (bool, np.bool_, str)) or value is None:
        assert value == expected, message
        return
    if hasattr(value, "label"):                        # a node
        assert expected in (value.def_name, value.label()), message
        return
    if isinstance(value, tuple):
        if all(hasattr(v, "label") for v in value):
            names = [v.def_name or v.label() for v in value]
            assert list(expected) == names, message
            return
        assert tuple(value) == tuple(expected), message
        return
    actual = np.asarray(value, dtype=np.float64)
    desired = np.asarray(expected, dtype=np.float64)
    assert_allclose(actual, desired.reshape(actual.shape) if desired.size == actual.size
                    else desired, rtol=0, atol=atol, err_msg=message)


def assert_images_close(a, b, tolerance: int = 2, max_fraction: float = 0.0,
                        diff=None) -> metrics.ImageErrors:
    """Assert that at most ``max_fraction`` of the pixels differ by more than
    ``tolerance`` 8-bit levels (worst channel).

    a, b : image paths, (h, w, 3) uint8 arrays, or float arrays of linear values
    (quantised as PNGs are: round(clamp·255)).  diff : a path to write a heat
    map to when the assertion fails.  Returns the figures when it passes.
    """
    a8, b8 = _as_8bit(a), _as_8bit(b)
    errors = compare_images(a8, b8, tolerance)
    if errors.fraction_over > max_fraction:
        worst = np.abs(a8.astype(np.int16) - b8.astype(np.int16)).max(axis=-1)
        y, x = np.unravel_index(int(np.argmax(worst)), worst.shape)
        note = ""
        if diff is not None:
            write_heatmap(a8, b8, diff)
            note = f"; heat map: {diff}"
        raise AssertionError(
            f"{100 * errors.fraction_over:.3f} % of {errors.pixels} pixels differ by more than "
            f"{tolerance} levels (allowed {100 * max_fraction:g} %); max {errors.max_abs} "
            f"levels at pixel ({x}, {y}): {tuple(a8[y, x].tolist())} vs "
            f"{tuple(b8[y, x].tolist())}; mean {errors.mean_abs:.4g}, PSNR "
            f"{errors.psnr:.2f} dB{note}")
    return errors


def _as_8bit(image) -> np.ndarray:
    if isinstance(image, (str, Path)):
        return load_image(image)
    arr = np.asarray(image)
    if arr.dtype == np.uint8:
        return arr[..., :3]
    return to_8bit(arr[..., :3])
