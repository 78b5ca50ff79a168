"""Compiled kernels of the frame stage (:mod:`x3dtrace.kernel`): primary ray directions."""

from __future__ import annotations

from x3dtrace.kernel import kernel


@kernel("f4[:,:] f4[:,:] f4[:] f4[:] f4[:] f4[:,:,:,:]", writes="out")
def _perspective_directions(sx, sy, right, up, back, out):  # pragma: no cover (compiled)
    """out[r, c, k] = sx[c, k]·right + (sy[r, k]·up − back), each operation in float32
    (the numpy expression it replaces, rounded the same way, in one pass).

    sx (w, s), sy (rows, s), right, up, back (3,) float32; out (rows, w, s, 3) float32.
    """
    for r in range(out.shape[0]):
        for c in range(out.shape[1]):
            for k in range(out.shape[2]):
                x = sx[c, k]
                y = sy[r, k]
                for a in range(3):
                    out[r, c, k, a] = x * right[a] + (y * up[a] - back[a])
