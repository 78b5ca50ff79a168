"""The X3D interpolators (ISO/IEC 19775-1 clause 19) as pure functions.

Each interpolator takes its node's field values (``key``, ``keyValue`` and,
for splines, ``keyVelocity``/``closed``/``normalizeVelocity``) plus a
``set_fraction`` value and returns the ``value_changed`` value.  Nothing here
knows about nodes, routes or files: the caller validates the fields once with
:func:`check_keys` (which raises :class:`~x3dtrace.model.errors.GeometryError` naming
the field) and turns the error into an :class:`~x3dtrace.model.errors.X3DError` with
the file location.

Conventions
-----------
* All arithmetic is numpy float64.  ``key`` is a sequence of N floats;
  ``keyValue`` is a sequence of field values, as an (M,) array for SFFloat /
  SFBool / SFInt32 values or an (M, d) array for vectors (a flat list of
  M·d floats is accepted too and reshaped).
* ``fraction`` is a Python float, or any array of fractions: the result then
  gets the fraction array's shape prepended (e.g. (F, 3) for F fractions of a
  PositionInterpolator).  A scalar fraction gives a float (scalar nodes) or
  a (d,) / (m, d) array.
* No keys means "no event": every interpolator returns ``None``.
* Key search (:func:`find_segment`): f <= key[0] gives keyValue[0];
  f >= key[-1] gives keyValue[-1]; a single key always gives its value;
  otherwise the interval key[i] <= f < key[i+1] is found with an upper-bound
  search (``np.searchsorted(side='right')``, as X_ITE), so duplicated keys make
  a step and *at exactly a duplicated key the later value wins* (except at
  the very first key, where the standard's f <= key[0] rule gives
  keyValue[0]).
* Interpolators do not check that keys are non-decreasing (that is
  :func:`check_keys`' job, done once at load), but they do check there are
  enough values and ignore surplus ones (the standard leaves a count mismatch
  undefined; X_ITE pads, Castle emits nothing; we reject too few values and
  ignore extra ones, which :func:`check_keys` reports as warnings).

Decisions where the standard is open (see X3D-NOTES.md section 6)
------------------------------------------------------------------
* ColorInterpolator: linear in HSV, the hue taking the shorter way round the
  colour circle; exactly complementary hues (half a turn apart, undefined in
  the standard) go the direct way, numerically from the first hue to the
  second, as X_ITE does.  A grey (saturation 0, including black) has no hue:
  it borrows the other colour's hue, so red -> grey only desaturates (X_ITE).
* OrientationInterpolator: quaternion slerp on the shortest arc (q1 negated
  when q0·q1 < 0); exactly opposite orientations (undefined) come out of the
  same formula, which stays well conditioned.  Output is (x, y, z, angle) with
  a unit axis and angle in [0, π]; a zero rotation is (0, 0, 1, 0).  A
  keyValue with a zero-length axis is the identity rotation.
* NormalInterpolator: great-circle slerp per vector (Castle only lerps);
  antipodal pairs (undefined) turn about an arbitrary fixed perpendicular.
* Spline interpolators: the standard's Hermite form with the F± key-spacing
  factors exactly as the notes' section 6.2 (X_ITE, X3DOM, FreeWRL), the
  F± factors also scaling author-given keyVelocity (X_ITE).  ``closed`` is
  used only when keyValue[0] == keyValue[N-1] exactly and keyVelocity is
  empty.  Two keyVelocity values give the two end tangents only and interior
  tangents stay Catmull-Rom (the standard; X_ITE instead pads with zeros).
  Any other keyVelocity count than 0, 2 or N is rejected.
  ``simplified=True`` drops the F± factors, which is the course seed's form.
* SquadOrientationInterpolator: Shoemake's squad on hemisphere-aligned
  quaternions, shortest-arc slerps throughout (X_ITE); ``normalizeVelocity``
  has no effect (X_ITE ignores it too).
* EaseInEaseOut: emits u' without mapping it back into the key interval
  (X_ITE, FreeWRL); ``map_to_keys=True`` gives k_i + u'(k_i+1 - k_i).

Why one module of this size: every interpolator shares the key search, the
key checks and the spline machinery (Hermite with F± factors, velocities),
and each kind is a few lines on top of them; the docstring above is their
one shared contract.
"""

