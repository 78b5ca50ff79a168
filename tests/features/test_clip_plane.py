"""ClipPlane (ISO/IEC 19775-1 11.4.1): geometry in the plane's group with
a·x + b·y + c·z + d < 0 is not drawn and casts no shadow.  Reference: the exact
ray–plane geometry of a Box's front face, computed here per pixel."""

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d

SIZE = 64
EYE_Z = 5.0


def expected_cover(cut_y: float, shift_y: float = 0.0):
    """(covered, decided) per pixel for a 2×2×2 Box (moved up by shift_y) whose part
    above world y = cut_y is clipped: a pixel is covered iff its ray meets the front
    face (z = 1) below the cut.  ``decided`` leaves out pixels within 1e-3 of an edge."""
    half = np.tan(np.pi / 8)                       # fieldOfView π/4 on a square image
    centres = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1
    x = centres[None, :] * half * (EYE_Z - 1)
    y = -centres[:, None] * half * (EYE_Z - 1)
    inside = (np.abs(x) < 1) & (np.abs(y - shift_y) < 1)
    covered = inside & (y < cut_y)
    margin = (np.abs(np.abs(x) - 1) < 1e-3) | (np.abs(np.abs(y - shift_y) - 1) < 1e-3) | \
        (np.abs(y - cut_y) < 1e-3)
    return covered, ~margin


def render(body):
    return x3dtrace.loads(x3d(f'<Viewpoint position="0 0 {EYE_Z}"/>{body}')).render(SIZE, SIZE)


@pytest.mark.parametrize("shift", [0.0, 0.25])
def test_box_cut_by_a_plane(shift):
    image = render(f'<Transform translation="0 {shift} 0"><ClipPlane plane="0 -1 0 0.5"/>'
                   '<Shape><Box/><Appearance><Material/></Appearance></Shape></Transform>')
    covered, decided = expected_cover(0.5 + shift, shift)
    got = image.max(axis=-1) > 0
    assert covered.any() and (decided & ~covered).any()
    assert np.array_equal(got[decided], covered[decided])


def test_plane_clips_its_group_only_and_can_be_disabled():
    box = '<Shape><Box/><Appearance><Material/></Appearance></Shape>'
    both = render(f'<Group><ClipPlane plane="0 -1 0 0.5"/></Group>{box}')
    assert (both.max(axis=-1) > 0).sum() == (render(box).max(axis=-1) > 0).sum()
    off = render(f'<ClipPlane enabled="false" plane="0 -1 0 0.5"/>{box}')
    assert np.array_equal(off, render(box))


def test_clipped_geometry_casts_no_shadow():
    """An occluder clipped away entirely leaves no trace: no pixels, no shadow; the
    image equals the scene without it (and differs from the unclipped one)."""
    floor = ('<Transform translation="0 -1 0"><Shape><Box size="10 0.1 10"/>'
             '<Appearance><Material/></Appearance></Shape></Transform>')
    occluder = ('<Transform translation="0 1 0"><ClipPlane plane="0 -1 0 -0.5"/>'
                '<Shape><Box size="1 0.2 1"/><Appearance><Material/></Appearance></Shape>'
                '</Transform>')
    setup = ('<NavigationInfo headlight="false"/>'
             '<DirectionalLight direction="0.3 -1 0" shadows="true"/>'
             '<Viewpoint position="0 3 6" orientation="1 0 0 -0.6"/>')
    def image(body):
        return x3dtrace.loads(x3d(setup + body, version="4.0")).render(SIZE, SIZE)
    clipped = image(floor + occluder)
    assert np.array_equal(clipped, image(floor))
    assert not np.array_equal(image(floor + occluder.replace(
        '<ClipPlane plane="0 -1 0 -0.5"/>', '')), image(floor))
