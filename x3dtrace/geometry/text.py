"""Text and FontStyle (X3D 19775-1 clause 15) → a flat :class:`~x3dtrace.geometry.mesh.LocalMesh`.

Glyph outlines come from TrueType files read with fontTools; quadratic and
cubic segments are flattened into straight ones (chord error at most
:data:`TOLERANCE_EM` of the em), contours are grouped into polygons with
holes by containment (even–odd depth) and ear-clipped with mapbox_earcut.
Every triangle lies in z = 0, counter-clockwise seen from +z, normal (0, 0, 1);
Text is ``solid FALSE`` by default, so both sides are drawn and lit.

**Fonts.**  The three families the standard requires map to DejaVu 2.35
(Bitstream Vera licence), shipped in ``x3dtrace/fonts/`` with its licence
(``LICENSE_DEJAVU``): SERIF → DejaVu Serif, SANS → DejaVu Sans, TYPEWRITER →
DejaVu Sans Mono, with Bold, Italic/Oblique and Bold Italic faces for the
styles BOLD, ITALIC and BOLDITALIC — twelve files, 5.3 MB.  The first
``family`` entry that is one of those names wins; other names (and "") are
skipped, and the default is SERIF (clause 15.2.2.2).  The files are looked up,
in order, in ``$X3DTRACE_FONT_DIR``, ``x3dtrace/fonts/`` and
``/usr/share/fonts/truetype/dejavu`` (for a distribution that unbundles
them); :func:`font_path` says which file is used.  No font file, or no
fontTools: :class:`FontNotFound` (the Text node is then skipped with a
warning).

**Layout** (clause 15.2.2.3; the sizes are in the Text node's local units):

* A glyph is drawn at ``size`` per em (the font's units-per-em → ``size``).
  Characters advance by the font's advance widths plus the pair kerning of
  its legacy ``kern`` table; there is no other shaping (no ligatures, no
  complex scripts).  Characters the font lacks are drawn as its ``.notdef``.
* Horizontal text: line n's baseline is at y = −n·spacing·size
  (topToBottom TRUE) or +n·spacing·size (FALSE).  leftToRight FALSE lays
  each line's characters out right to left.  A line's extent along x is its
  advance width.  Each line's box spans, vertically, the font's typographic
  ascender and descender (OS/2 table; for DejaVu they sum to exactly one em).
* Vertical text (horizontal FALSE): each character takes a cell of one em
  (``size``) down the column (up if topToBottom FALSE), centred across the
  column; column n is at x = n·spacing·size (leftward if leftToRight FALSE).
* ``length[n]`` > 0 stretches or compresses line n to that extent along its
  major direction by scaling it (glyphs and gaps); ``maxExtent`` > 0 then
  compresses each line longer than it to exactly maxExtent (X_ITE's reading;
  shorter lines are left alone).
* ``justify`` = [major, minor], defaults BEGIN and FIRST ("" counts as the
  default).  Major, per line (tables 15.2 and 15.3): FIRST/BEGIN put the
  line's start edge at 0 (left for leftToRight, right for right-to-left; top
  for vertical topToBottom, bottom otherwise), MIDDLE centres it on 0, END
  puts its end edge at 0.  Minor, for the whole block (tables 15.4, 15.5):
  horizontal FIRST keeps the first baseline at y = 0; BEGIN puts the top
  (topToBottom) or bottom edge at 0, MIDDLE centres the block, END the
  opposite edge; vertical FIRST and BEGIN put the first column's outer edge
  (left, or right for leftToRight FALSE) at x = 0, MIDDLE centres, END the
  opposite edge.

**Texture coordinates** (clause 15.2.1.2): the origin is that of the first
string as justified — the left end of its baseline (horizontal), or the left
edge of the first column at the first character's baseline (vertical) — and
one unit is the font size: s = (x − x0)/size, t = (y − y0)/size.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from pathlib import Path

import numpy as np

from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError

__all__ = ["FONT_FILES", "FontNotFound", "TOLERANCE_EM", "TextLayout", "font_path", "layout",
           "text_mesh"]

#: Largest distance (in em) between a flattened curve and the true outline.
TOLERANCE_EM = 5e-4

FAMILIES = ("SERIF", "SANS", "TYPEWRITER")
STYLES = ("PLAIN", "BOLD", "ITALIC", "BOLDITALIC")
_FACES = {"SERIF": ("DejaVuSerif", ("", "-Bold", "-Italic", "-BoldItalic")),
          "SANS": ("DejaVuSans", ("", "-Bold", "-Oblique", "-BoldOblique")),
          "TYPEWRITER": ("DejaVuSansMono", ("", "-Bold", "-Oblique", "-BoldOblique"))}
#: (family, style) → font file name.
FONT_FILES = {(fam, sty): f"{base}{suffix}.ttf" for fam, (base, suffixes) in _FACES.items()
              for sty, suffix in zip(STYLES, suffixes)}


class FontNotFound(RuntimeError):
    """No font file for the Text node could be found (see the module docstring)."""


#: The fonts shipped with x3dtrace (package data).
BUNDLED_FONTS = Path(__file__).resolve().parent.parent / "fonts"


@functools.lru_cache(maxsize=1)
def _font_dirs() -> tuple[Path, ...]:
    dirs = []
    if os.environ.get("X3DTRACE_FONT_DIR"):
        dirs.append(Path(os.environ["X3DTRACE_FONT_DIR"]))
    dirs += [BUNDLED_FONTS, Path("/usr/share/fonts/truetype/dejavu")]
    return tuple(d for d in dirs if d.is_dir())


def font_path(family=("SERIF",), style: str = "PLAIN") -> Path:
    """The font file for a FontStyle ``family`` (MFString) and ``style``.

    Falls back to the family's PLAIN face, then to SERIF.  Raises FontNotFound.
    """
    if isinstance(family, str):
        family = (family,)
    chosen = next((name for name in family if name in FAMILIES), "SERIF")
    style = style if style in STYLES else "PLAIN"
    dirs = _font_dirs()
    for fam, sty in ((chosen, style), (chosen, "PLAIN"), ("SERIF", style), ("SERIF", "PLAIN")):
        for folder in dirs:
            path = folder / FONT_FILES[(fam, sty)]
            if path.is_file():
                return path
    raise FontNotFound(f"no font file for Text ({FONT_FILES[(chosen, style)]}) in "
                       f"{', '.join(map(str, dirs)) or 'any font folder'}; reinstall x3dtrace (it "
                       "ships DejaVu in x3dtrace/fonts) or set X3DTRACE_FONT_DIR")


# -- outlines -------------------------------------------------------------------
def _flattening_pen(glyphset, tolerance: float):
    from fontTools.pens.basePen import BasePen

    class FlattenPen(BasePen):
        """Collects contours as (m,2) point arrays, curves cut into chords."""

        def __init__(self):
            super().__init__(glyphset)
            self.contours: list[np.ndarray] = []
            self._points: list | None = None

        def _moveTo(self, pt):
            self._flush()
            self._points = [pt]

        def _lineTo(self, pt):
            self._points.append(pt)

        def _qCurveToOne(self, pt1, pt2):
            p0, p1, p2 = (np.asarray(p, np.float64) for p in (self._getCurrentPoint(), pt1, pt2))
            # Chord error of n equal steps ≤ |p0 − 2p1 + p2| / (4n²).
            n = max(1, math.ceil(math.sqrt(np.linalg.norm(p0 - 2 * p1 + p2) / (4 * tolerance))))
            t = (np.arange(1, n + 1) / n)[:, None]
            self._points.extend(((1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t ** 2 * p2).tolist())

        def _curveToOne(self, pt1, pt2, pt3):
            p0, p1, p2, p3 = (np.asarray(p, np.float64)
                              for p in (self._getCurrentPoint(), pt1, pt2, pt3))
            # |B''| ≤ 6·max|second differences|; chord error ≤ |B''|/(8n²).
            m = max(np.linalg.norm(p0 - 2 * p1 + p2), np.linalg.norm(p1 - 2 * p2 + p3))
            n = max(1, math.ceil(math.sqrt(0.75 * m / tolerance)))
            t = (np.arange(1, n + 1) / n)[:, None]
            u = 1 - t
            self._points.extend((u ** 3 * p0 + 3 * u * u * t * p1 + 3 * u * t * t * p2
                                 + t ** 3 * p3).tolist())

        def _closePath(self):
            self._flush()

        def _endPath(self):
            self._flush()

        def _flush(self):
            if self._points:
                self.contours.append(np.asarray(self._points, np.float64))
            self._points = None

    return FlattenPen()


def _clean(contour: np.ndarray) -> np.ndarray:
    """Drop repeated consecutive points and the closing repeat."""
    keep = np.ones(len(contour), bool)
    keep[1:] = np.any(contour[1:] != contour[:-1], axis=1)
    contour = contour[keep]
    if len(contour) > 1 and np.array_equal(contour[0], contour[-1]):
        contour = contour[:-1]
    return contour


def _signed_area(c: np.ndarray) -> float:
    x, y = c[:, 0], c[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _inside(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Even–odd point-in-polygon (crossing number) of ``point`` (2,) in (m,2)."""
    x, y = point
    a, b = polygon, np.roll(polygon, -1, axis=0)
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross_x = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(straddle & (x < cross_x)) % 2)


