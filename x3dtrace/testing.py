"""Assertions for tests of scenes — a course's autograder, or x3dtrace's own tests.

>>> from x3dtrace.testing import assert_pixel, assert_field, assert_images_close
>>> assert_pixel("scenes/cube.x3d", (75, 50), (168, 168, 15), size=(151, 101))
>>> assert_field("scenes/spline.x3d", "esfera.translation", 4.0, (0, 0, 0))
>>> assert_render_matches("../scenes/cube.x3d", "refs/cube.png")    # in a test file

``scene`` arguments take a :class:`~x3dtrace.scene.Scene`, a path to an X3D
file, or X3D text (a string starting with ``<``).  Pixels are probed with
:func:`x3dtrace.diagnostics.probe.probe_pixel` — the renderer's own numbers — and a
failing pixel assertion prints the probe's term-by-term breakdown.

Every mismatch is an :class:`AssertionError` whose message is the whole report,
and every helper sets ``__tracebackhide__``, so pytest shows the test's own line
and the report, not the helper's source.  :func:`assert_render_matches` compares
with a reference image kept beside the tests; with the pytest plugin
(:mod:`x3dtrace.pytest_plugin`, installed with x3dtrace) ``pytest
--x3d-update-refs`` (re)writes those images instead (docs/testing.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from x3dtrace.diagnostics import metrics
from x3dtrace.diagnostics.compare import compare_images, load_image, write_heatmap
from x3dtrace.diagnostics.fields import probe_field
from x3dtrace.diagnostics.numbers import format_value
from x3dtrace.diagnostics.probe import probe_pixel
from x3dtrace.model.errors import X3DError
from x3dtrace.output.image import to_8bit, write_image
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
    __tracebackhide__ = True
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
    __tracebackhide__ = True
    probe = probe_field(as_scene(scene), spec, time, seed_splines)
    value = probe.value
    message = f"{spec} at t = {time:g} s is {format_value(value)}, expected {expected!r}"
    if probe.event and value is None:
        raise AssertionError(f"{spec}: no event at t = {time:g} s, expected {expected!r}")
    if isinstance(value, (bool, np.bool_, str)) or value is None:
        same = value == expected
    elif hasattr(value, "label"):                      # a node
        same = expected in (value.def_name, value.label())
    elif isinstance(value, tuple) and all(hasattr(v, "label") for v in value):
        same = list(expected) == [v.def_name or v.label() for v in value]
    elif isinstance(value, tuple):
        same = tuple(value) == tuple(expected)
    else:
        same = None                                    # numbers: compared below
    if same is not None:
        if not same:
            raise AssertionError(message)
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
    map to when the assertion fails.  Returns the figures when it passes.  Images
    of different sizes are an AssertionError too.
    """
    __tracebackhide__ = True
    a8, b8 = _as_8bit(a), _as_8bit(b)
    if a8.shape != b8.shape:
        raise AssertionError(f"image sizes differ: {_size(a8)} vs {_size(b8)}")
    errors = compare_images(a8, b8, tolerance)
    if errors.fraction_over > max_fraction:
        note = ""
        if diff is not None:
            write_heatmap(a8, b8, diff)
            note = f"; heat map: {diff}"
        raise AssertionError(pixel_report(a8, b8, errors, tolerance, max_fraction) + note)
    return errors


def pixel_report(a8: np.ndarray, b8: np.ndarray, errors: metrics.ImageErrors, tolerance: int,
                 max_fraction: float, names=("", "")) -> str:
    """One line on two (h, w, 3) uint8 images of one size: the share of pixels over
    ``tolerance``, the worst pixel (first in row order) and its two colours (each after
    its name in ``names``, if any), the mean error and the PSNR."""
    worst = np.abs(a8.astype(np.int16) - b8.astype(np.int16)).max(axis=-1)
    y, x = np.unravel_index(int(np.argmax(worst)), worst.shape)
    a_name, b_name = (f"{name} " if name else "" for name in names)
    return (f"{100 * errors.fraction_over:.3f} % of {errors.pixels} pixels differ by more "
            f"than {tolerance} levels (allowed {100 * max_fraction:g} %); max "
            f"{errors.max_abs} levels at pixel ({x}, {y}): {a_name}{tuple(a8[y, x].tolist())} "
            f"vs {b_name}{tuple(b8[y, x].tolist())}; mean {errors.mean_abs:.4g}, PSNR "
            f"{errors.psnr:.2f} dB")


