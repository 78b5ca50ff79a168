"""Colour of rays that hit nothing: the bound Background's sky and ground
gradients (X3D-NOTES section 4) with its panorama cube in front of them, or
black without a Background.

The panorama (``frontUrl``… of Background, ``frontTexture``… of
TextureBackground) lies on a cube at infinity around the viewer, in the
Background's frame.  Each image is seen upright from the centre: front at −Z
with +X to the right, back at +Z with −X to the right, left at −X with +Z to
the left, right at +X with +Z to the right; the top image (+Y) has its top
edge towards +Z (the back), the bottom image (−Y) towards −Z (the front), as
ISO/IEC 19775-1 24.2.1 and X_ITE's X3DBackgroundNode place them.  Image alpha
lets the gradients show through.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.frame.types import Background


def _gradient(angles: np.ndarray, colors: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Piecewise-linear colour through (0, colors[0]), (angles[k], colors[k+1])."""
    if len(colors) == 1:
        return np.broadcast_to(colors[0], (len(theta), 3)).copy()
    knots = np.concatenate([[0.0], angles])
    return np.stack([np.interp(theta, knots, colors[:, c]) for c in range(3)], axis=1)


def _panorama_st(d: np.ndarray):
    """Face index (n,) int64 (PANORAMA_FACES order), texture coordinates (n, 2) and the
    major axis component |d_major| (n,) of unit directions ``d`` (n, 3) in the
    Background's frame."""
    axis = np.argmax(np.abs(d), axis=1)
    major = np.take_along_axis(d, axis[:, None], axis=1)[:, 0]
    x, y, z = (d / np.abs(major)[:, None]).T        # on the cube of half-size 1
    positive = major > 0
    face = np.where(axis == 2, np.where(positive, 1, 0),
                    np.where(axis == 0, np.where(positive, 3, 2), np.where(positive, 4, 5)))
    # (s, t) in [−1, 1] per face, then mapped to [0, 1].
    s = np.select([face == 0, face == 1, face == 2, face == 3], [x, -x, -z, z], x)
    t = np.select([face == 4, face == 5], [z, -z], y)
    return face, np.stack([(s + 1) / 2, (t + 1) / 2], axis=1), np.abs(major)


def _rgb_alpha(values: np.ndarray):
    """Texture samples (k, c) for c = 1…4 channels → (k, 3) colour and (k,) alpha."""
    channels = values.shape[1]
    rgb = np.repeat(values[:, :1], 3, axis=1) if channels <= 2 else values[:, :3]
    alpha = values[:, -1] if channels in (2, 4) else np.ones(len(values))
    return rgb, alpha


def background_color(bg: Background, directions: np.ndarray) -> np.ndarray:
    """(n, 3) float64 colours for unit world directions (n, 3)."""
    d = directions @ bg.world_from_background       # into the Background's frame
    color = _gradients(bg, d)
    if bg.faces:
        face, st, major = _panorama_st(d)
        for k, texture in enumerate(bg.faces):
            sel = np.nonzero(face == k)[0]
            if texture is None or len(sel) == 0:
                continue
            # One pixel's angle on the face: d(tan)/dθ = 1/cos², over a face 2 wide.
            footprint = bg.pixel_angle / (2.0 * major[sel] ** 2) if bg.pixel_angle > 0 \
                else None
            rgb, alpha = _rgb_alpha(texture.sample(st[sel], footprint))
            color[sel] = rgb * alpha[:, None] + color[sel] * (1.0 - alpha[:, None])
    return color


def _gradients(bg: Background, d: np.ndarray) -> np.ndarray:
    """(n, 3) sky and ground colours of directions ``d`` in the Background's frame."""
    y = np.clip(d[:, 1], -1.0, 1.0)
    color = _gradient(bg.sky_angle, bg.sky_color, np.arccos(y))
    if len(bg.ground_color):
        phi = np.arccos(-y)                           # 0 at the nadir
        last = bg.ground_angle[-1] if len(bg.ground_angle) else 0.0
        ground = (y < 0) & ((phi <= last) if len(bg.ground_angle) else (y < 0))
        if len(bg.ground_angle) == 0:
            ground = y < 0          # one ground colour covers the lower hemisphere
        if ground.any():
            color[ground] = _gradient(bg.ground_angle, bg.ground_color, phi[ground])
    return color
