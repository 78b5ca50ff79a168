"""Many stills in one process: ``x3dtrace render A.x3d B.x3d … -o 'out/{stem}.png'``.

>>> results = x3dtrace.render_many(["a.x3d", "b/c.x3d"], "out/{stem}.png", 320, 240, spp=4)
>>> [(r.scene, r.output, r.error) for r in results]
[(PosixPath('a.x3d'), PosixPath('out/a.png'), None), (PosixPath('b/c.x3d'), None, 'b/c.x3d: …')]

Every scene is loaded and rendered in this process, one after the other, so the
compiled kernels and the imports are paid once.  A scene that fails (a missing
file, malformed X3D, anything that raises :class:`~x3dtrace.model.errors.X3DError`
or an ``OSError`` while writing) becomes a :class:`StillResult` with a one-line
``error`` naming the scene file, and the others still render.

Output names (:func:`output_paths`) are decided, and checked, before anything
renders: ``output`` is one file name for one scene, or a pattern with ``{stem}``
(the scene's file name without its suffix), ``{name}`` (with it) or ``{index}``
(its position, from 0; format specs work: ``{index:03d}``); without ``output`` each
scene is written as its own file name with ``.png`` in the current folder.  Two
scenes that would write the same file (``a/cube.x3d`` and ``b/cube.x3d`` with
``{stem}``) are an error before any render, never a silent overwrite: put
``{index}`` in the pattern to tell them apart.  Each name's suffix says its format
(.png, .jpg, .webp, .tif, .exr: :data:`x3dtrace.output.image.FORMATS`), checked with
the bit depth, quality and alpha before any render too; every file carries the
metadata of its render (:mod:`x3dtrace.output.metadata`).
"""

from __future__ import annotations

import dataclasses
import os
import string
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from x3dtrace.model.errors import X3DError

#: The placeholders of an output pattern.
PLACEHOLDERS = ("stem", "name", "index")


@dataclasses.dataclass(frozen=True)
class StillResult:
    """What became of one scene.

    scene : the scene file as given; output : the image written (None on error);
    files : every file written (a render pass writes a PNG and a .npy);
    error : None, or a one-line message naming the scene file;
    triangles : of the rendered frame; seconds : the render's wall time (not loading
    or writing).
    """

    scene: Path
    output: Path | None
    error: str | None = None
    files: tuple[Path, ...] = ()
    triangles: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


def _pattern_fields(pattern: str) -> list[str]:
    """The replacement fields of ``pattern``; an X3DError for a malformed one or a field
    other than :data:`PLACEHOLDERS`."""
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(pattern) if f is not None]
    except ValueError as exc:
        raise X3DError(f"output pattern {pattern!r}: {exc} (write {{{{ and }}}} for a "
                       "literal brace)") from None
    for f in fields:
        if f not in PLACEHOLDERS:
            raise X3DError(f"output pattern {pattern!r}: unknown placeholder {{{f}}} (use "
                           + ", ".join("{" + p + "}" for p in PLACEHOLDERS) + ")")
    return fields


def output_paths(scenes: Sequence, output=None, default: str = "{stem}.png") -> list[Path]:
    """The file each scene is written to, in order: ``output`` expanded per scene (the
    module docstring), or ``default`` (a pattern, in the current folder) without one.

    Raises X3DError before anything is rendered when the pattern is malformed, when
    several scenes share an ``output`` without a placeholder, or when two scenes
    would write the same file or one would write over a scene."""
    scenes = [Path(s) for s in scenes]
    pattern = default if output is None else str(output)
    fields = _pattern_fields(pattern)
    if output is not None and not fields:
        if len(scenes) > 1:
            raise X3DError(f"-o {pattern} names one file for {len(scenes)} scenes: put "
                           "{stem}, {name} or {index} in it, or leave -o out (each scene "
                           "then gets its own name with .png)")
        outs = [Path(pattern)]                # one scene: the name as given, as always
    else:
        try:
            outs = [Path(pattern.format(stem=s.stem, name=s.name, index=i))
                    for i, s in enumerate(scenes)]
        except (ValueError, TypeError) as exc:     # a format spec that does not fit
            raise X3DError(f"output pattern {pattern!r}: {exc}") from None
    inputs = {os.path.abspath(s): s for s in scenes}
    seen: dict[str, Path] = {}
    for scene, out in zip(scenes, outs):
        key = os.path.abspath(out)
        if key in inputs:
            raise X3DError(f"{scene}: its image would be written over the scene "
                           f"{inputs[key]}; end the output name with .png")
        if key in seen:
            raise X3DError(f"{seen[key]} and {scene} would both be written to {out}: put "
                           "{index} in -o (e.g. -o 'out/{stem}_{index}.png') to tell them "
                           "apart")
        seen[key] = scene
    return outs