def triangulate_contours(contours) -> tuple[np.ndarray, np.ndarray]:
    """Fill closed contours (list of (m,2)) by the even–odd rule.

    Returns vertices (v,2) float64 and counter-clockwise triangles (t,3) int64.
    A contour inside an even number of others is an outer boundary, inside an
    odd number a hole of the smallest contour around it.
    """
    import mapbox_earcut  # imported by the first Text

    rings = [c for c in (_clean(np.asarray(c, np.float64)) for c in contours) if len(c) >= 3]
    areas = np.array([_signed_area(c) for c in rings])
    rings = [c for c, a in zip(rings, areas) if abs(a) > 0]
    areas = np.abs(areas[np.abs(areas) > 0])
    n = len(rings)
    if n == 0:
        return np.zeros((0, 2)), np.zeros((0, 3), np.int64)
    inside = np.zeros((n, n), bool)           # inside[i, j]: ring i lies in ring j
    for i in range(n):
        for j in range(n):
            if i != j and areas[j] > areas[i]:
                inside[i, j] = _inside(rings[i][0], rings[j])
    depth = inside.sum(axis=1)
    holes: dict[int, list[int]] = {i: [] for i in range(n) if depth[i] % 2 == 0}
    for i in np.flatnonzero(depth % 2 == 1):
        parents = [j for j in np.flatnonzero(inside[i]) if depth[j] == depth[i] - 1]
        if parents:
            holes[min(parents, key=lambda j: areas[j])].append(int(i))
    verts, tris, offset = [], [], 0
    for outer, inner in holes.items():
        group = [rings[outer]] + [rings[h] for h in inner]
        v = np.concatenate(group)
        ends = np.cumsum([len(g) for g in group]).astype(np.uint32)
        t = np.asarray(mapbox_earcut.triangulate_float64(v, ends), np.int64).reshape(-1, 3)
        verts.append(v)
        tris.append(t + offset)
        offset += len(v)
    v = np.concatenate(verts)
    t = np.concatenate(tris)
    p = v[t]
    area2 = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    t = t[area2 != 0]
    flip = area2[area2 != 0] < 0
    t[flip] = t[flip][:, [0, 2, 1]]
    return v, t


