"""Image error metrics on crafted arrays: every value below is counted by hand."""

import math

import numpy as np
import pytest

from x3dtrace.diagnostics import metrics


def image(h=4, w=5, value=100):
    return np.full((h, w, 3), value, np.uint8)


def test_identical_images():
    e = metrics.image_errors(image(), image(), tolerance=1)
    assert (e.pixels, e.max_abs, e.mean_abs, e.fraction_over) == (20, 0, 0.0, 0.0)
    assert e.psnr == math.inf


def test_levels_fraction_and_psnr():
    a, b = image(), image()
    b[0, 0] = (102, 100, 100)        # worst channel 2: over a tolerance of 1
    b[1, 1] = (99, 101, 100)         # worst channel 1: within it
    b[2, 2, 2] = 0                   # 100 levels in one channel
    e = metrics.image_errors(a, b, tolerance=1)
    assert e.max_abs == 100
    assert e.mean_abs == pytest.approx((2 + 1 + 1 + 100) / 60)
    assert e.fraction_over == pytest.approx(2 / 20)
    mse = (4 + 1 + 1 + 100 ** 2) / 60
    assert e.psnr == pytest.approx(10 * math.log10(255 ** 2 / mse))


def test_uint8_differences_do_not_wrap():
    e = metrics.image_errors(image(value=0), image(value=255))
    assert e.max_abs == 255 and e.mean_abs == 255.0


def test_coverage_mismatch_bool_and_fraction():
    a = np.zeros((2, 5), bool)
    b = a.copy()
    a[0, :2] = True                   # covered by ours only
    b[1, 4] = True                    # covered by the reference only
    assert metrics.coverage_mismatch(a, b) == pytest.approx(3 / 10)
    fa = np.array([[1.0, 0.5], [0.25, 0.0]])
    fb = np.array([[1.0, 0.75], [0.25, 1.0]])
    assert metrics.coverage_mismatch(fa, fb) == pytest.approx((0.25 + 1.0) / 4)
    with pytest.raises(ValueError):
        metrics.coverage_mismatch(fa, np.zeros((3, 2)))


def test_split_errors_keeps_silhouettes_out_of_shading():
    ours, ref = image(3, 4, 10), image(3, 4, 10)
    our_cover = np.zeros((3, 4), bool)
    ref_cover = np.zeros((3, 4), bool)
    our_cover[:, :2] = True
    ref_cover[:, :3] = True            # the reference also covers column 2
    ref[:, 2] = 200                    # … so there the images differ by 190 levels
    ours[0, 0] = 13                    # one shading error of 3 levels
    e = metrics.split_errors(ours, our_cover, ref, ref_cover)
    assert e.coverage_mismatch == pytest.approx(3 / 12)
    assert e.coverage_pixels == pytest.approx(3 / 12)
    assert e.shading.pixels == 6 and e.shading.max_abs == 3
    assert e.shading.fraction_over == pytest.approx(1 / 6)
    assert e.silhouette.pixels == 3 and e.silhouette.max_abs == 190
    assert e.whole.pixels == 12 and e.whole.max_abs == 190


def test_split_errors_partial_coverage_and_ids():
    ours, ref = image(1, 4, 50), image(1, 4, 50)
    our_cover = np.array([[1.0, 1.0, 0.5, 1.0]])
    ref_cover = np.array([[1.0, 1.0, 1.0, 1.0]])
    ours[0, 1] = 90                    # both cover it, but they see different shapes
    e = metrics.split_errors(ours, our_cover, ref, ref_cover,
                             our_id=np.array([[0, 1, 0, 0]]), ref_id=np.array([[0, 0, 0, 0]]))
    assert e.coverage_mismatch == pytest.approx(0.5 / 4)
    assert e.coverage_pixels == pytest.approx(1 / 4)
    assert e.shading.pixels == 2 and e.shading.max_abs == 0     # pixels 0 and 3
    assert e.silhouette.pixels == 2 and e.silhouette.max_abs == 40
    with pytest.raises(ValueError):
        metrics.split_errors(ours, our_cover[:, :3], ref, ref_cover)


def test_interior_erodes_borders_between_labels():
    labels = np.full((5, 7), -1)
    labels[:, :4] = 0
    labels[:, 4:] = 1
    inner = metrics.interior(labels, margin=1)
    # the image border counts as background; columns 3 and 4 touch the other label
    expect = np.zeros((5, 7), bool)
    expect[1:4, 1:3] = True
    expect[1:4, 5] = True
    assert np.array_equal(inner, expect)
    assert not metrics.interior(np.full((3, 3), -1)).any()
