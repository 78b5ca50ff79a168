"""How to render: :class:`RenderOptions`, the one declaration of every render option.

Each field is declared with :func:`option`, whose metadata says everything else
needs to know about it, so adding an option touches this file and the code that
reads it:

* the CLI flags of every command that renders a scene are generated from the
  fields with ``cli`` metadata (:func:`x3dtrace.commands.options.add_render_options`,
  through :func:`cli_flags`): spelling (:func:`flag_of`), parser (``type``; bools are
  switches), ``nargs``/``metavar`` for a vector, ``choices``, ``help`` and the
  default; a ``nested`` field (``camera``: a :class:`CameraOverride`) gives one flag
  per field of its dataclass (--camera-position, --camera-orientation, --fov,
  --look-at), gathered back into one value;
* :meth:`RenderOptions.flatten_options` passes on the fields :class:`FlattenOptions`
  has by the same name;
* :meth:`RenderOptions.pixel_options` is every field that can change a pixel (not
  ``pixels=False``): the cluster's task keys hash it (:func:`x3dtrace.output.cluster.options_digest`);
* ``choices`` are checked when a RenderOptions is made.

This module is light on purpose: it imports nothing of the pipeline at the top (the
CLI builds a command's flags from it before the command runs, and ``--help`` or
``compare A.png B.png`` need no renderer), so the two values it shares with lower
stages are spelt here and held equal to theirs by
``tests/unit/commands/test_light_commands.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import numbers
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from x3dtrace.model.errors import X3DError
from x3dtrace.model.memory import DEFAULT_MAX_MEMORY_BYTES

if TYPE_CHECKING:
    from x3dtrace.frame.types import FlattenOptions

#: :data:`x3dtrace.geometry.tessellate.DEFAULT_TOLERANCE_PX` (the flatten stage's default).
DEFAULT_TOLERANCE_PX = 0.1
#: :data:`x3dtrace.textures.texture.FILTERS`.
TEXTURE_FILTERS = ("trilinear", "xite")
#: The range of ``tessellation``: :data:`x3dtrace.geometry.tessellate.MIN_SEGMENTS` // 2 to
#: :data:`~x3dtrace.geometry.tessellate.MAX_SEGMENTS` (held equal by
#: tests/unit/commands/test_edge_values.py).
MIN_TESSELLATION, MAX_TESSELLATION = 4, 512

#: Limits that keep a render's time and memory bounded (docs/limits.md): pixels of an
#: image, samples per pixel (:func:`check_size`, which every render and every command
#: calls first), worker threads (:class:`RenderOptions`).
MAX_PIXELS = 16384 * 16384
MAX_SPP = 1024
MAX_THREADS = 1024


# -- how many threads: the CPUs this process may use -------------------------------------------
#: The cgroup file system; a CPU quota is read from ``cpu.max`` (v2: "QUOTA PERIOD", or
#: "max PERIOD" for none) or ``cpu/cpu.cfs_quota_us`` and ``cpu/cpu.cfs_period_us``
#: (v1: quota −1 for none).  A module global so tests can point it at fake files.
CGROUP_ROOT = Path("/sys/fs/cgroup")


def _read_ints(*paths: Path) -> list[int] | None:
    """The whitespace-separated numbers of the files ("max" reads as −1); None when a file
    is missing or unreadable or holds something else."""
    values = []
    try:
        for path in paths:
            values += [-1 if word == "max" else int(word) for word in path.read_text().split()]
    except (OSError, ValueError):
        return None
    return values


def cgroup_cpu_quota(root: Path | None = None) -> float | None:
    """CPUs' worth of time the process's cgroup may use (quota / period, e.g. 1.5), or None
    when no quota is set or none can be read.  Looks at ``root`` (default
    :data:`CGROUP_ROOT`), the cgroup a container sees as its own; v2 first, then v1."""
    root = CGROUP_ROOT if root is None else Path(root)
    for values in (_read_ints(root / "cpu.max"),
                   _read_ints(root / "cpu" / "cpu.cfs_quota_us",
                              root / "cpu" / "cpu.cfs_period_us")):
        if values is not None and len(values) == 2:
            quota, period = values
            if quota > 0 and period > 0:
                return quota / period
    return None


def available_cpus() -> int:
    """The CPUs this process may use: its affinity mask (``os.sched_getaffinity``, else
    ``os.cpu_count()``), capped by a cgroup CPU quota rounded up (1.5 CPUs of quota → 2
    threads, which can spend all of it); at least 1.  The default of ``--threads``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):            # not Linux (macOS, Windows)
        cpus = os.cpu_count() or 1
    quota = cgroup_cpu_quota()
    if quota is not None:
        cpus = min(cpus, math.ceil(quota))
    return max(1, cpus)