class _Font:
    """One font file: metrics in em and triangulated glyphs (cached)."""

    def __init__(self, path: Path):
        import io

        from fontTools.ttLib import TTFont

        self.path = path
        # Read from memory: tables load lazily, and no file handle stays open.
        self.tt = TTFont(io.BytesIO(Path(path).read_bytes()), lazy=True)
        self.upem = float(self.tt["head"].unitsPerEm)
        self.cmap = self.tt.getBestCmap() or {}
        self.hmtx = self.tt["hmtx"]
        self.glyphset = self.tt.getGlyphSet()
        os2 = self.tt["OS/2"] if "OS/2" in self.tt else None
        hhea = self.tt["hhea"]
        ascent = getattr(os2, "sTypoAscender", 0) if os2 is not None else 0
        descent = getattr(os2, "sTypoDescender", 0) if os2 is not None else 0
        if ascent - descent <= 0:
            ascent, descent = hhea.ascent, hhea.descent
        self.ascent, self.descent = ascent / self.upem, descent / self.upem
        self.kern: dict = {}
        if "kern" in self.tt:
            for table in self.tt["kern"].kernTables:
                if getattr(table, "kernTable", None):
                    self.kern.update(table.kernTable)
        self._glyphs: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def glyph_name(self, char: str) -> str:
        return self.cmap.get(ord(char), ".notdef")

    def advance(self, name: str) -> float:
        return self.hmtx[name][0] / self.upem

    def kerning(self, left: str, right: str) -> float:
        return self.kern.get((left, right), 0) / self.upem

    def glyph(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(v,2) float64 vertices in em (y up) and (t,3) int64 counter-clockwise triangles."""
        if name not in self._glyphs:
            pen = _flattening_pen(self.glyphset, TOLERANCE_EM * self.upem)
            self.glyphset[name].draw(pen)
            pen._flush()
            verts, tris = triangulate_contours(pen.contours)
            self._glyphs[name] = (verts / self.upem, tris)
        return self._glyphs[name]


@functools.lru_cache(maxsize=16)
def _font(path: Path) -> _Font:
    try:
        return _Font(path)
    except ImportError:
        raise FontNotFound("reading fonts needs the fontTools package (pip install "
                           "fonttools)") from None


# -- layout -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TextLayout:
    """Where each glyph goes (all lengths in the Text node's local units).

    glyphs     : tuple of g glyph names
    origins    : (g,2) float64  where each glyph's (0, 0) goes
    scales     : (g,2) float64  x and y scale of each glyph (size × length compression)
    line_boxes : (l,4) float64  xmin, ymin, xmax, ymax of each line (string order)
    origin     : (2,) float64   texture origin (module docstring)
    size       : float          FontStyle.size (one texture unit)
    """

    glyphs: tuple[str, ...]
    origins: np.ndarray
    scales: np.ndarray
    line_boxes: np.ndarray
    origin: np.ndarray
    size: float

    @property
    def bounds(self) -> np.ndarray:
        """(4,) xmin, ymin, xmax, ymax of all line boxes (the text bounding box)."""
        b = self.line_boxes
        if len(b) == 0:
            return np.zeros(4)
        return np.array([b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()])


def _justify(justify) -> tuple[str, str]:
    """(major, minor) from FontStyle.justify; an unquoted "MIDDLE MIDDLE" counts as two."""
    justify = [word for entry in justify for word in (str(entry).split() or [""])]
    major = justify[0] if len(justify) > 0 and justify[0] else "BEGIN"
    minor = justify[1] if len(justify) > 1 and justify[1] else "FIRST"
    major = major if major in ("FIRST", "BEGIN", "MIDDLE", "END") else "BEGIN"
    minor = minor if minor in ("FIRST", "BEGIN", "MIDDLE", "END") else "FIRST"
    return major, minor


def _major_shift(mode: str, extent: float, normal: bool) -> float:
    """Where a line of length ``extent`` starts, x0, so that it spans [x0, x0 + extent].

    ``normal``: the text runs in the usual direction (leftToRight, or topToBottom for
    vertical text, where the result is the negated top of the column)."""
    if mode == "MIDDLE":
        return -extent / 2
    start_at_zero = mode in ("FIRST", "BEGIN")
    if normal:
        return 0.0 if start_at_zero else -extent
    return -extent if start_at_zero else 0.0


def layout(strings, font: _Font, *, size=1.0, spacing=1.0, justify=("BEGIN",),
           horizontal=True, left_to_right=True, top_to_bottom=True, length=(),
           max_extent=0.0) -> TextLayout:
    """Place the glyphs of ``strings`` (module docstring for the rules)."""
    size, spacing = float(size), float(spacing)
    major, minor = _justify(tuple(justify))
    lengths = [float(v) for v in np.asarray(length, np.float64).reshape(-1)]
    max_extent = float(max_extent)
    names, origins, scales, boxes = [], [], [], []
    first_origin = None
    for n, string in enumerate(strings):
        chars = list(string)
        reverse = not (left_to_right if horizontal else top_to_bottom)
        if reverse:
            chars = chars[::-1]
        glyphs = [font.glyph_name(c) for c in chars]
        target = lengths[n] if n < len(lengths) and lengths[n] > 0 else None
        if horizontal:
            adv = np.array([font.advance(g) for g in glyphs]) if glyphs else np.zeros(0)
            if len(glyphs) > 1:
                adv[:-1] += [font.kerning(a, b) for a, b in zip(glyphs[:-1], glyphs[1:])]
            pen = np.concatenate([[0.0], np.cumsum(adv)])[:-1] * size
            natural = float(adv.sum()) * size
            extent = target if target is not None else natural
            if max_extent > 0 and extent > max_extent:
                extent = max_extent
            c = extent / natural if natural > 0 else 1.0
            x0 = _major_shift(major, extent, left_to_right)
            baseline = (-n if top_to_bottom else n) * spacing * size
            origins.extend(np.stack([x0 + c * pen, np.full(len(pen), baseline)], axis=1))
            scales.extend([(c * size, size)] * len(glyphs))
            boxes.append((x0, baseline + font.descent * size, x0 + extent,
                          baseline + font.ascent * size))
            if n == 0:
                first_origin = (x0, baseline)
        else:
            k = np.arange(len(glyphs))
            natural = len(glyphs) * size
            extent = target if target is not None else natural
            if max_extent > 0 and extent > max_extent:
                extent = max_extent
            c = extent / natural if natural > 0 else 1.0
            column = n * spacing * size if left_to_right else -n * spacing * size - size
            adv = np.array([font.advance(g) for g in glyphs]) * size if glyphs else np.zeros(0)
            # Cell k spans y ∈ [−(k+1)·size, −k·size] before the compression c.
            y = c * (-k * size - font.ascent * size)
            # The column spans y ∈ [shift_y − extent, shift_y].
            shift_y = -_major_shift(major, extent, top_to_bottom)
            origins.extend(np.stack([column + (size - adv) / 2, y + shift_y], axis=1)
                           if len(glyphs) else np.zeros((0, 2)))
            scales.extend([(size, c * size)] * len(glyphs))
            boxes.append((column, shift_y - extent, column + size, shift_y))
            if n == 0:
                first_origin = (column, shift_y - c * font.ascent * size)
        names.extend(glyphs)
    boxes = np.array(boxes, np.float64).reshape(-1, 4)
    origins = np.array(origins, np.float64).reshape(-1, 2)
    scales = np.array(scales, np.float64).reshape(-1, 2)
    origin = np.array(first_origin if first_origin is not None else (0.0, 0.0))
    # Minor justification of the whole block, along y (horizontal) or x (vertical).
    shift = np.zeros(2)
    if len(boxes):
        axis = 1 if horizontal else 0
        lo, hi = boxes[:, axis].min(), boxes[:, axis + 2].max()
        # The edge the first line is at: top (topToBottom) or bottom for horizontal
        # text, left (leftToRight) or right for vertical text.
        first_is_hi = top_to_bottom if horizontal else not left_to_right
        begin_edge, end_edge = (hi, lo) if first_is_hi else (lo, hi)
        if minor == "MIDDLE":
            shift[axis] = -(lo + hi) / 2
        elif minor == "END":
            shift[axis] = -end_edge
        elif minor == "BEGIN" or not horizontal:
            shift[axis] = -begin_edge
    boxes = boxes + np.concatenate([shift, shift])
    return TextLayout(tuple(names), origins + shift, scales, boxes, origin + shift, size)


def text_mesh(strings, *, family=("SERIF",), style="PLAIN", size=1.0, spacing=1.0,
              justify=("BEGIN",), horizontal=True, left_to_right=True, top_to_bottom=True,
              length=(), max_extent=0.0, solid=False) -> LocalMesh:
    """Text to LocalMesh (module docstring).  Raises FontNotFound, GeometryError."""
    if not float(size) > 0:
        raise GeometryError("fontStyle", f"FontStyle.size must be > 0, got {float(size):g}")
    if not math.isfinite(float(spacing)) or float(spacing) < 0:
        raise GeometryError("fontStyle", f"FontStyle.spacing must be ≥ 0, got {float(spacing):g}")
    lengths = np.asarray(length, np.float64).reshape(-1)
    if np.any(lengths < 0) or not np.isfinite(lengths).all():
        raise GeometryError("length", "values must be ≥ 0")
    if not float(max_extent) >= 0:
        raise GeometryError("maxExtent", f"must be ≥ 0, got {float(max_extent):g}")
    font = _font(font_path(family, style))
    placed = layout(strings, font, size=size, spacing=spacing, justify=justify,
                    horizontal=horizontal, left_to_right=left_to_right,
                    top_to_bottom=top_to_bottom, length=lengths, max_extent=max_extent)
    parts = [font.glyph(name) for name in placed.glyphs]
    counts = np.array([len(v) for v, _ in parts], np.int64)
    if counts.sum() == 0:
        return LocalMesh.empty(bool(solid))
    verts = np.concatenate([v for v, _ in parts])
    glyph_of = np.repeat(np.arange(len(parts)), counts)
    xy = placed.origins[glyph_of] + verts * placed.scales[glyph_of]
    offsets = np.cumsum(counts) - counts
    triangles = np.concatenate([t + o for (_, t), o in zip(parts, offsets)])
    positions = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
    normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (len(triangles), 3, 3)).copy()
    uv = (xy - placed.origin) / placed.size
    return LocalMesh(positions, triangles, normals, texcoords=uv[triangles], solid=bool(solid))