from __future__ import annotations

import numpy as np

from x3dtrace.model.errors import GeometryError

__all__ = [
    "check_keys", "find_segment",
    "scalar_interpolator", "position_interpolator", "position2d_interpolator",
    "coordinate_interpolator", "coordinate2d_interpolator",
    "color_interpolator", "orientation_interpolator", "normal_interpolator",
    "spline_tangents", "spline_position_interpolator",
    "spline_position2d_interpolator", "spline_scalar_interpolator",
    "squad_orientation_interpolator", "ease_in_ease_out",
    "boolean_sequencer", "integer_sequencer",
    "rgb_to_hsv", "hsv_to_rgb",
    "axis_angle_to_quat", "quat_to_axis_angle", "quat_multiply", "quat_slerp",
]

# Below this angle (radians between unit vectors / on the quaternion sphere)
# slerp falls back to normalised lerp: the error is O(angle²), far below 1e-12.
_TINY_ANGLE = 1e-6


# --------------------------------------------------------------------------
# validation and key search


def _as_keys(key) -> np.ndarray:
    k = np.asarray(key, dtype=np.float64)
    if k.ndim != 1:
        k = k.reshape(-1)
    return k


def _count(key_value) -> int:
    """Number of field values in keyValue (its length along axis 0)."""
    if key_value is None:
        return 0
    return len(key_value)


def check_keys(key, key_value, per_key: int | None = 1) -> list[str]:
    """Validate an interpolator's ``key`` and ``keyValue``; return warnings.

    key        : sequence of N floats (MFFloat).
    key_value  : sequence of M field values (len() = M; an (M,) or (M, d) array).
    per_key    : values each key takes (1 for all single-value nodes); ``None``
                 for the multi-value nodes (Coordinate, Coordinate2D, Normal
                 interpolators), where m = M // N values go with each key.

    Raises ``GeometryError("key", ...)`` when a key is not finite or keys
    decrease, and ``GeometryError("keyValue", ...)`` when there are fewer
    values than the keys need.  Returns a list of warning strings (empty when
    all is well), e.g. for surplus values, which the interpolators ignore.
    """
    k = _as_keys(key)
    n = k.size
    m_total = _count(key_value)
    warnings: list[str] = []
    if not np.all(np.isfinite(k)):
        bad = int(np.flatnonzero(~np.isfinite(k))[0])
        raise GeometryError("key", f"key[{bad}] is {k[bad]!r}, not a finite number")
    if n > 1:
        d = np.diff(k)
        if np.any(d < 0):
            i = int(np.flatnonzero(d < 0)[0]) + 1
            raise GeometryError(
                "key", f"keys must be non-decreasing, but key[{i}] = {k[i]:g} "
                       f"follows key[{i - 1}] = {k[i - 1]:g}")
    if n == 0:
        if m_total:
            warnings.append(f"keyValue has {m_total} values but key is empty: "
                            "the interpolator sends no events")
        return warnings
    if per_key is None:
        per = m_total // n
        if per == 0:
            raise GeometryError(
                "keyValue", f"{m_total} values for {n} keys: each key needs at least one value")
        extra = m_total - per * n
        if extra:
            warnings.append(
                f"keyValue has {m_total} values for {n} keys, not a multiple of {n}: "
                f"using {per} per key, the last {extra} are ignored")
        return warnings
    need = n * per_key
    if m_total < need:
        raise GeometryError(
            "keyValue", f"{m_total} values for {n} keys (need {need})")
    if m_total > need:
        warnings.append(f"keyValue has {m_total} values for {n} keys (need {need}): "
                        f"the last {m_total - need} are ignored")
    return warnings