# -- parsers of option values (argparse ``type``s) ----------------------------------------------
def _shown(text: str, limit: int = 40) -> str:
    """``text`` for an error message, cut to ``limit`` characters (a 5,000-digit number
    must not make a 5,000-character line)."""
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit]) + f"… ({len(text)} characters)"


def _whole(text: str) -> int:
    """``int(text)``, or the ArgumentTypeError of a value that is not a whole number (or
    has more digits than any limit could take)."""
    stripped = text.strip()
    if len(stripped.lstrip("+-")) > 30:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is too large a number")
    try:
        return int(stripped)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a whole number") from None


def bounded_int(low: int, high: int | None = None, what: str = "") -> Callable[[str], int]:
    """A parser of whole numbers from ``low`` to ``high`` (None: no upper bound)."""
    def parse(text: str) -> int:
        value = _whole(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, not {value}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high}{what}, not {value}")
        return value
    parse.__name__ = f"int_{low}_to_{high}"
    return parse


def positive_int(text: str) -> int:
    """A whole number, at least 1."""
    value = _whole(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → (width, height); the range is :func:`check_size`'s (one line at
    the start of the command, before the scene is read)."""
    try:
        w, h = text.lower().split("x")
        if len(w.strip()) > 30 or len(h.strip()) > 30:
            raise ValueError
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size must be WIDTHxHEIGHT, e.g. 640x480, not {_shown(text)}") from None


def check_size(width: int, height: int, spp: int) -> None:
    """An X3DError unless the image has 1 to :data:`MAX_PIXELS` pixels and ``spp`` is 1 to
    :data:`MAX_SPP` (every render checks it first; the commands before reading the scene)."""
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise X3DError(f"image size {width}x{height} is out of range (1 to {MAX_PIXELS} pixels)")
    if not 1 <= spp <= MAX_SPP:
        raise X3DError(f"spp {spp} is out of range (1 to {MAX_SPP})")


def finite_float(text: str) -> float:
    """A finite number (no nan or inf, nor one that overflows to inf: 1e999)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {_shown(text)}")
    return value


#: Multipliers of :func:`byte_size`'s suffixes (powers of 1024, however spelt).
_BYTE_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def byte_size(text: str) -> int:
    """A number of bytes: ``4294967296``, or with a suffix K, M, G or T (KiB, MiB, GiB,
    TiB: powers of 1024, also spelt KB, GiB …), e.g. ``512M``, ``1.5G``; at least 1."""
    match = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*([kmgt]?)(?:i?b)?\s*",
                         text.lower()) if len(text) <= 40 else None
    if match is None:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a size in bytes (e.g. "
                                         "4294967296, 512M, 4G)")
    value = int(float(match.group(1)) * _BYTE_UNITS[match.group(2)])
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 byte, not {_shown(text)}")
    return value


def view_angle(text: str) -> float:
    """A field of view in radians, strictly between 0 and π."""
    value = finite_float(text)
    if not 0.0 < value < math.pi:
        raise argparse.ArgumentTypeError(f"must be an angle in radians between 0 and π "
                                         f"(3.14159), not {text}")
    return value


