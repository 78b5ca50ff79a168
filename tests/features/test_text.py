"""Text and FontStyle (issue 8, X3D 19775-1 clause 15).

Reference values are the font file's own numbers, read here straight from its
tables with fontTools (glyf bounding boxes, hmtx advances, the exact outline
area from fontTools' AreaPen), and the clause's layout rules."""

import io
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.geometry import text

pytest.importorskip("fontTools", reason="Text needs fontTools (a dependency of x3dtrace)")
from fontTools.pens.areaPen import AreaPen  # noqa: E402
from fontTools.ttLib import TTFont  # noqa: E402

try:
    SANS = text.font_path(("SANS",))
except text.FontNotFound as exc:          # pragma: no cover - matplotlib ships DejaVu
    pytest.skip(str(exc), allow_module_level=True)
FONT = TTFont(io.BytesIO(SANS.read_bytes()))
UPEM = FONT["head"].unitsPerEm


def em(v):
    return v / UPEM


def bbox(glyph):
    g = FONT["glyf"][glyph]
    return np.array([em(g.xMin), em(g.yMin), em(g.xMax), em(g.yMax)])


def advance(glyph):
    return em(FONT["hmtx"][glyph][0])


def mesh_bounds(mesh):
    p = mesh.positions[np.unique(mesh.triangles)]
    return np.array([p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()])


def sans(strings, **kw):
    return text.text_mesh(strings, family=("SANS",), **kw)


def test_the_letter_i_has_the_fonts_box_scaled_by_size():
    """'I' in DejaVu Sans is a rectangle: its mesh spans exactly the glyf bbox × size."""
    for size in (1.0, 2.5):
        assert_allclose(mesh_bounds(sans(["I"], size=size)), bbox("I") * size, atol=1e-12)


def test_glyphs_advance_by_their_advance_width():
    """The second 'I' starts one advance (hmtx) later; DejaVu has no I-I kerning."""
    b = mesh_bounds(sans(["II"], size=2.0))
    assert b[2] == pytest.approx(2.0 * (advance("I") + bbox("I")[2]))


def test_justify_middle_centres_the_line_on_x0():
    """MIDDLE: the advance box [−W/2, W/2]; 'I' has equal side bearings (201 units),
    so its ink is centred too."""
    b = mesh_bounds(sans(["I"], justify=("MIDDLE",)))
    assert (b[0] + b[2]) / 2 == pytest.approx(0.0, abs=1e-12)
    assert b[0] == pytest.approx(bbox("I")[0] - advance("I") / 2)
    b = mesh_bounds(sans(["III"], justify=("MIDDLE",)))
    assert (b[0] + b[2]) / 2 == pytest.approx(0.0, abs=1e-12)


def test_justify_end_puts_the_right_edge_at_x0():
    b = mesh_bounds(sans(["I"], justify=("END",)))
    assert b[2] == pytest.approx(bbox("I")[2] - advance("I"))


def test_line_spacing_is_spacing_times_size():
    """Line n's baseline at y = −n·spacing·size (topToBottom), +n·… otherwise."""
    placed = text.layout(["I", "I", "I"], text._font(SANS), size=2.0, spacing=1.5)
    assert_allclose(placed.origins[:, 1], [0.0, -3.0, -6.0])
    placed = text.layout(["I", "I"], text._font(SANS), size=2.0, spacing=1.5,
                         top_to_bottom=False)
    assert_allclose(placed.origins[:, 1], [0.0, 3.0])


def test_minor_justification_of_the_block():
    """FIRST: first baseline at 0; BEGIN: top edge at 0; MIDDLE: block centred;
    END: bottom edge at 0 (the edges are the typographic ascender/descender)."""
    font = text._font(SANS)
    asc, desc = font.ascent, font.descent
    assert asc - desc == pytest.approx(1.0)          # DejaVu's typo metrics span one em
    get = lambda minor: text.layout(["A", "B"], font, justify=("BEGIN", minor)).bounds  # noqa
    assert get("FIRST")[3] == pytest.approx(asc)
    assert get("BEGIN")[3] == pytest.approx(0.0)
    assert (get("MIDDLE")[1] + get("MIDDLE")[3]) / 2 == pytest.approx(0.0)
    assert get("END")[1] == pytest.approx(0.0)


def test_right_to_left_reverses_the_characters():
    """leftToRight FALSE: characters advance right to left; BEGIN puts the right edge at 0."""
    placed = text.layout(["AB"], text._font(SANS), left_to_right=False)
    assert placed.glyphs == ("B", "A")
    assert placed.bounds[2] == pytest.approx(0.0)