def assert_render_matches(scene, reference, tolerance: int = 2, max_fraction: float = 0.0,
                          size=None, time: float = 0.0, spp: int = 1,
                          update: bool | None = None, **options) -> metrics.ImageErrors | None:
    """Render ``scene`` and assert it matches the reference image ``reference``
    (:func:`assert_images_close`'s rule: at most ``max_fraction`` of the pixels more
    than ``tolerance`` 8-bit levels off).

    scene : a Scene, a path to an X3D file, or X3D text.  reference : a PNG path.
        Relative paths (both) are relative to the folder of the running test's file
        (under pytest; otherwise of the file that calls this function).
    size : (width, height) of the render; default the reference's size.
    time, spp, options : as :meth:`Scene.render` (RenderOptions keywords: viewpoint,
        shadows, texture_mode, …).
    update : write the render as the reference instead of comparing (the file is
        left untouched when its pixels are already the render's).  Default: whether
        pytest runs with ``--x3d-update-refs``.

    A mismatch, a size mismatch and a missing reference are AssertionErrors; under
    pytest the failing render and a heat map (:func:`metrics.diff_heatmap`) are
    written to the plugin's results folder, named in the message.  Returns the
    figures when the images match, None when the reference was (re)written.
    """
    __tracebackhide__ = True
    session = _plugin_session()
    base = _test_dir(session)
    ref = _resolve(reference, base)
    if update is None:
        update = bool(session is not None and session.update_refs)
    existing = None
    if ref.is_file():
        try:
            existing = load_image(ref)
        except X3DError as exc:
            if not update:
                raise AssertionError(f"reference image {reference}: {exc}; run pytest "
                                     "--x3d-update-refs to rewrite it") from None
    if size is None:
        if existing is None:
            raise AssertionError(
                f"no reference image {reference} ({ref}) to take the size from: pass "
                "size=(width, height)" if update else
                f"no reference image {reference} ({ref}); run pytest --x3d-update-refs to "
                "write it (pass size=(width, height) the first time)")
        size = (existing.shape[1], existing.shape[0])
    width, height = (int(v) for v in size)
    ours = to_8bit(_scene_at(scene, base).render(width, height, spp=spp, time=time, **options))
    if update:
        if existing is not None and np.array_equal(existing, ours):
            status = "unchanged"
        else:
            ref.parent.mkdir(parents=True, exist_ok=True)
            write_image(ref, ours, ".png")
            status = "written"
        if session is not None:
            session.record(status, ref)
        return None
    label = _scene_label(scene)
    if existing is None:
        raise AssertionError(f"no reference image {reference} ({ref}) for {label}; run "
                             "pytest --x3d-update-refs to write it")
    if existing.shape != ours.shape:
        raise AssertionError(f"reference {reference} is {_size(existing)}, the render of "
                             f"{label} is {width}x{height}: drop size= to render at the "
                             "reference's size, or run pytest --x3d-update-refs")
    errors = compare_images(ours, existing, tolerance)
    if errors.fraction_over <= max_fraction:
        return errors
    lines = [(f"the render of {label} ({width}x{height}, spp {spp}, t = {time:g} s) does "
              f"not match {reference}:"),
             "  " + pixel_report(ours, existing, errors, tolerance, max_fraction,
                                 ("render", "reference"))]
    if session is not None:
        render_path, heat_path = session.result_paths(ref)
        write_image(render_path, ours, ".png")
        write_heatmap(ours, existing, heat_path)
        lines += [f"  render:   {render_path}", f"  heat map: {heat_path}"]
    lines.append("  if the render is right, run pytest --x3d-update-refs to make it the "
                 "reference")
    raise AssertionError("\n".join(lines))


def _plugin_session():
    """The pytest plugin's state for the innermost running pytest, or None outside pytest
    (read from sys.modules: this module never imports pytest)."""
    plugin = sys.modules.get("x3dtrace.pytest_plugin")
    return plugin.current_session() if plugin is not None else None


def _test_dir(session) -> Path:
    """The folder relative paths resolve against: the running test's file's, else the
    file of the first caller outside this module and the plugin."""
    if session is not None and session.test_path is not None:
        return session.test_path.parent
    frame = sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__") in (__name__,
                                                                   "x3dtrace.pytest_plugin"):
        frame = frame.f_back
    if frame is None or frame.f_code.co_filename.startswith("<"):
        return Path.cwd()
    return Path(frame.f_code.co_filename).resolve().parent


def _resolve(path, base: Path) -> Path:
    path = Path(path)
    return path if path.is_absolute() else base / path


def _scene_at(scene, base: Path) -> Scene:
    """:func:`as_scene` with a relative path taken from ``base`` (X3D text: its URLs too)."""
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, str) and scene.lstrip().startswith("<"):
        return loads(scene, base_dir=base)
    return load(_resolve(scene, base))


def _scene_label(scene) -> str:
    if isinstance(scene, Scene):
        return Path(scene.path).name
    if isinstance(scene, str) and scene.lstrip().startswith("<"):
        return "the X3D text"
    return str(scene)


def _size(image: np.ndarray) -> str:
    return f"{image.shape[1]}x{image.shape[0]}"


def _as_8bit(image) -> np.ndarray:
    if isinstance(image, (str, Path)):
        return load_image(image)
    arr = np.asarray(image)
    if arr.dtype == np.uint8:
        return arr[..., :3]
    return to_8bit(arr[..., :3])