def _values(key_value, n: int, dim: int | None, per_key: int | None = 1,
            dtype=np.float64) -> np.ndarray:
    """keyValue as an array (n, per, dim) / (n, per) trimmed to what n keys use.

    ``dim`` None means scalar values.  ``per_key`` None infers m = M // n.
    Raises GeometryError("keyValue") for too few values.
    """
    v = np.asarray(key_value if key_value is not None else [], dtype=dtype)
    if dim is None:
        v = v.reshape(-1)
    else:
        v = v.reshape(-1, dim)
    m_total = v.shape[0]
    per = (m_total // n) if per_key is None else per_key
    if per == 0 or m_total < n * per:
        raise GeometryError("keyValue", f"{m_total} values for {n} keys "
                                        f"(need {n * max(per, 1)})")
    v = v[: n * per]
    return v.reshape((n, per) + v.shape[1:])


def find_segment(key, fraction, *, interval: bool = False):
    """Locate fractions in the key list.

    key      : (N,) float64, non-decreasing, N >= 1.
    fraction : float or array of any shape.
    Returns ``(i0, i1, u)``: int64 arrays and a float64 array of fraction's
    shape, with value = interpolation between keyValue[i0] and keyValue[i1]
    at weight u in [0, 1).  Clamped cases (f <= key[0], f >= key[-1], a single
    key) return i0 == i1 and u == 0, so any interpolation formula yields the
    key value exactly.  With ``interval=True`` (for EaseInEaseOut, whose output
    is the weight itself) the clamped cases are instead (0, 1, 0) and
    (N-2, N-1, 1), as X_ITE.  The search is upper-bound (``side='right'``): at
    a duplicated key the later value wins.
    """
    k = _as_keys(key)
    f = np.asarray(fraction, dtype=np.float64)
    n = k.size
    if n == 0:
        raise ValueError("find_segment needs at least one key")
    if n == 1:
        z = np.zeros(f.shape, dtype=np.int64)
        return z, z.copy(), np.zeros(f.shape)
    j = np.searchsorted(k, f, side="right")          # first key > f
    low = f <= k[0]
    high = j >= n                                     # f >= k[-1] (or NaN)
    inner = ~(low | high)
    if interval:
        i1 = np.where(inner, j, np.where(high, n - 1, 1)).astype(np.int64)
        i0 = i1 - 1
    else:
        i1 = np.where(inner, j, np.where(high, n - 1, 0)).astype(np.int64)
        i0 = np.where(inner, j - 1, i1).astype(np.int64)
    denom = np.where(inner, k[i1] - k[i0], 1.0)       # > 0 where inner
    u = np.where(inner, (f - k[i0]) / denom, np.where(high & interval, 1.0, 0.0))
    return i0, i1, np.clip(u, 0.0, 1.0)


def _finish(result: np.ndarray, scalar_fraction: bool, scalar_value: bool):
    if scalar_fraction:
        return float(result) if scalar_value else result
    return result


# --------------------------------------------------------------------------
# linear interpolators


def _lerp_interpolator(key, key_value, fraction, dim, per_key):
    k = _as_keys(key)
    if k.size == 0:
        return None
    v = _values(key_value, k.size, dim, per_key)          # (n, per, [dim])
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f)
    a, b = v[i0], v[i1]                                     # f.shape + (per, [dim])
    uu = u.reshape(u.shape + (1,) * (a.ndim - u.ndim))
    return a + uu * (b - a), f.ndim == 0


def scalar_interpolator(key, key_value, fraction):
    """ScalarInterpolator: key (N,), keyValue (N,) -> float (or f.shape float64)."""
    out = _lerp_interpolator(key, key_value, fraction, None, 1)
    if out is None:
        return None
    r, sf = out
    return _finish(r[..., 0], sf, True)


def _vector_lerp(key, key_value, fraction, dim):
    out = _lerp_interpolator(key, key_value, fraction, dim, 1)
    if out is None:
        return None
    return out[0][..., 0, :]


def position_interpolator(key, key_value, fraction):
    """PositionInterpolator: keyValue (N, 3) -> (3,) float64 (f.shape + (3,))."""
    return _vector_lerp(key, key_value, fraction, 3)


def position2d_interpolator(key, key_value, fraction):
    """PositionInterpolator2D: keyValue (N, 2) -> (2,) float64 (f.shape + (2,))."""
    return _vector_lerp(key, key_value, fraction, 2)


def coordinate_interpolator(key, key_value, fraction):
    """CoordinateInterpolator: keyValue (N·m, 3) -> (m, 3) float64, m = M // N."""
    out = _lerp_interpolator(key, key_value, fraction, 3, None)
    return None if out is None else out[0]