# -- declaring an option ----------------------------------------------------------------------
def option(default: Any, help: str, *, choices: Sequence[str] | None = None,
           type: Callable[[str], Any] | None = None, cli: bool = True, pixels: bool = True,
           flag: str | None = None, nargs: int | None = None,
           metavar: str | tuple[str, ...] | None = None, nested: type | None = None) -> Any:
    """A :class:`RenderOptions` field and what the rest of x3dtrace derives from it.

    help : what it does (the CLI flag's help; ``%(default)s`` is the flag's default,
        so no literal ``%``); choices : the values a string may take (checked when a
        RenderOptions is made, and the flag's choices); type : the parser of the
        flag's text (of each of its words with ``nargs``), e.g. ``int``,
        :func:`positive_int`, :func:`size` (WxH); None for text, and bools are
        switches (``--x``, or ``--x/--no-x`` when the default is True); cli : has a flag
        on every command that renders a scene; pixels : can change a pixel (False:
        speed only, left out of cache keys); flag : the flag's spelling (None: ``--``
        and the name with ``-`` for ``_``); nargs, metavar : the flag takes ``nargs``
        words (a vector), shown as ``metavar``; nested : the field holds a frozen
        dataclass (or None) whose own ``option`` fields are the flags (e.g.
        :class:`CameraOverride`: ``--camera-position``, ``--fov`` …), gathered back
        into one value by :func:`x3dtrace.commands.options.render_kwargs`.
    """
    return dataclasses.field(default=default, metadata={
        "help": help, "choices": tuple(choices) if choices is not None else None,
        "type": type, "cli": cli, "pixels": pixels, "flag": flag, "nargs": nargs,
        "metavar": metavar, "nested": nested})


def flag_of(field: dataclasses.Field) -> str:
    """The CLI flag of a field: its ``flag`` metadata, else ``--name-with-dashes``."""
    return field.metadata.get("flag") or "--" + field.name.replace("_", "-")


def cli_fields(options=None) -> tuple[dataclasses.Field, ...]:
    """The fields of ``options`` (a RenderOptions class, or a nested option's dataclass;
    default :class:`RenderOptions`) that have CLI flags, in declaration order (a
    ``nested`` field stands for its dataclass's flags: :func:`cli_flags`)."""
    return tuple(f for f in dataclasses.fields(options or RenderOptions)
                 if f.metadata.get("cli", False))


@dataclasses.dataclass(frozen=True)
class CliFlag:
    """One CLI flag generated from an option field.

    flag : its spelling; dest : the argparse attribute (the field's name; for a nested
    field ``OUTER_INNER``, e.g. ``camera_position``); field : the option field it sets
    (the inner one for a nested option); outer : the RenderOptions field of a nested
    option (``camera``), else None.
    """

    flag: str
    dest: str
    field: dataclasses.Field
    outer: str | None = None

    @property
    def default(self):
        f = self.field
        return f.default if f.default is not dataclasses.MISSING else f.default_factory()


def cli_flags(options=None) -> tuple[CliFlag, ...]:
    """Every CLI flag of ``options`` (default :class:`RenderOptions`), in declaration
    order, nested options expanded in place."""
    flags = []
    for f in cli_fields(options):
        nested = f.metadata.get("nested")
        if nested is None:
            flags.append(CliFlag(flag_of(f), f.name, f))
        else:
            flags += [CliFlag(flag_of(g), f"{f.name}_{g.name}", g, f.name)
                      for g in cli_fields(nested)]
    return tuple(flags)


