"""4×4 transforms, axis-angle rotations, and the normal matrix.

Conventions (the only place they are stated):

* column vectors: ``p_world = world_from_local @ p_local``; names read right
  to left (``world_from_local = world_from_parent @ parent_from_local``);
* right-handed rotations about a unit axis; a zero axis is the identity;
* X3D Transform: ``P' = T·C·R·SR·S·SR⁻¹·C⁻¹·P`` (ISO/IEC 19775-1, 10.4.4).

All values are float64.
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.eye(4)
IDENTITY.flags.writeable = False


def rotation_matrix(rotation) -> np.ndarray:
    """(4,) axis-angle ``(x, y, z, angle)`` → (3, 3) rotation (Rodrigues)."""
    axis = np.asarray(rotation[:3], dtype=np.float64)
    angle = float(rotation[3])
    length = float(np.linalg.norm(axis))
    if length == 0.0 or not np.isfinite(length) or angle == 0.0:
        return np.eye(3)
    k = axis / length
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.cos(angle) * np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * np.outer(k, k)


def translation_matrix(offset) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = offset
    return m


def linear(m3: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = m3
    return m


def transform_matrix(translation, rotation, scale, scale_orientation, center) -> np.ndarray:
    """The X3D Transform node's ``parent_from_local`` (4, 4) matrix."""
    c = translation_matrix(center)
    c_inv = translation_matrix(-np.asarray(center, dtype=np.float64))
    sr = rotation_matrix(scale_orientation)
    m3 = rotation_matrix(rotation) @ sr @ np.diag(np.asarray(scale, dtype=np.float64)) @ sr.T
    return translation_matrix(translation) @ c @ linear(m3) @ c_inv


def cofactor(m3: np.ndarray) -> np.ndarray:
    """Cofactor matrix of a (3, 3) matrix: ``det(M)·M⁻ᵀ`` where M is invertible.

    Rows are the cross products of M's rows; it exists for singular M too.
    """
    r0, r1, r2 = m3
    return np.array([np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)])


def normal_matrix(m3: np.ndarray) -> np.ndarray:
    """(3, 3) matrix taking local normals to world normals (not normalised).

    It is the inverse-transpose up to a positive factor: ``sign(det)·cofactor``,
    so outward normals stay outward under mirroring, and a singular matrix
    (a scale of 0) still maps the surviving normals without NaN.
    """
    det = float(np.linalg.det(m3))
    return cofactor(m3) * (-1.0 if det < 0 else 1.0)


def apply_points(m4: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 3) points through a (4, 4) affine matrix."""
    return points @ m4[:3, :3].T + m4[:3, 3]


def apply_vectors(m3: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(..., 3) vectors through a (3, 3) matrix."""
    return vectors @ m3.T


def unitize(vectors: np.ndarray, fallback=None) -> np.ndarray:
    """Normalise (..., 3) vectors; zero or non-finite ones become ``fallback``.

    ``fallback`` is a broadcastable (..., 3) array (default: zeros).  Never NaN.
    """
    length = np.sqrt(np.einsum("...i,...i->...", vectors, vectors))
    good = (length > 0) & np.isfinite(length)
    out = np.divide(vectors, length[..., None], out=np.zeros_like(vectors),
                    where=good[..., None])
    if fallback is not None:
        out = np.where(good[..., None], out, fallback)
    return out