def coordinate2d_interpolator(key, key_value, fraction):
    """CoordinateInterpolator2D: keyValue (N·m, 2) -> (m, 2) float64, m = M // N."""
    out = _lerp_interpolator(key, key_value, fraction, 2, None)
    return None if out is None else out[0]


# --------------------------------------------------------------------------
# colour


def rgb_to_hsv(rgb) -> np.ndarray:
    """RGB (..., 3) in [0, 1] -> HSV (..., 3) float64, hue in turns [0, 1).

    Greys (max == min, including black) get hue 0 and saturation 0.
    """
    c = np.asarray(rgb, dtype=np.float64)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    mx = np.max(c, axis=-1)
    mn = np.min(c, axis=-1)
    delta = mx - mn
    safe_d = np.where(delta > 0, delta, 1.0)
    hr = ((g - b) / safe_d) % 6.0
    hg = (b - r) / safe_d + 2.0
    hb = (r - g) / safe_d + 4.0
    h = np.where(mx == r, hr, np.where(mx == g, hg, hb)) / 6.0
    h = np.where(delta > 0, h % 1.0, 0.0)
    s = np.where(mx > 0, delta / np.where(mx > 0, mx, 1.0), 0.0)
    return np.stack([h, s, mx], axis=-1)


def hsv_to_rgb(hsv) -> np.ndarray:
    """HSV (..., 3), hue in turns (any real, taken mod 1) -> RGB (..., 3) float64."""
    c = np.asarray(hsv, dtype=np.float64)
    h, s, v = c[..., 0] % 1.0, c[..., 1], c[..., 2]
    h6 = h * 6.0
    sector = np.floor(h6).astype(np.int64) % 6
    fr = h6 - np.floor(h6)
    p = v * (1.0 - s)
    q = v * (1.0 - s * fr)
    t = v * (1.0 - s * (1.0 - fr))
    choices_r = [v, q, p, p, t, v]
    choices_g = [t, v, v, q, p, p]
    choices_b = [p, p, t, v, v, q]
    r = np.choose(sector, choices_r)
    g = np.choose(sector, choices_g)
    b = np.choose(sector, choices_b)
    return np.stack([r, g, b], axis=-1)


