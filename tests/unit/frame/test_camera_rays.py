"""Primary ray directions: the compiled fill equals the numpy float32 expression."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from x3dtrace.frame.camera import Camera
from x3dtrace.render import sample_offsets


def numpy_directions(cam, row0, row1, width, height, offsets):
    """The reference: sx·right + (sy·up − back), each numpy operation in float32."""
    hx, hy = cam.half_extents(width, height)
    sx = ((2.0 * (np.arange(width)[:, None] + offsets[None, :, 0]) / width - 1.0)
          * hx).astype(np.float32)
    sy = ((1.0 - 2.0 * (np.arange(row0, row1)[:, None] + offsets[None, :, 1]) / height)
          * hy).astype(np.float32)
    right, up, back = (cam.basis[:, k].astype(np.float32) for k in range(3))
    d = np.empty((row1 - row0, width, len(offsets), 3), np.float32)
    for k in range(3):
        np.multiply(sx[None], right[k], out=d[..., k])
        d[..., k] += sy[:, None] * up[k] - back[k]
    return d.reshape(-1, 3)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), width=st.integers(1, 64), height=st.integers(1, 64),
       spp=st.sampled_from([1, 2, 4, 5, 9]))
def test_primary_rows_match_the_numpy_expression_bit_for_bit(seed, width, height, spp):
    rng = np.random.default_rng(seed)
    basis, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    cam = Camera(position=rng.normal(size=3) * 1e3, basis=basis,
                 fov=float(rng.uniform(0.05, 3.0)), ortho=None, near=0.1, far=np.inf)
    row0 = int(rng.integers(0, height))
    row1 = int(rng.integers(row0 + 1, height + 1))
    offsets = sample_offsets(spp)
    origins, directions = cam.primary_rows(row0, row1, width, height, offsets)
    assert origins is None and directions.dtype == np.float32
    np.testing.assert_array_equal(directions,
                                  numpy_directions(cam, row0, row1, width, height, offsets))
