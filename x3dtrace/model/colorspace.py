"""sRGB ↔ linear (IEC 61966-2-1), for PhysicalMaterial's linear workflow.

Material and UnlitMaterial shade raw file values, as X3D browsers do
(X3D-NOTES 7); PhysicalMaterial shades in linear light (glTF 2.0): its
colour textures are decoded from sRGB, its factors are linear, and its lit
colour is encoded back to sRGB before compositing.  Arrays of any shape,
float64; values below 0 are treated as 0, values above 1 follow the curve.
"""

from __future__ import annotations

import numpy as np


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.maximum(np.asarray(c, dtype=np.float64), 0.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.maximum(np.asarray(c, dtype=np.float64), 0.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