def _hsv_lerp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Interpolate HSV (..., 3) colours; hue the short way round (see module doc)."""
    ha, sa, va = a[..., 0], a[..., 1], a[..., 2]
    hb, sb, vb = b[..., 0], b[..., 1], b[..., 2]
    ha2 = np.where(sa == 0, hb, ha)
    hb2 = np.where(sb == 0, ha, hb)
    dh = hb2 - ha2
    dh = np.where(dh > 0.5, dh - 1.0, np.where(dh < -0.5, dh + 1.0, dh))
    h = (ha2 + u * dh) % 1.0
    return np.stack([h, sa + u * (sb - sa), va + u * (vb - va)], axis=-1)


def color_interpolator(key, key_value, fraction):
    """ColorInterpolator: keyValue (N, 3) RGB -> (3,) RGB float64, lerped in HSV."""
    k = _as_keys(key)
    if k.size == 0:
        return None
    v = _values(key_value, k.size, 3)[:, 0, :]
    hsv = rgb_to_hsv(v)
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f)
    out = hsv_to_rgb(_hsv_lerp(hsv[i0], hsv[i1], u))
    # Exact key values where no interpolation happens (avoids RGB->HSV->RGB rounding).
    exact = (u == 0)[..., None]
    return np.where(exact, v[i0], out)


# --------------------------------------------------------------------------
# quaternions (x, y, z, w), Hamilton product


def axis_angle_to_quat(rot) -> np.ndarray:
    """SFRotation (..., 4) = (x, y, z, angle) -> unit quaternion (..., 4) (x, y, z, w).

    The axis is normalised; a zero-length (or non-finite) axis gives the identity.
    """
    r = np.asarray(rot, dtype=np.float64)
    axis = r[..., :3]
    ang = r[..., 3]
    n = np.linalg.norm(axis, axis=-1)
    ok = (n > 0) & np.isfinite(n)
    unit = axis / np.where(ok, n, 1.0)[..., None]
    half = 0.5 * np.where(ok, ang, 0.0)
    q = np.concatenate([unit * np.sin(half)[..., None], np.cos(half)[..., None]], axis=-1)
    return np.where(ok[..., None], q, np.array([0.0, 0.0, 0.0, 1.0]))


def quat_to_axis_angle(q) -> np.ndarray:
    """Quaternion (..., 4) (x, y, z, w) -> SFRotation (..., 4), unit axis, angle in [0, π].

    The quaternion need not be normalised; a zero rotation gives (0, 0, 1, 0).
    """
    q = np.asarray(q, dtype=np.float64)
    q = q * np.where(q[..., 3] < 0, -1.0, 1.0)[..., None]
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1)
    w = q[..., 3]
    angle = 2.0 * np.arctan2(s, w)
    ok = s > 0
    axis = np.where(ok[..., None], v / np.where(ok, s, 1.0)[..., None],
                    np.array([0.0, 0.0, 1.0]))
    out = np.concatenate([axis, np.where(ok, angle, 0.0)[..., None]], axis=-1)
    return out + 0.0                                   # no negative zeros


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product a·b of quaternions (..., 4) (x, y, z, w) -> (..., 4) float64."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = (a[..., i] for i in range(4))
    bx, by, bz, bw = (b[..., i] for i in range(4))
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _sphere_slerp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Great-circle slerp of unit vectors a, b (..., d) at weights u (...)."""
    uu = np.asarray(u, dtype=np.float64)[..., None]
    # angle between a and b, accurate near 0 and near π
    theta = 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    th = theta[..., None]
    sin_t = np.sin(th)
    small = th < _TINY_ANGLE
    big = (np.pi - th) < _TINY_ANGLE
    regular = ~(small | big)
    safe_sin = np.where(regular, sin_t, 1.0)
    w0 = np.where(regular, np.sin((1.0 - uu) * th) / safe_sin, 1.0 - uu)
    w1 = np.where(regular, np.sin(uu * th) / safe_sin, uu)
    out = w0 * a + w1 * b
    if np.any(big):
        # (nearly) antipodal: rotate a towards a fixed perpendicular direction p,
        # through angle u·θ, along the great circle a -> p -> -a.
        d = a.shape[-1]
        e = np.zeros(d)
        e[0] = 1.0
        alt = np.zeros(d)
        alt[1 % d] = 1.0
        pick = np.where((np.abs(a[..., :1]) < 0.9), e, alt)
        p = pick - np.sum(pick * a, axis=-1, keepdims=True) * a
        p = _normalize(p)
        ang = uu * th
        anti = np.cos(ang) * a + np.sin(ang) * p
        out = np.where(big, anti, out)
    return _normalize(out)