def test_vertical_text_stacks_cells_of_one_em():
    placed = text.layout(["AB", "C"], text._font(SANS), horizontal=False, size=2.0,
                         spacing=1.5)
    assert placed.glyphs == ("A", "B", "C")
    # B is one cell (size) below A; column 2 is spacing·size to the right.
    assert placed.origins[1, 1] - placed.origins[0, 1] == pytest.approx(-2.0)
    assert_allclose(placed.line_boxes[:, 0], [0.0, 3.0])
    assert placed.bounds[3] == pytest.approx(0.0)       # BEGIN: top at y = 0


def test_length_and_max_extent_scale_the_line():
    """length stretches each line to exactly its value; maxExtent compresses longer lines."""
    font = text._font(SANS)
    placed = text.layout(["Hello", "Hi"], font, length=[7.0])
    assert placed.line_boxes[0, 2] - placed.line_boxes[0, 0] == pytest.approx(7.0)
    natural = advance("H") + advance("i")
    assert placed.line_boxes[1, 2] == pytest.approx(natural)
    placed = text.layout(["Hello", "Hi"], font, max_extent=1.0)
    widths = placed.line_boxes[:, 2] - placed.line_boxes[:, 0]
    assert_allclose(widths, [1.0, min(natural, 1.0)])
    b = mesh_bounds(sans(["I"], length=[3 * advance("I")]))
    assert b[2] - b[0] == pytest.approx(3 * (bbox("I")[2] - bbox("I")[0]))


def test_area_of_a_glyph_with_a_hole():
    """'O' is an outer contour with a hole: the mesh area equals the outline's exact area
    (AreaPen integrates the quadratic curves) within the flattening error."""
    glyphs = FONT.getGlyphSet()
    pen = AreaPen(glyphs)
    glyphs["O"].draw(pen)
    exact = abs(pen.value) / UPEM ** 2
    mesh = sans(["O"])
    p = mesh.positions[mesh.triangles]
    signed = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert (signed > 0).all()
    assert signed.sum() == pytest.approx(exact, rel=2e-3)


def test_texture_coordinates_one_unit_per_font_size():
    """s = (x − x0)/size, t = (y − y0)/size from the first string's justified origin."""
    mesh = sans(["I"], size=2.0, justify=("END",))
    p = mesh.positions[mesh.triangles][..., :2]
    assert_allclose(mesh.texcoords, (p - [-2.0 * advance("I"), 0.0]) / 2.0)


def test_faces_families_and_fallbacks():
    assert text.font_path(("SERIF",), "BOLD").name == "DejaVuSerif-Bold.ttf"
    assert text.font_path(("Times", "TYPEWRITER"), "ITALIC").name == "DejaVuSansMono-Oblique.ttf"
    assert text.font_path(("Nothing",)).name == "DejaVuSerif.ttf"          # default SERIF
    assert text.font_path(("SANS",), "BOLDITALIC").name == "DejaVuSans-BoldOblique.ttf"
    mono = text._font(text.font_path(("TYPEWRITER",)))
    assert mono.advance("i") == mono.advance("W")


def test_text_node_is_flat_two_sided_and_faces_plus_z():
    scene = x3dtrace.loads(x3d('<Shape><Text string=\'"Hi" "there"\'/></Shape>'))
    result = scene.render_result(16, 16)
    mesh = result.frame.mesh
    assert mesh.n_triangles > 0
    assert_allclose(mesh.positions[:, 2], 0.0)
    assert not result.frame.materials.solid[0]
    assert_allclose(mesh.normals.reshape(-1, 3)[:, 2], 1.0)


def test_rendered_middle_justified_i_is_centred_in_the_image():
    """'I' justified MIDDLE at x = 0, seen head-on: covered columns symmetric about the
    image centre (to a pixel), and its width is the glyph's (202/2048 em × size)."""
    scene = x3dtrace.loads(x3d(
        '<OrthoViewpoint fieldOfView="-1 -1 1 1" position="0 0.7 5"/>'
        '<Shape><Text string=\'"I"\'><FontStyle family=\'"SANS"\' size="1.4" '
        'justify=\'"MIDDLE" "FIRST"\'/></Text></Shape>'))
    alpha = scene.render_result(201, 201).alpha
    cols = np.flatnonzero(alpha.max(axis=0) > 0)
    assert cols[0] + cols[-1] == pytest.approx(200, abs=1)
    width = len(cols) * 2 / 201
    assert width == pytest.approx(1.4 * (bbox("I")[2] - bbox("I")[0]), abs=2 * 2 / 201)


def test_no_warnings_for_text():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x3dtrace.loads(x3d('<Shape><Text string=\'"a"\'><FontStyle family=\'"SANS"\' '
                           'style="BOLD" justify=\'"MIDDLE" "MIDDLE"\'/></Text></Shape>')
                       ).render(8, 8)


def test_bad_size_is_an_error():
    with pytest.raises(x3dtrace.X3DError, match="size"):
        x3dtrace.loads(x3d('<Shape><Text string=\'"a"\'><FontStyle size="0"/></Text></Shape>')
                       ).render(8, 8)