# -- the camera override ----------------------------------------------------------------------
def _vector(value, n: int, name: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise X3DError(f"camera {name} must be {n} numbers, not {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise X3DError(f"camera {name} must be {n} finite numbers, not {value!r}")
    return out


@dataclasses.dataclass(frozen=True)
class CameraOverride:
    """Where the camera is, overriding the bound viewpoint (RenderOptions ``camera``).

    Every value is in world coordinates (the scene's root frame, whatever Transforms
    hold the viewpoint) and None keeps the viewpoint's own.  The viewpoint is the one
    ``viewpoint`` chooses (the first bound one by default; without any, X3D's default
    view: position 0 0 10, looking along −Z with +Y up, fieldOfView π/4).  They
    combine as follows (:func:`x3dtrace.frame.camera.apply_override`):

    position : (3,) the eye; the viewpoint's orientation is kept.
    orientation : (4,) axis-angle (radians) of the camera in the world: it turns the
        default view (−Z forward, +Y up) as Viewpoint.orientation does, and replaces
        the viewpoint's whole orientation (its Transforms' rotation included).
    look_at : (3,) a point the camera turns to face, from ``position`` when given,
        else from the viewpoint's eye; "up" is the viewpoint's up (+Y without one)
        made perpendicular to the new view direction, or, when looking along that up,
        the viewpoint's old view direction. Excludes ``orientation``.
    fov : fieldOfView in radians, in (0, π): the angle the smaller image side spans
        (X3D Viewpoint); replaces the viewpoint's. A perspective camera only: an
        OrthoViewpoint's extent is not an angle, so it is an error there.

    near/far distances and NavigationInfo stay the viewpoint's; ``straighten_horizon``
    applies after the override.  Each value is checked here (finite, three or four
    numbers, a non-zero axis, fov in range) as an :class:`X3DError`.
    """

    position: tuple[float, float, float] | None = option(
        None, "put the camera (eye) at this world point instead of the viewpoint's position",
        type=finite_float, nargs=3, metavar=("X", "Y", "Z"), flag="--camera-position")
    orientation: tuple[float, float, float, float] | None = option(
        None, "world orientation of the camera, axis and angle in radians as in "
              "Viewpoint.orientation (turning the default view along -Z, +Y up); replaces "
              "the viewpoint's", type=finite_float, nargs=4,
        metavar=("AX", "AY", "AZ", "ANGLE"), flag="--camera-orientation")
    fov: float | None = option(
        None, "field of view in radians of the smaller image side, between 0 and pi "
              "(default: the viewpoint's fieldOfView)", type=view_angle, metavar="RADIANS",
        flag="--fov")
    look_at: tuple[float, float, float] | None = option(
        None, "turn the camera to look at this world point, from --camera-position or "
              "the viewpoint's eye, keeping the viewpoint's up (+Y without one); excludes "
              "--camera-orientation", type=finite_float, nargs=3, metavar=("X", "Y", "Z"),
        flag="--look-at")

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("position", _vector(self.position, 3, "position"))
        set_("orientation", _vector(self.orientation, 4, "orientation"))
        set_("look_at", _vector(self.look_at, 3, "look_at"))
        if self.orientation is not None and not any(self.orientation[:3]):
            raise X3DError("camera orientation (--camera-orientation AX AY AZ ANGLE) needs a "
                           "non-zero axis, "
                           f"not {self.orientation}")
        if self.orientation is not None and self.look_at is not None:
            raise X3DError("--camera-orientation and --look-at both say where the camera "
                           "looks: give one of them")
        if self.fov is not None:
            try:
                fov = float(self.fov)
            except (TypeError, ValueError):
                raise X3DError(f"camera fov must be a number, not {self.fov!r}") from None
            if not 0.0 < fov < math.pi:
                raise X3DError(f"camera fov must be an angle in radians between 0 and π, "
                               f"not {fov:g}")
            set_("fov", fov)
        if self.position is not None and self.look_at == self.position:
            raise X3DError("--look-at is the camera position itself: it names no direction")

    @property
    def empty(self) -> bool:
        """Overrides nothing."""
        return all(getattr(self, f.name) is None for f in dataclasses.fields(self))


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """How to render: the fields' help texts (``option(..., help)``) say what each does;
    ``spp`` is passed beside the others by :meth:`x3dtrace.Scene.render` and the commands.
    """

    spp: int = option(1, f"samples per pixel, 1 to {MAX_SPP}: 1 = one ray through each pixel "
                         "centre, k² = a k×k grid (default %(default)s)", type=positive_int)
    viewpoint: str | int | None = option(
        None, "the viewpoint to bind: its DEF name, its description, or its index from 0 in "
              "the list 'x3dtrace viewpoints SCENE' prints (default: the first)")
    camera: CameraOverride | None = option(
        None, "camera position, orientation, look-at point and field of view overriding the "
              "viewpoint (a CameraOverride, or a dict of its fields)", nested=CameraOverride)
    tessellation: int | None = option(
        None, "fixed segments around Sphere/Cone/Cylinder (default: chosen from each one's "
              f"size on screen); {MIN_TESSELLATION} to {MAX_TESSELLATION}",
        type=positive_int)
    tolerance_px: float = option(DEFAULT_TOLERANCE_PX, "silhouette error target, in pixels, "
                                 "of the adaptive tessellation", type=float, cli=False)
    threads: int = option(available_cpus(), "worker threads per image; the pixels do not "
                                            "depend on it (default: the CPUs this process "
                                            "may use (%(default)s here)); at most "
                                            f"{MAX_THREADS}",
                          type=positive_int, pixels=False)
    tile_rays: int = option(1 << 16, "rays per tile (the unit of work of a thread)",
                            type=positive_int, cli=False, pixels=False)
    max_layers: int = option(16, "surfaces a ray may pass (culled back faces) before it stops",
                             type=positive_int, cli=False)
    seed_splines: bool = option(False, "spline interpolators in the course seed's simplified "
                                       "form (no F± factors)")
    straighten_horizon: bool = option(False, "remove the viewpoint's roll, as the X_ITE "
                                             "browser does")
    kernel: str = option("compiled", "compiled (numba, x3dtrace.shading.kernels) or numpy (the "
                                     "term-by-term reference in x3dtrace.shading.equation); "
                                     "both give the same values",
                         choices=("compiled", "numpy"), cli=False)
    flat_normals: bool = option(False, "face normals instead of interpolated ones "
                                       "(speed/accuracy studies)", cli=False)
    texture_mode: str = option("modulate", "texture × colour (X3D 4, default) or the X3D 3 "
                                           "replace tables", choices=("modulate", "replace"))
    texture_filter: str = option(
        "trilinear", "trilinear mip-mapping (default) or the filter of X_ITE's reference "
                     "renders (point-decimated mip levels, GL NEAREST_MIPMAP_LINEAR; it "
                     "aliases), for comparing with them", choices=TEXTURE_FILTERS)
    shadows: str = option("x3d", "which lights cast ray-traced shadows: those with shadows "
                                 "TRUE (x3d, default), every light, or none",
                          choices=("x3d", "all", "none"))
    max_memory_bytes: int = option(
        DEFAULT_MAX_MEMORY_BYTES, "memory budget of one render, in bytes or with a suffix K, "
        "M, G (powers of 1024): the image's buffers, its textures and its meshes are "
        "counted before they are allocated, and a render that would need more is an error "
        "naming what (default %(default)s: the smaller of 4 GiB and half this machine's "
        "memory)", type=byte_size, flag="--max-memory", metavar="BYTES", pixels=False)
    resource_roots: tuple = option((), "folders texture files may be read from (set by "
                                       "Scene from the scene's folder and allow_outside)",
                                   cli=False)

    def __post_init__(self):
        if isinstance(self.camera, dict):
            object.__setattr__(self, "camera", CameraOverride(**self.camera))
        if self.camera is not None:
            if not isinstance(self.camera, CameraOverride):
                raise X3DError(f"camera must be a CameraOverride or a dict of its fields, not "
                               f"{type(self.camera).__name__}")
            if self.camera.empty:
                object.__setattr__(self, "camera", None)       # one spelling of "none"
        for name, low, high, unit in (("threads", 1, MAX_THREADS, ""),
                                      ("tile_rays", 1, None, ""),
                                      ("max_memory_bytes", 1, None, " of bytes"),
                                      ("tessellation", MIN_TESSELLATION, MAX_TESSELLATION,
                                       " of segments")):
            value = getattr(self, name)
            if value is None and name == "tessellation":
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low \
                    or (high is not None and value > high):
                span = f"{low} to {high}" if high is not None else f"at least {low}"
                raise X3DError(f"{name} must be a whole number{unit}, {span}, not {value!r}")
        for f in dataclasses.fields(self):
            allowed = f.metadata.get("choices")
            value = getattr(self, f.name)
            if allowed is not None and value not in allowed:
                raise X3DError(f"{f.name} must be one of {', '.join(allowed)}, not {value!r}")

    def flatten_options(self) -> FlattenOptions:
        """The flatten stage's options: every field FlattenOptions has by the same name."""
        from x3dtrace.frame.types import FlattenOptions

        mine = {f.name for f in dataclasses.fields(self)}
        return FlattenOptions(**{f.name: getattr(self, f.name)
                                 for f in dataclasses.fields(FlattenOptions) if f.name in mine})

    def pixel_options(self) -> dict:
        """``{name: value}`` of every field that can change a pixel (all but those declared
        ``pixels=False``, such as threads): what a cache of rendered images keys on."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.metadata.get("pixels", True)}