def scene_error(scene: Path, exc: BaseException) -> str:
    """One line naming the scene file: the error's message, prefixed with ``scene``
    unless the message already starts with it (given or resolved)."""
    if isinstance(exc, X3DError):
        message = str(exc)
    elif isinstance(exc, OSError):
        message = f"{exc.filename or ''}: {exc.strerror or exc}"
    else:
        message = f"{type(exc).__name__}: {exc}"
    message = " ".join(message.split())                # one line, whatever the message
    names = {str(scene), os.path.abspath(scene), str(Path(scene).resolve())}
    return message if message.startswith(tuple(n + ":" for n in names)) else \
        f"{scene}: {message}"


def each_scene(scenes: Iterable, outputs: Sequence[Path],
               work: Callable[[Path, Path], StillResult],
               on_result: Callable[[StillResult], None] | None = None) -> list[StillResult]:
    """``work(scene, output)`` for each scene in turn; an X3DError or OSError it raises
    becomes that scene's :class:`StillResult` with :func:`scene_error` as ``error``, and
    the next scene goes on.  ``on_result`` sees each result as soon as it is known (the
    CLI prints there).  Anything else (KeyboardInterrupt, a bug) propagates."""
    results = []
    for scene, out in zip((Path(s) for s in scenes), outputs, strict=True):
        try:
            result = work(scene, out)
        except (X3DError, OSError) as exc:
            result = StillResult(scene, None, scene_error(scene, exc))
        results.append(result)
        if on_result is not None:
            on_result(result)
    return results


def render_many(scenes: Iterable, output=None, width: int = 640, height: int = 480, *,
                spp: int = 1, time: float = 0.0, alpha: bool = False, allow_outside=(),
                bit_depth: int | None = None, quality: int | None = None,
                on_result: Callable[[StillResult], None] | None = None,
                **options) -> list[StillResult]:
    """Load, render and save each scene in the format of its output's suffix: one
    :class:`StillResult` per scene, in order (failures included: see the module
    docstring).

    scenes : X3D files; output : None, one file (one scene) or a pattern with
    ``{stem}``/``{name}``/``{index}`` (:func:`output_paths`); width, height, spp, time :
    as :meth:`x3dtrace.Scene.render`; alpha : write RGBA, transparent where no surface
    is hit; bit_depth, quality : as :func:`x3dtrace.save`; allow_outside : as
    :func:`x3dtrace.load`; options : RenderOptions keywords (viewpoint, threads,
    shadows, …).

    Raises X3DError, before anything renders, for bad output names
    (:func:`output_paths`) or formats (:func:`x3dtrace.output.image.output_spec`), a bad
    size or spp, or a bad option.
    """
    from x3dtrace.output.image import check_output_path, output_spec, write_still
    from x3dtrace.output.metadata import render_metadata
    from x3dtrace.render import RenderOptions, check_size
    from x3dtrace.scene import load

    scenes = [Path(s) for s in scenes]
    outputs = output_paths(scenes, output)
    specs = {out: output_spec(out, bit_depth, quality, alpha) for out in outputs}
    check_size(width, height, spp)
    RenderOptions(spp=spp, **options)                  # bad choices fail once, here

    def work(scene: Path, out: Path) -> StillResult:
        loaded = load(scene, allow_outside=allow_outside)
        check_output_path(out, loaded.files())          # never over a file the scene reads
        meta = render_metadata(loaded, width, height, spp=spp, time=time, options=options,
                               spec=specs[out], alpha=alpha)   # as a sequence: before
        result = loaded.render_result(width, height, spp=spp, time=time, **options)
        write_still(out, result.color, specs[out], result.alpha if alpha else None, meta)
        return StillResult(scene, out, None, (out,), int(result.frame.mesh.n_triangles),
                           float(result.timings["total"]))

    return each_scene(scenes, outputs, work, on_result)
