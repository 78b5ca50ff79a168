"""Lines and points drawn over the traced image (issue 8): constant one-pixel
width, unlit colours (Color, else emissiveColor), hidden behind nearer surfaces."""

import numpy as np
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d

W = H = 101          # odd: pixel 50 is the centre row/column


def scene(z_line):
    return x3d(f"""<Viewpoint position="0 0 10"/><NavigationInfo headlight="false"/>
      <Shape><Box size="2 2 0.1"/><Appearance><Material diffuseColor="0 0 0"
        emissiveColor="0 0 1"/></Appearance></Shape>
      <Shape><LineSet vertexCount="2"><Coordinate point="-3 0 {z_line}  3 0 {z_line}"/>
        </LineSet><Appearance><Material emissiveColor="1 0.5 0"/></Appearance></Shape>
      <Shape><PointSet><Coordinate point="0 3 0"/><Color color="0 1 0"/></PointSet></Shape>""")


def test_line_in_front_is_drawn_one_pixel_wide():
    image = x3dtrace.loads(scene(1.0)).render(W, H)
    line = np.all(np.isclose(image, [1, 0.5, 0]), axis=-1)
    columns = line.sum(axis=0)
    # x = ±3 at depth 9 spans ±3/(9·tan(π/8))·50 ≈ ±40 px around column 50.
    assert (columns[12:-12] == 1).all() and columns[:8].sum() == 0
    assert line[:, 50].sum() == 1 and line[50, 50] | line[49, 50]


def test_line_behind_the_box_is_hidden_there():
    image = x3dtrace.loads(scene(-1.0)).render(W, H)
    line = np.all(np.isclose(image, [1, 0.5, 0]), axis=-1)
    box = np.all(np.isclose(image, [0, 0, 1]), axis=-1)
    assert not (line & box).any()
    assert box[50, 50] and line.sum() > 10        # visible beside the box only


def test_point_colour_from_color_node():
    image = x3dtrace.loads(scene(1.0)).render(W, H)
    green = np.argwhere(np.all(np.isclose(image, [0, 1, 0]), axis=-1))
    assert len(green) == 1
    # (0, 3, 0) at distance 10, fov π/4: 3/(10·tan(π/8)) of the half height above centre.
    expected_row = H / 2 - 3 / (10 * np.tan(np.pi / 8)) * H / 2
    assert abs(green[0][0] + 0.5 - expected_row) <= 1.0
    assert_allclose(green[0][1], 50)


def _line_pixels(appearance_extra, geometry):
    from tests.conftest import x3d as doc
    text = doc('<Viewpoint position="0 0 10"/><Shape><Appearance>'
               '<Material emissiveColor="1 1 1"/>' + appearance_extra + '</Appearance>'
               + geometry + '</Shape>', version="4.0")
    image = x3dtrace.loads(text).render(64, 64)
    return image[..., 0] > 0.5


def test_line_properties_width_in_pixels():
    line = ('<IndexedLineSet coordIndex="0 1 -1"><Coordinate point="-2 0.01 0 2 0.01 0"/>'
            '</IndexedLineSet>')
    thin = _line_pixels("", line)
    wide = _line_pixels('<LineProperties linewidthScaleFactor="5"/>', line)
    off = _line_pixels('<LineProperties applied="false" linewidthScaleFactor="5"/>', line)
    rows = lambda mask: np.flatnonzero(mask.any(axis=1))              # noqa: E731
    assert len(rows(thin)) == 1 and len(rows(wide)) == 5 and np.array_equal(off, thin)
    # 5 rows of the same line, each 2 pixels longer at both ends (square 5-pixel brush).
    assert wide.sum() == 5 * (thin.sum() + 4)


def test_point_properties_size_clamped_and_attenuated():
    point = '<PointSet><Coordinate point="0.01 0.01 0"/></PointSet>'
    assert _line_pixels("", point).sum() == 1
    big = _line_pixels('<PointProperties pointSizeScaleFactor="4" pointSizeMaxValue="10"/>',
                       point)
    assert big.sum() == 16
    # Clamped by pointSizeMaxValue (the default 1) and by attenuation 1 + 0.5·r (r = 10).
    assert _line_pixels('<PointProperties pointSizeScaleFactor="4"/>', point).sum() == 1
    far = _line_pixels('<PointProperties pointSizeScaleFactor="12" pointSizeMaxValue="20" '
                       'attenuation="1 0.5 0"/>', point)
    assert far.sum() == 4                                             # 12 / 6 = 2 pixels
