"""The bound viewpoint as a camera, and the primary rays through pixel centres.

Conventions (X3D-NOTES section 4): the unrotated camera looks along −Z with
+Y up; ``fieldOfView`` spans the smaller image side; pixel (0, 0) is the
top-left one, and with one sample a ray passes through each pixel's centre.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from x3dtrace.frame.kernels import _perspective_directions
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import X3DError


@dataclasses.dataclass(frozen=True)
class Camera:
    """A pinhole (``ortho is None``) or orthographic camera in world space.

    position : (3,) float64
    basis    : (3, 3) float64, columns = right, up, backward (unit, world)
    fov      : minimum view angle in radians (perspective)
    ortho    : (4,) float64 ``minX, minY, maxX, maxY`` (OrthoViewpoint) or None
    near, far: clipping distances along the view axis (far = inf for none)
    """

    position: np.ndarray
    basis: np.ndarray
    fov: float = math.pi / 4
    ortho: np.ndarray | None = None
    near: float = 0.125
    far: float = math.inf

    @property
    def forward(self) -> np.ndarray:
        return -self.basis[:, 2]

    def straightened(self) -> "Camera":
        """The same camera with its roll removed: right vector horizontal (⊥ +Y).

        This is X_ITE's StraightenHorizon browser option (on by default there),
        not part of the standard; looking straight up or down keeps the basis.
        """
        forward = self.forward
        right = np.cross(forward, np.array([0.0, 1.0, 0.0]))
        norm = float(np.linalg.norm(right))
        if norm < 1e-9:
            return self
        right /= norm
        up = np.cross(right, forward)
        return dataclasses.replace(self, basis=np.stack([right, up, -forward], axis=1))

    def half_extents(self, width: int, height: int) -> tuple[float, float]:
        """Half the image plane's width and height at distance 1 (perspective)
        or in world units (orthographic); the smaller side gets ``fov``."""
        if self.ortho is not None:
            min_x, min_y, max_x, max_y = self.ortho
            hx, hy = (max_x - min_x) / 2, (max_y - min_y) / 2
            aspect = width / height
            if hx / hy < aspect:
                hx = hy * aspect
            else:
                hy = hx / aspect
            return hx, hy
        t = math.tan(self.fov / 2)
        if width >= height:
            return t * width / height, t
        return t, t * height / width

    def ortho_center(self) -> tuple[float, float]:
        if self.ortho is None:
            return 0.0, 0.0
        min_x, min_y, max_x, max_y = self.ortho
        return (min_x + max_x) / 2, (min_y + max_y) / 2

    def pixels_per_unit(self, width: int, height: int, distance: float) -> float:
        """How many pixels one world unit spans at ``distance`` along the view axis."""
        hx, hy = self.half_extents(width, height)
        scale = hy if self.ortho is not None else hy * max(distance, 1e-300)
        return (height / 2) / scale

    def primary(self, px: np.ndarray, py: np.ndarray, width: int, height: int):
        """Primary rays through image points ``(px, py)`` in pixel units (x right, y down).

        px, py : (n,) float64 — e.g. ``i + 0.5`` for pixel centres.
        Returns ``(origins, directions)``: origins (n, 3) float64 world, or None
        when every ray starts at the eye (perspective); directions (n, 3)
        float64, *not* unit: scaled so that d·forward = 1, which makes the hit
        distance t the depth along the view axis, so the near and far planes
        are t bounds (:attr:`near`, :attr:`far`).
        """
        hx, hy = self.half_extents(width, height)
        sx = (2.0 * px / width - 1.0) * hx
        sy = (1.0 - 2.0 * py / height) * hy
        right, up, back = self.basis[:, 0], self.basis[:, 1], self.basis[:, 2]
        if self.ortho is not None:
            cx, cy = self.ortho_center()
            origins = (self.position + np.multiply.outer(sx + cx, right)
                       + np.multiply.outer(sy + cy, up))
            return origins, np.broadcast_to(-back, origins.shape)
        directions = np.multiply.outer(sx, right)
        directions += np.multiply.outer(sy, up)
        directions -= back
        return None, directions

    def primary_rows(self, row0: int, row1: int, width: int, height: int,
                     offsets: np.ndarray):
        """Primary rays of image rows ``row0:row1``, every column, every sample.

        offsets : (s, 2) sub-pixel sample positions in [0, 1)².
        Returns ``(origins, directions)`` as :meth:`primary`, ordered (row,
        column, sample), with directions in **float32**: this is the batch
        handed to Embree, built in its precision in one pass (the hit points
        are rebuilt in float64 from these same directions, so they agree).
        """
        hx, hy = self.half_extents(width, height)
        sx = ((2.0 * (np.arange(width)[:, None] + offsets[None, :, 0]) / width - 1.0)
              * hx).astype(np.float32)                                    # (w, s)
        sy = ((1.0 - 2.0 * (np.arange(row0, row1)[:, None] + offsets[None, :, 1]) / height)
              * hy).astype(np.float32)                                    # (rows, s)
        right, up, back = (self.basis[:, k].astype(np.float32) for k in range(3))
        rows, cols, spp = row1 - row0, width, len(offsets)
        directions = np.empty((rows, cols, spp, 3), np.float32)
        if self.ortho is not None:
            directions[...] = -back
            cx, cy = self.ortho_center()
            o = np.empty((rows, cols, spp, 3))
            for k in range(3):
                o[..., k] = (self.position[k] + (sx[None] + cx) * right[k]
                             + (sy[:, None] + cy) * up[k])
            return o.reshape(-1, 3), directions.reshape(-1, 3)
        _perspective_directions(sx, sy, right, up, back, directions)
        return None, directions.reshape(-1, 3)

    def project(self, points: np.ndarray, width: int, height: int):
        """World points (n, 3) → (px, py, depth) (n,) float64: image position in pixel
        units (x right, y down, as :meth:`primary` takes them) and depth along the
        view axis (the t of :meth:`primary`'s rays).  Points behind the eye get depth ≤ 0."""
        rel = points - self.position
        x = rel @ self.basis[:, 0]
        y = rel @ self.basis[:, 1]
        depth = -(rel @ self.basis[:, 2])
        hx, hy = self.half_extents(width, height)
        if self.ortho is not None:
            cx, cy = self.ortho_center()
            sx, sy = (x - cx) / hx, (y - cy) / hy
        else:
            safe = np.where(depth > 0, depth, np.inf)
            sx, sy = x / (safe * hx), y / (safe * hy)
        return (sx + 1.0) * width / 2.0, (1.0 - sy) * height / 2.0, depth

    def rays(self, px: np.ndarray, py: np.ndarray, width: int, height: int):
        """Unit rays: ``(origins (n, 3) float64, directions (n, 3) unit float64)``."""
        origins, directions = self.primary(px, py, width, height)
        length = np.sqrt(np.einsum("ij,ij->i", directions, directions))
        if origins is None:
            origins = np.broadcast_to(self.position, directions.shape)
        return origins, directions / length[:, None]


def axis_angle(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(3, 3) rotation → X3D axis-angle ``(x, y, z, angle)``, unit axis, angle in [0, π]
    (the identity is ``(0, 0, 1, 0)``, X3D's default orientation)."""
    r = np.asarray(rotation, float)
    cos = float(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    angle = math.acos(cos)
    if angle < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    if math.pi - angle < 1e-6:
        # A half turn: R = 2kkᵀ − I, so k is the largest column of R + I, normalised.
        m = r + np.eye(3)
        k = m[:, int(np.argmax(np.linalg.norm(m, axis=0)))]
    else:
        k = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    k = k / np.linalg.norm(k)
    return (float(k[0]), float(k[1]), float(k[2]), angle)


def override_pose(position: np.ndarray, basis: np.ndarray, override,
                  label: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The eye (3,) and unit basis (3, 3) (columns right, up, backward) after
    ``override`` (a :class:`x3dtrace.options.CameraOverride`: its ``position``,
    ``orientation`` and ``look_at``, in world coordinates) replaces or turns the
    viewpoint's ``position`` and ``basis``; the rules are CameraOverride's.

    look_at: forward f = unit(target − eye); up u0 = the viewpoint's up, or its old
    forward when |f × u0| < 1e-9 (looking straight along the up); right = unit(f × u0),
    up = right × f.  A target at the eye is an X3DError naming ``label``.
    """
    eye = np.asarray(position, float)
    if override.position is not None:
        eye = np.array(override.position, float)
    if override.orientation is not None:
        basis = tf.rotation_matrix(override.orientation)
    if override.look_at is not None:
        forward = np.array(override.look_at, float) - eye
        length = float(np.linalg.norm(forward))
        if not length > 0:
            raise X3DError("--look-at is the camera's position: it names no direction",
                           None, label)
        forward /= length
        right = np.cross(forward, basis[:, 1])
        if np.linalg.norm(right) < 1e-9:                 # looking along the old up
            right = np.cross(forward, -basis[:, 2])
        right /= np.linalg.norm(right)
        basis = np.stack([right, np.cross(right, forward), -forward], axis=1)
    return eye, basis


@dataclasses.dataclass(frozen=True)
class ViewpointInfo:
    """One bindable viewpoint of a scene, as :attr:`x3dtrace.Scene.viewpoints` lists it.

    index : its place from 0 in traversal (document) order, which ``viewpoint=`` and
    ``--viewpoint`` accept; type : "Viewpoint" or "OrthoViewpoint"; def_name,
    description : "" when absent; position (3,), orientation (4,) axis-angle,
    field_of_view (a float, or OrthoViewpoint's 4 numbers) : the field values at the
    time asked for, in the viewpoint's own coordinates; world_position,
    world_orientation : the same pose in world coordinates (its Transforms applied; the
    frame the camera overrides use); bound : the one rendered by default (the first);
    file, line : where it is declared.
    """

    index: int
    type: str
    def_name: str
    description: str
    position: tuple[float, ...]
    orientation: tuple[float, ...]
    field_of_view: float | tuple[float, ...]
    world_position: tuple[float, ...]
    world_orientation: tuple[float, ...]
    bound: bool
    file: str
    line: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def validate_fov(fov: float, loc, label) -> float:
    if not (0.0 < fov < math.pi):
        raise X3DError(f"fieldOfView must be in (0, π), got {fov:g}", loc, label, "fieldOfView")
    return fov