def quat_slerp(q0, q1, u) -> np.ndarray:
    """Shortest-arc slerp of unit quaternions (..., 4) at weights u (...) -> (..., 4).

    q1 is negated where q0·q1 < 0, so the result follows the shorter of the
    two arcs between the rotations.  Near-identical inputs fall back to
    normalised lerp; the result is always a finite unit quaternion.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    sign = np.where(np.sum(q0 * q1, axis=-1) < 0, -1.0, 1.0)[..., None]
    return _sphere_slerp(q0, q1 * sign, u)


def orientation_interpolator(key, key_value, fraction):
    """OrientationInterpolator: keyValue (N, 4) SFRotation -> (4,) float64 (x, y, z, angle).

    Shortest-arc quaternion slerp; the output axis is a unit vector and the
    angle lies in [0, π] (a zero rotation is (0, 0, 1, 0)).
    """
    k = _as_keys(key)
    if k.size == 0:
        return None
    q = axis_angle_to_quat(_values(key_value, k.size, 4)[:, 0, :])
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f)
    return quat_to_axis_angle(quat_slerp(q[i0], q[i1], u))


def normal_interpolator(key, key_value, fraction):
    """NormalInterpolator: keyValue (N·m, 3) -> (m, 3) float64 unit normals.

    Each of the m vectors follows the great circle (slerp) between its key
    values, which are normalised first; zero-length vectors lerp and stay
    zero only if both ends are zero.
    """
    k = _as_keys(key)
    if k.size == 0:
        return None
    v = _values(key_value, k.size, 3, None)                 # (n, m, 3)
    norms = np.linalg.norm(v, axis=-1, keepdims=True)
    unit = v / np.where(norms > 0, norms, 1.0)
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f)
    a, b = unit[i0], unit[i1]                                # f.shape + (m, 3)
    uu = np.broadcast_to(u[..., None], a.shape[:-1])
    out = _sphere_slerp(a, b, uu)
    degenerate = ((norms[i0] == 0) | (norms[i1] == 0))
    if np.any(degenerate):
        lerp = _normalize(a + uu[..., None] * (b - a))
        out = np.where(degenerate, lerp, out)
    return out


# --------------------------------------------------------------------------
# splines


def spline_tangents(key, key_value, key_velocity=(), normalize_velocity: bool = False,
                    closed: bool = False, simplified: bool = False):
    """Hermite tangents of a spline interpolator (notes section 6.2).

    key          : (N,) float64.
    key_value    : (N, d) float64 (d = 1 for SplineScalarInterpolator).
    key_velocity : (0, d), (2, d) or (N, d); anything else raises
                   GeometryError("keyVelocity").
    Returns ``(T0, T1)``, both (N, d) float64: T0[i] the outgoing tangent at
    key i (F+_i·T_i), T1[i] the incoming one (F-_i·T_i).  ``simplified`` sets
    every F to 1 (the seed's form).  ``closed`` is honoured only when
    keyValue[0] == keyValue[N-1] and keyVelocity is empty.
    """
    k = _as_keys(key)
    v = np.asarray(key_value, dtype=np.float64)
    n, d = v.shape
    kv = np.asarray(key_velocity if key_velocity is not None else [], dtype=np.float64)
    kv = kv.reshape(-1, d) if kv.size else np.zeros((0, d))
    nkv = kv.shape[0]
    if nkv not in (0, 2, n):
        raise GeometryError("keyVelocity",
                            f"{nkv} velocities for {n} keys (give 0, 2 or {n})")
    if n < 2:
        z = np.zeros((n, d))
        return z, z.copy()
    closed_eff = bool(closed) and nkv == 0 and np.array_equal(v[0], v[-1])

    # T_i
    T = np.zeros((n, d))
    if nkv == n:
        T[:] = kv
    else:
        T[1:-1] = 0.5 * (v[2:] - v[:-2])
        if nkv == 2:
            T[0], T[-1] = kv[0], kv[1]
        elif closed_eff:
            T[0] = T[-1] = 0.5 * (v[1] - v[-2])
    if nkv and normalize_velocity:
        dtot = float(np.sum(np.linalg.norm(v[:-1] - v[1:], axis=-1)))
        given = np.arange(n) if nkv == n else np.array([0, n - 1])
        mag = np.linalg.norm(T[given], axis=-1, keepdims=True)
        T[given] = np.where(mag > 0, T[given] * dtot / np.where(mag > 0, mag, 1.0), 0.0)

    # F-_i, F+_i
    f_minus = np.ones(n)
    f_plus = np.ones(n)
    if not simplified:
        span = k[2:] - k[:-2]
        ok = span > 0
        safe = np.where(ok, span, 1.0)
        f_minus[1:-1] = np.where(ok, 2.0 * (k[2:] - k[1:-1]) / safe, 1.0)
        f_plus[1:-1] = np.where(ok, 2.0 * (k[1:-1] - k[:-2]) / safe, 1.0)
        if closed_eff:
            dd = (k[1] - k[0]) + (k[-1] - k[-2])
            if dd > 0:
                f_minus[0] = f_minus[-1] = 2.0 * (k[1] - k[0]) / dd
                f_plus[0] = f_plus[-1] = 2.0 * (k[-1] - k[-2]) / dd
    return f_plus[:, None] * T, f_minus[:, None] * T


def _spline(key, key_value, fraction, dim, key_velocity, normalize_velocity, closed,
            simplified):
    k = _as_keys(key)
    if k.size == 0:
        return None
    v = _values(key_value, k.size, dim)[:, 0]
    v = v.reshape(k.size, -1)                                  # (n, d)
    t0, t1 = spline_tangents(k, v, key_velocity, normalize_velocity, closed, simplified)
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, s = find_segment(k, f)
    s = s[..., None]
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h01 = -2 * s3 + 3 * s2
    h10 = s3 - 2 * s2 + s
    h11 = s3 - s2
    out = h00 * v[i0] + h01 * v[i1] + h10 * t0[i0] + h11 * t1[i1]
    return out, f.ndim == 0


def spline_position_interpolator(key, key_value, fraction, *, key_velocity=(),
                                 normalize_velocity: bool = False, closed: bool = False,
                                 simplified: bool = False):
    """SplinePositionInterpolator: keyValue (N, 3), keyVelocity (0|2|N, 3) -> (3,) float64.

    The standard's Hermite form (notes 6.2); ``simplified=True`` omits the F±
    key-spacing factors (the course seed's form; identical on uniform keys).
    """
    out = _spline(key, key_value, fraction, 3, key_velocity, normalize_velocity, closed,
                  simplified)
    return None if out is None else out[0]


def spline_position2d_interpolator(key, key_value, fraction, *, key_velocity=(),
                                   normalize_velocity: bool = False, closed: bool = False,
                                   simplified: bool = False):
    """SplinePositionInterpolator2D: keyValue (N, 2), keyVelocity (0|2|N, 2) -> (2,) float64."""
    out = _spline(key, key_value, fraction, 2, key_velocity, normalize_velocity, closed,
                  simplified)
    return None if out is None else out[0]


def spline_scalar_interpolator(key, key_value, fraction, *, key_velocity=(),
                               normalize_velocity: bool = False, closed: bool = False,
                               simplified: bool = False):
    """SplineScalarInterpolator: keyValue (N,), keyVelocity (0|2|N,) -> float."""
    kv = np.asarray(key_velocity if key_velocity is not None else [], dtype=np.float64)
    out = _spline(key, key_value, fraction, None, kv.reshape(-1, 1), normalize_velocity,
                  closed, simplified)
    if out is None:
        return None
    r, sf = out
    return _finish(r[..., 0], sf, True)


# --------------------------------------------------------------------------
# squad


def _quat_log(q: np.ndarray) -> np.ndarray:
    """log of unit quaternions (..., 4) -> pure quaternions (..., 4) with w = 0."""
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1)
    ang = np.arctan2(s, q[..., 3])
    scale = np.where(s > 0, ang / np.where(s > 0, s, 1.0), 1.0)
    return np.concatenate([v * scale[..., None], np.zeros(q.shape[:-1] + (1,))], axis=-1)


def _quat_exp(p: np.ndarray) -> np.ndarray:
    """exp of pure quaternions (..., 4) (w ignored) -> unit quaternions (..., 4)."""
    v = p[..., :3]
    a = np.linalg.norm(v, axis=-1)
    scale = np.where(a > 0, np.sin(a) / np.where(a > 0, a, 1.0), 1.0)
    return np.concatenate([v * scale[..., None], np.cos(a)[..., None]], axis=-1)


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def _squad_inner(q_prev, q, q_next):
    """Shoemake's inner control quaternion s = q·exp(-(log(q⁻¹q+) + log(q⁻¹q-))/4)."""
    q_prev = q_prev * (-1.0 if np.dot(q_prev, q) < 0 else 1.0)
    q_next = q_next * (-1.0 if np.dot(q_next, q) < 0 else 1.0)
    inv = _conj(q)
    t = _quat_log(quat_multiply(inv, q_next)) + _quat_log(quat_multiply(inv, q_prev))
    return _normalize(quat_multiply(q, _quat_exp(-0.25 * t)))


def squad_orientation_interpolator(key, key_value, fraction, *,
                                   normalize_velocity: bool = False, closed: bool = False):
    """SquadOrientationInterpolator: keyValue (N, 4) SFRotation -> (4,) float64.

    Notes 6.3: v = slerp(slerp(q_i, q_i+1, u), slerp(s_i, s_i+1, u), 2u(1-u)),
    ends s_0 = q_0 and s_N-1 = q_N-1, or, with ``closed`` and the first and last
    keyValues the same rotation, the wrapped inner quaternions (X_ITE).
    ``normalize_velocity`` is accepted and has no effect.  Output as
    :func:`orientation_interpolator`.
    """
    del normalize_velocity
    k = _as_keys(key)
    if k.size == 0:
        return None
    q = axis_angle_to_quat(_values(key_value, k.size, 4)[:, 0, :])
    n = k.size
    for i in range(1, n):                      # one hemisphere along the sequence
        if np.dot(q[i - 1], q[i]) < 0:
            q[i] = -q[i]
    s = q.copy()
    for i in range(1, n - 1):
        s[i] = _squad_inner(q[i - 1], q[i], q[i + 1])
    if closed and n > 2 and abs(np.dot(q[0], q[-1])) >= 1.0 - 1e-12:
        s[0] = _squad_inner(q[-2], q[0], q[1])
        s[-1] = _squad_inner(q[-2], q[-1], q[1])
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f)
    outer = quat_slerp(q[i0], q[i1], u)
    inner = quat_slerp(s[i0], s[i1], u)
    return quat_to_axis_angle(quat_slerp(outer, inner, 2.0 * u * (1.0 - u)))


# --------------------------------------------------------------------------
# EaseInEaseOut


def ease_in_ease_out(key, ease_in_ease_out_values, fraction, *, map_to_keys: bool = False):
    """EaseInEaseOut: key (N,), easeInEaseOut (N, 2) = (in, out) -> float modifiedFraction.

    Within key interval i, u = (f - k_i)/(k_i+1 - k_i), eo = eio[i].out,
    ei = eio[i+1].in, and u' follows notes 6.3 (the boundary u = 1 - ei goes
    to the middle branch, as X_ITE, to avoid 0/0 when ei = 0).  The default
    emits u' itself (X_ITE, FreeWRL); ``map_to_keys`` maps it back to
    k_i + u'(k_i+1 - k_i).  f <= key[0] gives u = 0 in the first interval and
    f >= key[-1] u = 1 in the last (so 0 and 1 for the default map).
    """
    k = _as_keys(key)
    if k.size == 0:
        return None
    e = _values(ease_in_ease_out_values, k.size, 2)[:, 0, :]
    f = np.asarray(fraction, dtype=np.float64)
    i0, i1, u = find_segment(k, f, interval=k.size > 1)
    eo = e[i0, 1].copy()
    ei = e[i1, 0].copy()
    total = eo + ei
    scale = np.where(total > 1.0, total, 1.0)
    eo = eo / scale
    ei = ei / scale
    t = 1.0 / (2.0 - eo - ei)                           # eo + ei <= 1 here, so t <= 1
    with np.errstate(divide="ignore", invalid="ignore"):
        first = np.where(eo > 0, (t / np.where(eo > 0, eo, 1.0)) * u * u, 0.0)
        middle = t * (2.0 * u - eo)
        w = 1.0 - u
        last = 1.0 - np.where(ei > 0, t * w * w / np.where(ei > 0, ei, 1.0), 0.0)
    mod = np.where(u < eo, first, np.where(u <= 1.0 - ei, middle, last))
    mod = np.where(total < 0, u, mod)
    if map_to_keys:
        mod = k[i0] + mod * (k[i1] - k[i0])
    return _finish(mod, f.ndim == 0, True)


# --------------------------------------------------------------------------
# sequencers


def _step(key, key_value, fraction, dtype):
    k = _as_keys(key)
    if k.size == 0:
        return None
    v = np.asarray(key_value, dtype=dtype).reshape(-1)
    if v.size < k.size:
        raise GeometryError("keyValue", f"{v.size} values for {k.size} keys (need {k.size})")
    f = np.asarray(fraction, dtype=np.float64)
    j = np.searchsorted(k, f, side="right") - 1        # last key <= f
    j = np.clip(j, 0, k.size - 1)
    return v[j], f.ndim == 0


def boolean_sequencer(key, key_value, fraction):
    """BooleanSequencer: keyValue (N,) bool -> bool: the value of the interval containing f.

    key[i] <= f < key[i+1] gives keyValue[i]; f < key[0] gives keyValue[0];
    at a duplicated key the later value wins.  Arrays of f give a bool array.
    """
    out = _step(key, key_value, fraction, np.bool_)
    if out is None:
        return None
    r, sf = out
    return bool(r) if sf else r


def integer_sequencer(key, key_value, fraction):
    """IntegerSequencer: keyValue (N,) int -> int (int64 array for arrays of f)."""
    out = _step(key, key_value, fraction, np.int64)
    if out is None:
        return None
    r, sf = out
    return int(r) if sf else r
