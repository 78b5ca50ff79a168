"""X3D mesh geometry (IndexedFaceSet and the triangle-set family) to :class:`LocalMesh`.

The functions here see plain arrays: the fields of an IndexedFaceSet,
TriangleSet, IndexedTriangleSet, (Indexed)TriangleStripSet or
(Indexed)TriangleFanSet, already parsed into numpy arrays, plus the arrays of
its Coordinate, Normal, Color/ColorRGBA and TextureCoordinate children (None
when the node has no such child).  They triangulate the faces, work out the
normals the standard asks for when there is no Normal node, resolve the
colour, normal and texture-coordinate indices and return a
:class:`~x3dtrace.geometry.mesh.LocalMesh` whose attributes are stored per triangle
corner.  Problems with the data raise :class:`~x3dtrace.model.errors.GeometryError`
naming the X3D field at fault; the caller adds node and file location.

Conventions shared by every function:

* Output triangles are counter-clockwise seen from the front side and the
  output normals point to the front: with ``ccw`` FALSE the winding is
  reversed and the computed normals negated.  Normals from a Normal node are
  used as given (normalised; zero-length or non-finite ones are replaced by
  the face normal).
* Zero-area triangles (coincident or collinear corners) are left out of the
  output; they still count when numbering faces for per-face colours and
  normals.  No output normal is ever NaN: a corner whose normal cannot be
  computed falls back to its face normal, then to the triangle's own normal,
  then to (0, 0, 1).
* Computed vertex normals are plain averages of unit face normals: each
  face at a vertex counts once (as X_ITE; angle weighting would differ at
  mesh borders and where triangle sizes vary).  IndexedFaceSet smooths across an edge shared by two faces (by
  coordinate index) only where the angle between their face normals is less
  than ``creaseAngle``; the corners around a vertex that are joined by such
  smooth edges share one normal (connected components, so the two sides of a
  smooth edge always get the same normal).  ``creaseAngle >= pi`` averages
  every face at the vertex, like the triangle sets' normalPerVertex TRUE.
* Triangle sets (no creaseAngle): per-vertex normals, colours and texture
  coordinates are indexed by the vertex (point) index, per-face ones by the
  triangle number (counting zero-area triangles).  Without a Normal node,
  normalPerVertex TRUE gives each vertex the average of the
  normals of all triangles sharing its index; FALSE gives face normals.
* ``positions`` of the result is a float64 copy of the input points (unused
  points included); ``triangles`` index into it.

Triangulation: faces are fanned from their first corner (the face normal is
Newell's, which equals the sum of the fan triangles' cross products).  With
``convex`` FALSE, faces with a reflex corner are re-triangulated: quads split
through the reflex corner (vectorised), larger concave polygons by
mapbox_earcut on the polygon projected onto its Newell-normal plane, one
polygon at a time (the only per-face Python loop).  Everything else is
vectorised numpy; the all-triangles and all-quads coordIndex layouts take a
faster path.

Why one module of this size: the seven mesh nodes share one pipeline (faces →
triangles → per-corner normals within creaseAngle → colour, normal and texture
indices), and the conventions above are that pipeline's contract; each node
adds only its face list.
"""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.geometry.kernels import _union_find
from x3dtrace.geometry.mesh import LocalMesh
from x3dtrace.model.errors import GeometryError

__all__ = [
    "bbox_texcoords",
    "indexed_face_set",
    "indexed_triangle_fan_set",
    "indexed_triangle_set",
    "indexed_triangle_strip_set",
    "triangle_fan_set",
    "triangle_set",
    "triangle_strip_set",
]

# A triangle is degenerate when |cross| <= _DEGENERATE * (longest of its two
# first edges)^2, i.e. twice its area is negligible against its size.
_DEGENERATE = 1e-12
_TWO_PI = 2.0 * math.pi
_FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0])


# --------------------------------------------------------------------------
# small vector helpers


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (m,3) arrays (computed component-major for speed)."""
    aT, bT = a.T, b.T
    out = np.empty((3, a.shape[0]))
    np.multiply(aT[1], bT[2], out=out[0])
    out[0] -= aT[2] * bT[1]
    np.multiply(aT[2], bT[0], out=out[1])
    out[1] -= aT[0] * bT[2]
    np.multiply(aT[0], bT[1], out=out[2])
    out[2] -= aT[1] * bT[0]
    return out.T


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (m,3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def _normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit rows of ``v`` (n,3) and a mask of the rows that could be normalised.

    Rows of zero or non-finite length come back as zeros with mask False.
    """
    length = np.sqrt(_dot(v, v))
    ok = (length > 0.0) & (length < np.inf)   # False for NaN too
    if ok.all():
        return v / length[:, None], ok
    out = v / np.where(ok, length, 1.0)[:, None]
    out[~ok] = 0.0
    return out, ok


def _bincount3(labels: np.ndarray, values: np.ndarray, size: int) -> np.ndarray:
    """Sum rows of ``values`` (m,3) into ``size`` bins by ``labels`` (m,)."""
    out = np.empty((size, 3))
    for k in range(3):
        out[:, k] = np.bincount(labels, weights=values[:, k], minlength=size)
    return out


# --------------------------------------------------------------------------
# input checking


_NOUNS = {
    "coord": ("point", "points"),
    "normal": ("normal", "normals"),
    "color": ("colour", "colours"),
    "texCoord": ("texture coordinate", "texture coordinates"),
}


def _points(points) -> np.ndarray:
    pts = np.array(points, dtype=np.float64)  # always a copy
    if pts.size == 0:
        return np.zeros((0, 3))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise GeometryError("coord", f"expected an (n, 3) array of points, got shape {pts.shape}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise GeometryError("coord", f"{int(bad.sum())} of {len(pts)} points have NaN or "
                                     f"infinite coordinates (first: point {int(np.argmax(bad))})")
    return pts


def _index(values, field: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.size == 0:
        return np.zeros(0, np.int64)
    if arr.ndim != 1:
        raise GeometryError(field, f"expected a 1-D index array, got shape {arr.shape}")
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64, copy=False)
    if arr.dtype.kind == "f" and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr)):
        return arr.astype(np.int64)
    raise GeometryError(field, f"expected integer indices, got {arr.dtype} values")


def _check_range(idx: np.ndarray, size: int, field: str, target: str, *, separators: bool,
                 positions: np.ndarray | None = None, what: str = "position") -> None:
    """Raise unless every entry of ``idx`` indexes an array of ``size`` entries.

    With ``separators`` -1 entries are allowed.  ``positions`` gives the number
    reported for each entry (default: its position in ``idx``).
    """
    if idx.size == 0:
        return
    low = -1 if separators else 0
    if int(idx.min()) < low:
        i = int(np.argmax(idx < low))
        where = int(positions[i]) if positions is not None else i
        rule = "only -1 (the separator) may be negative" if separators else \
            "indices must not be negative"
        raise GeometryError(field, f"value {int(idx[i])} at {what} "
                                   f"{where} is negative; {rule}")
    hi = int(idx.max())
    if hi >= size:
        i = int(np.argmax(idx >= size))
        where = int(positions[i]) if positions is not None else i
        raise GeometryError(field, f"value {int(idx[i])} at {what} {where} is past the end of "
                                   f"{target} ({size} {_NOUNS[target][1]})")


def _trim_separators(idx: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(idx != -1)
    return idx[: nz[-1] + 1] if nz.size else idx[:0]


def _check_mirror(aux: np.ndarray, coord_index: np.ndarray, field: str) -> None:
    a, c = _trim_separators(aux), _trim_separators(coord_index)
    if a.size != c.size:
        raise GeometryError(field, f"has {aux.size} entries but coordIndex has {coord_index.size}; "
                                   f"a per-vertex {field} must mirror coordIndex")
    differ = (a == -1) != (c == -1)
    if differ.any():
        i = int(np.argmax(differ))
        raise GeometryError(field, f"-1 separators differ from coordIndex at position {i}; "
                                   f"a per-vertex {field} must mirror coordIndex")


def _vertex_attr_index(aux, coord_index: np.ndarray, cpos: np.ndarray, cvert: np.ndarray,
                       size: int, index_field: str, target: str) -> np.ndarray:
    """Per-corner indices into an attribute array for an IndexedFaceSet corner list."""
    if aux is None or np.size(aux) == 0:
        if cvert.size and int(cvert.max()) >= size:
            v = int(cvert.max())
            raise GeometryError(target, f"has {size} {_NOUNS[target][1]} but coordIndex (used "
                                        f"because {index_field} is empty) has value {v}")
        return cvert
    aux = _index(aux, index_field)
    _check_range(aux, size, index_field, target, separators=True)
    _check_mirror(aux, coord_index, index_field)
    return aux[cpos]


def _face_attr_index(aux, face_number: np.ndarray, size: int, index_field: str,
                     target: str) -> np.ndarray:
    """Per-face indices into an attribute array (``face_number`` (F,) int64)."""
    need = int(face_number[-1]) + 1 if face_number.size else 0
    one, many = _NOUNS[target]
    if aux is None or np.size(aux) == 0:
        if need > size:
            raise GeometryError(target, f"{need} faces need one {one} each, got {size} {many}")
        return face_number
    aux = _index(aux, index_field)
    if aux.size < need:
        raise GeometryError(index_field, f"has {aux.size} entries but {need} faces need one each")
    values = aux[face_number]
    _check_range(values, size, index_field, target, separators=False, positions=face_number,
                 what="face")
    return values


def _unit_normals(normals) -> np.ndarray:
    """(m,3) unit normals; rows that cannot be normalised become NaN (replaced later)."""
    arr = np.asarray(normals, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GeometryError("normal", f"expected an (m, 3) array of vectors, got shape {arr.shape}")
    unit, ok = _normalize(arr)
    unit[~ok] = np.nan
    return unit


def _rgba(colors) -> np.ndarray:
    arr = np.asarray(colors, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise GeometryError("color", f"expected a (c, 3) or (c, 4) array, got shape {arr.shape}")
    if arr.shape[1] == 3:
        arr = np.concatenate([arr, np.ones((len(arr), 1))], axis=1)
    return arr


def _texcoords(texcoords) -> np.ndarray:
    arr = np.asarray(texcoords, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GeometryError("texCoord", f"expected a (t, 2) array, got shape {arr.shape}")
    return arr


# --------------------------------------------------------------------------
# triangulation


def _fan(fstart: np.ndarray, flen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangles (corner indices (T,3), face of each (T,)) of polygons with >= 3 corners."""
    if flen.size and bool((flen == 3).all()):
        tri_c = np.arange(3 * flen.size, dtype=np.int64).reshape(-1, 3)
        return tri_c, np.arange(flen.size, dtype=np.int64)
    ntri = flen - 2
    total = int(ntri.sum())
    tri_f = np.repeat(np.arange(flen.size, dtype=np.int64), ntri)
    j = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    first = fstart[tri_f]
    return np.stack([first, first + j + 1, first + j + 2], axis=1), tri_f


def _triangulate_nonconvex(pts, cvert, fstart, flen, tri_c, tri_f, face_unit, face_ok):
    """Replace the fan triangles of concave polygons by a proper triangulation.

    Polygons of four or more corners with a reflex corner (turning against
    the Newell normal) are re-triangulated: quads split along the diagonal
    through the reflex corner (vectorised), larger polygons by ear clipping
    (mapbox_earcut on the Newell plane, one polygon at a time).  Convex
    polygons and polygons without area keep the fan.
    """
    faces = np.flatnonzero((flen >= 4) & face_ok)
    if faces.size == 0:
        return tri_c, tri_f
    L, S = flen[faces], fstart[faces]
    offset = np.cumsum(L) - L
    start = np.repeat(S, L)
    length = np.repeat(L, L)
    local = np.arange(int(L.sum()), dtype=np.int64) - np.repeat(offset, L)
    here = pts[cvert[start + local]]
    ahead = pts[cvert[start + (local + 1) % length]] - here
    behind = pts[cvert[start + (local - 1) % length]] - here
    reflex = _dot(_cross(ahead, behind), np.repeat(face_unit[faces], L, axis=0)) < 0
    n_reflex = np.add.reduceat(reflex.astype(np.int64), offset)

    changed = np.zeros(flen.size, bool)
    new_c, new_f = [], []

    # Quads: at most one corner is reflex; split along the diagonal through it
    # (a reflex a or c keeps the fan's diagonal a-c).
    q = np.flatnonzero(L == 4)
    q = q[reflex[offset[q] + 1] | reflex[offset[q] + 3]]
    if q.size:
        c = S[q][:, None] + np.arange(4)
        new_c += [c[:, [0, 1, 3]], c[:, [1, 2, 3]]]
        new_f += [faces[q], faces[q]]
        changed[faces[q]] = True

    # Concave polygons of five or more corners: ear clipping, one at a time.
    big = np.flatnonzero((L >= 5) & (n_reflex > 0))
    if big.size:
        import mapbox_earcut  # imported by the first such polygon

        n = face_unit[faces[big]]
        axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
        u, _ = _normalize(_cross(n, axis))
        v = _cross(n, u)
        for k, f in enumerate(faces[big]):
            s, m = int(fstart[f]), int(flen[f])
            p = pts[cvert[s:s + m]]
            p = p - p[0]
            xy = np.stack([p @ u[k], p @ v[k]], axis=1)
            tri = mapbox_earcut.triangulate_float64(xy, np.array([m], np.uint32))
            if len(tri) == 0:  # earcut gave up (self-intersecting): keep the fan
                continue
            new_c.append(np.asarray(tri, dtype=np.int64).reshape(-1, 3) + s)
            new_f.append(np.full(len(tri) // 3, f, np.int64))
            changed[f] = True

    if not new_c:
        return tri_c, tri_f
    add_c, add_f = np.concatenate(new_c), np.concatenate(new_f)
    # earcut's output winding is its own: make every new triangle turn with the normal
    p = pts[cvert[add_c]]
    backwards = _dot(_cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), face_unit[add_f]) < 0
    add_c[backwards] = add_c[backwards][:, [0, 2, 1]]
    keep = ~changed[tri_f]
    tri_c = np.concatenate([tri_c[keep], add_c])
    tri_f = np.concatenate([tri_f[keep], add_f])
    order = np.argsort(tri_f, kind="stable")
    return tri_c[order], tri_f[order]


# --------------------------------------------------------------------------
# normals


def _next_corner(fstart, flen):
    """Next corner (within its face) of each corner, (C,) int64."""
    C = int(flen.sum())
    if flen.size and bool((flen == 3).all()):
        k = np.arange(C, dtype=np.int64).reshape(-1, 3)
        nxt = np.empty_like(k)
        nxt[:, :2] = k[:, 1:]
        nxt[:, 2] = k[:, 0]
        return nxt.reshape(-1)
    start = np.repeat(fstart, flen)
    length = np.repeat(flen, flen)
    local = np.arange(C, dtype=np.int64) - start
    return start + (local + 1) % length


def _face_sums(labels: np.ndarray, face_unit: np.ndarray, flen: np.ndarray,
               size: int) -> np.ndarray:
    """(size, 3) float64: the sum of the face normal of each corner's face over the
    corners of each label; labels (C,) int64, corners of a face contiguous.  (One
    column at a time: the (C, 3) repeated normals are never built.)"""
    out = np.empty((size, 3))
    for k in range(3):
        out[:, k] = np.bincount(labels, weights=np.repeat(face_unit[:, k], flen),
                                minlength=size)
    return out


def _pairs_in_runs(sorted_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All (i, j), i < j, of positions with equal keys in a sorted key array."""
    m = sorted_keys.size
    if m < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    starts = np.concatenate([[0], np.flatnonzero(sorted_keys[1:] != sorted_keys[:-1]) + 1])
    sizes = np.diff(np.append(starts, m))
    if bool((sizes <= 2).all()):  # manifold mesh: every edge has one or two sides
        two = starts[sizes == 2]
        return two, two + 1
    gid = np.repeat(np.arange(starts.size), sizes)
    local = np.arange(m) - starts[gid]
    later = sizes[gid] - 1 - local
    total = int(later.sum())
    a = np.repeat(np.arange(m), later)
    off = np.arange(total) - np.repeat(np.cumsum(later) - later, later) + 1
    return a, a + off


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component label of each of ``n`` nodes joined by links (i, j).

    i, j : (m,) int64 node indices.  Returns (n,) int64: the smallest node index
    of each node's component (so labels are the same whatever the link order).
    """
    return _union_find(n, np.ascontiguousarray(i, np.int64), np.ascontiguousarray(j, np.int64))


def _smooth_normals(pts, cvert, fstart, flen, face_unit, face_ok, crease):
    """Sums of unit face normals over groups of corners.

    ``face_unit`` (F,3) is the unit Newell normal of each face in input
    (coordIndex) order, zero rows where ``face_ok`` is False; ``crease`` > 0.
    Returns ``sums`` (K,3) float64 and ``group`` (C,) int64: corner c's
    normal is the direction of ``sums[group[c]]`` (the caller normalises and
    orients it).  For ``crease >= pi`` the groups are the vertices; otherwise
    they are the corners around a vertex joined through shared edges whose
    face normals are less than ``crease`` apart.
    """
    # Each face counts once with its unit normal (zero for faces without one): the
    # standard's "average of the face normals", and what X_ITE computes
    # (X3DComposedGeometryNode.refineNormals), so shading matches the browser.
    n_points = int(cvert.max()) + 1
    if crease >= math.pi:
        return _face_sums(cvert, face_unit, flen, n_points), cvert
    nxt = _next_corner(fstart, flen)

    # Half-edge c -> nxt[c]; sides of the same undirected edge are adjacent faces.
    va, vb = cvert, cvert[nxt]
    key = np.minimum(va, vb) * n_points + np.maximum(va, vb)
    order = np.argsort(key, kind="stable")
    pa, pb = _pairs_in_runs(key[order])
    del key
    h1, h2 = order[pa], order[pb]
    del order, pa, pb
    if cvert.size == 3 * flen.size:     # all triangles: corner c is in face c // 3
        f1, f2 = h1 // 3, h2 // 3
    else:
        cface = np.repeat(np.arange(flen.size, dtype=np.int64), flen)
        f1, f2 = cface[h1], cface[h2]
        del cface
    smooth = face_ok[f1] & face_ok[f2] & (_dot(face_unit[f1], face_unit[f2]) > math.cos(crease))
    h1, h2 = h1[smooth], h2[smooth]
    same = va[h1] == va[h2]            # sides running the same way (inconsistent winding)
    # corners at the edge's first end (va[h1]) and at its other end (vb[h1])
    zero = np.flatnonzero(va == vb)    # repeated index in a face: same vertex, same face
    link_i = np.concatenate([h1, nxt[h1], zero])
    link_j = np.concatenate([np.where(same, h2, nxt[h2]), np.where(same, nxt[h2], h2), nxt[zero]])
    del h1, h2, same, zero, vb
    label = _components(cvert.size, link_i, link_j)
    # Number the groups 0..K-1 in order of their smallest corner (the label), so the
    # sums (and their normalisation) are K rows, not one per corner.
    root = label == np.arange(cvert.size)
    group = (np.cumsum(root) - 1)[label]
    return _face_sums(group, face_unit, flen, int(root.sum())), group


# --------------------------------------------------------------------------
# the shared builder


def _build(pts, cvert, fstart, flen, *, ccw, convex, crease, solid,
           normal_vals=None, normal_idx=None, normal_per_vertex=True,
           color_vals=None, color_idx=None, color_per_vertex=True,
           tex_vals=None, tex_idx=None) -> LocalMesh:
    """Triangulate polygons given as a corner list and attach per-corner attributes.

    cvert (C,) int64 vertex (point) index of each corner, faces contiguous;
    fstart, flen (F,) int64 first corner and corner count (>= 3) of each face.
    *_idx are per corner (C,) or, for per-face attributes, per face (F,); all
    indices already checked.
    """
    C, F = cvert.size, flen.size
    if F == 0:
        mesh = LocalMesh.empty(solid)
        colors = np.zeros((0, 3, 4)) if color_vals is not None else None
        tex = np.zeros((0, 3, 2)) if tex_vals is not None else None
        return LocalMesh(pts, mesh.triangles, mesh.normals, colors, tex, solid)

    tri_c, tri_f = _fan(fstart, flen)
    tri_v = cvert.reshape(-1, 3) if tri_f.size == F and C == 3 * F else cvert[tri_c]
    p0 = pts[tri_v[:, 0]]
    e1 = pts[tri_v[:, 1]] - p0
    e2 = pts[tri_v[:, 2]] - p0
    cross = _cross(e1, e2)
    # Newell normal = sum of the fan triangles' cross products (exactly).
    newell = cross if tri_f.size == F and C == 3 * F else _bincount3(tri_f, cross, F)
    face_unit, face_ok = _normalize(newell)

    if not convex:
        new_c, new_f = _triangulate_nonconvex(pts, cvert, fstart, flen, tri_c, tri_f,
                                              face_unit, face_ok)
        if new_c is not tri_c:
            tri_c, tri_f = new_c, new_f
            tri_v = cvert[tri_c]
            p0 = pts[tri_v[:, 0]]
            e1 = pts[tri_v[:, 1]] - p0
            e2 = pts[tri_v[:, 2]] - p0
            cross = _cross(e1, e2)

    # Degenerate triangles drop out.
    size2 = np.maximum(_dot(e1, e1), _dot(e2, e2))
    keep = _dot(cross, cross) > (_DEGENERATE * size2) ** 2
    del p0, e1, e2, size2
    if not keep.all():
        tri_c, tri_f, cross = tri_c[keep], tri_f[keep], cross[keep]

    sign = 1.0 if ccw else -1.0
    if not ccw:
        tri_c = tri_c[:, [0, 2, 1]]
    # Flat normal of each output triangle: face normal, else its own, else +Z.
    flat = face_unit[tri_f] * sign
    bad = ~face_ok[tri_f]
    if bad.any():
        own, own_ok = _normalize(cross[bad] * sign)
        own[~own_ok] = _FALLBACK_NORMAL
        flat[bad] = own

    T = tri_c.shape[0]
    if normal_vals is not None:
        if normal_per_vertex:
            normals = normal_vals[normal_idx[tri_c]]
        else:
            normals = np.repeat(normal_vals[normal_idx[tri_f]][:, None, :], 3, axis=1)
        missing = np.isnan(normals[..., 0])
        if missing.any():
            normals[missing] = np.broadcast_to(flat[:, None, :], normals.shape)[missing]
    elif normal_per_vertex and crease > 0 and T:
        sums, group = _smooth_normals(pts, cvert, fstart, flen, face_unit, face_ok, crease)
        if not ccw:
            sums *= -1.0
        unit, ok = _normalize(sums)
        del sums
        tri_group = group[tri_c]
        normals = unit[tri_group]
        missing = ~ok[tri_group]
        if missing.any():
            normals[missing] = np.broadcast_to(flat[:, None, :], normals.shape)[missing]
    else:
        normals = np.repeat(flat[:, None, :], 3, axis=1)

    colors = None
    if color_vals is not None:
        if color_per_vertex:
            colors = color_vals[color_idx[tri_c]]
        else:
            colors = np.repeat(color_vals[color_idx[tri_f]][:, None, :], 3, axis=1)
    tex = tex_vals[tex_idx[tri_c]] if tex_vals is not None else None
    contiguous = np.ascontiguousarray
    return LocalMesh(pts, contiguous(cvert[tri_c]), contiguous(normals),
                     None if colors is None else contiguous(colors),
                     None if tex is None else contiguous(tex), solid)


# --------------------------------------------------------------------------
# public API


def bbox_texcoords(points) -> np.ndarray:
    """Default IndexedFaceSet texture coordinates from the bounding box.

    points: (n,3) float64.  Returns (n,2) float64: S runs 0 -> 1 along the
    longest side of the bounding box, T runs 0 -> (second longest / longest)
    along the second longest; ties are broken X before Y before Z.  A box of
    zero size gives all zeros.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    lo = pts.min(axis=0)
    size = pts.max(axis=0) - lo
    s_axis, t_axis = np.argsort(-size, kind="stable")[:2]
    longest = size[s_axis]
    if not longest > 0:
        return np.zeros((pts.shape[0], 2))
    return np.stack([(pts[:, s_axis] - lo[s_axis]) / longest,
                     (pts[:, t_axis] - lo[t_axis]) / longest], axis=1)


def _faces(ci: np.ndarray):
    """Faces of a checked coordIndex.

    Returns cvert (C,) vertex index of each corner of the faces with >= 3
    corners (faces contiguous), fstart and flen (F,), fnum (F,) the face
    number of each (counting the skipped short faces), and a function giving
    the position in ``ci`` of each corner (C,).
    """
    k = ci.size
    for stride in (4, 5):  # the common all-triangles / all-quads layouts, fast
        n = stride - 1
        if k < n or k % stride not in (0, n):
            continue
        F = (k + 1) // stride
        if not (ci[n::stride] == -1).all():
            continue
        cvert = np.empty((F, n), np.int64)
        full = F if k % stride == 0 else F - 1
        cvert[:full] = ci[: full * stride].reshape(full, stride)[:, :n]
        if full < F:
            cvert[full] = ci[full * stride:]
        if not (cvert >= 0).all():
            continue
        fnum = np.arange(F, dtype=np.int64)
        return (cvert.reshape(-1), fnum * n, np.full(F, n, np.int64), fnum,
                lambda: (fnum[:, None] * stride + np.arange(n)).reshape(-1))

    pos = np.flatnonzero(ci >= 0)
    if pos.size:
        sep = ci == -1
        first = ~sep
        first[1:] &= sep[:-1]                      # a corner right after -1 (or at 0)
        starts = np.flatnonzero(first[pos])
        lengths = np.diff(np.append(starts, pos.size))
    else:
        starts = lengths = np.zeros(0, np.int64)
    keep = lengths >= 3
    if keep.all():
        cpos, flen, fnum = pos, lengths, np.arange(lengths.size, dtype=np.int64)
    else:
        fnum = np.flatnonzero(keep)
        flen = lengths[keep]
        cpos = pos[np.repeat(keep, lengths)]
    return ci[cpos], np.cumsum(flen) - flen, flen, fnum, lambda: cpos


def indexed_face_set(points, coord_index, *, ccw=True, convex=True, crease_angle=0.0, solid=True,
                     normals=None, normal_index=None, normal_per_vertex=True,
                     colors=None, color_index=None, color_per_vertex=True,
                     texcoords=None, tex_coord_index=None) -> LocalMesh:
    """IndexedFaceSet to LocalMesh.

    points          (n,3) float64   Coordinate.point
    coord_index     (k,) int64      faces separated by -1 (the last -1 optional);
                                    faces with fewer than 3 indices are skipped
                                    but keep their face number
    crease_angle    float, radians  used only when there are no normals
    normals         (m,3) float64 or None   Normal.vector
    normal_index    (k,) int64 or None/empty   per vertex: mirrors coord_index
                                    (defaults to it); per face: one per face
                                    (defaults to the face number)
    colors          (c,3) or (c,4) float64 or None   Color / ColorRGBA
    color_index     like normal_index, for colours
    texcoords       (t,2) float64 or None   TextureCoordinate.point; None leaves
                                    LocalMesh.texcoords None (see bbox_texcoords)
    tex_coord_index (k,) int64 or None/empty   mirrors coord_index (defaults to it)

    Face numbers count the -1-separated runs of coord_index (empty runs from
    consecutive -1s are not faces).  Raises GeometryError for bad indices,
    index arrays that do not mirror coordIndex, too few per-face values and
    non-finite points.
    """
    pts = _points(points)
    ci = _index(coord_index, "coordIndex")
    _check_range(ci, pts.shape[0], "coordIndex", "coord", separators=True)

    cvert, fstart, flen, fnum, corner_positions = _faces(ci)
    cpos = None if normals is None and colors is None and texcoords is None \
        else corner_positions()

    normal_vals = normal_idx = None
    if normals is not None:
        normal_vals = _unit_normals(normals)
        m = normal_vals.shape[0]
        if normal_per_vertex:
            normal_idx = _vertex_attr_index(normal_index, ci, cpos, cvert, m, "normalIndex",
                                            "normal")
        else:
            normal_idx = _face_attr_index(normal_index, fnum, m, "normalIndex", "normal")
    color_vals = color_idx = None
    if colors is not None:
        color_vals = _rgba(colors)
        m = color_vals.shape[0]
        if color_per_vertex:
            color_idx = _vertex_attr_index(color_index, ci, cpos, cvert, m, "colorIndex", "color")
        else:
            color_idx = _face_attr_index(color_index, fnum, m, "colorIndex", "color")
    tex_vals = tex_idx = None
    if texcoords is not None:
        tex_vals = _texcoords(texcoords)
        tex_idx = _vertex_attr_index(tex_coord_index, ci, cpos, cvert, tex_vals.shape[0],
                                     "texCoordIndex", "texCoord")

    crease = float(crease_angle)
    if not crease > 0:  # also NaN
        crease = 0.0
    return _build(pts, cvert, fstart, flen, ccw=bool(ccw), convex=bool(convex), crease=crease,
                  solid=bool(solid), normal_vals=normal_vals, normal_idx=normal_idx,
                  normal_per_vertex=bool(normal_per_vertex), color_vals=color_vals,
                  color_idx=color_idx, color_per_vertex=bool(color_per_vertex),
                  tex_vals=tex_vals, tex_idx=tex_idx)


def _triangles_mesh(pts, tri_v, *, ccw, solid, normals, normal_per_vertex, colors,
                    color_per_vertex, texcoords) -> LocalMesh:
    """Shared tail of the triangle-set family.

    tri_v (T,3) int64: vertex indices, already checked against the points.
    Normals, colours and texture coordinates are indexed by vertex index (per
    vertex) or by triangle number (per face).
    """
    T = tri_v.shape[0]
    cvert = tri_v.reshape(-1)
    fstart = np.arange(T, dtype=np.int64) * 3
    flen = np.full(T, 3, np.int64)
    fnum = np.arange(T, dtype=np.int64)

    def vertex_index(target: str, size: int) -> np.ndarray:
        if cvert.size and int(cvert.max()) >= size:
            raise GeometryError(target, f"has {size} {_NOUNS[target][1]} but vertex "
                                        f"{int(cvert.max())} needs one")
        return cvert

    normal_vals = normal_idx = None
    if normals is not None:
        normal_vals = _unit_normals(normals)
        m = normal_vals.shape[0]
        normal_idx = vertex_index("normal", m) if normal_per_vertex else \
            _face_attr_index(None, fnum, m, "normalIndex", "normal")
    color_vals = color_idx = None
    if colors is not None:
        color_vals = _rgba(colors)
        m = color_vals.shape[0]
        color_idx = vertex_index("color", m) if color_per_vertex else \
            _face_attr_index(None, fnum, m, "colorIndex", "color")
    tex_vals = tex_idx = None
    if texcoords is not None:
        tex_vals = _texcoords(texcoords)
        tex_idx = vertex_index("texCoord", tex_vals.shape[0])
    return _build(pts, cvert, fstart, flen, ccw=bool(ccw), convex=True,
                  crease=math.inf if normal_per_vertex else 0.0, solid=bool(solid),
                  normal_vals=normal_vals, normal_idx=normal_idx,
                  normal_per_vertex=bool(normal_per_vertex), color_vals=color_vals,
                  color_idx=color_idx, color_per_vertex=bool(color_per_vertex),
                  tex_vals=tex_vals, tex_idx=tex_idx)


def _runs(index: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split an index array at -1: (entries (m,), run starts (r,), run lengths (r,))."""
    pos = np.flatnonzero(index >= 0)
    if pos.size == 0:
        z = np.zeros(0, np.int64)
        return z, z, z
    run_start = np.empty(pos.size, bool)
    run_start[0] = True
    run_start[1:] = index[pos[1:] - 1] == -1
    starts = np.flatnonzero(run_start)
    return index[pos], starts, np.diff(np.append(starts, pos.size))


def _strip_triangles(seq, starts, counts) -> np.ndarray:
    """(T,3) vertex indices of strips: (v_k, v_k+1, v_k+2) even k, (v_k+1, v_k, v_k+2) odd k."""
    ntri = np.maximum(counts - 2, 0)
    total = int(ntri.sum())
    k = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    base = np.repeat(starts, ntri) + k
    odd = (k & 1).astype(bool)
    first = np.where(odd, base + 1, base)
    second = np.where(odd, base, base + 1)
    return np.stack([seq[first], seq[second], seq[base + 2]], axis=1)


def _fan_triangles(seq, starts, counts) -> np.ndarray:
    """(T,3) vertex indices of fans: (v_0, v_k, v_k+1), k = 1 .. count-2."""
    ntri = np.maximum(counts - 2, 0)
    total = int(ntri.sum())
    k = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    s = np.repeat(starts, ntri)
    return np.stack([seq[s], seq[s + k], seq[s + k + 1]], axis=1)


def _counts(counts, field: str, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    c = _index(counts, field)
    if c.size and int(c.min()) < 3:
        i = int(np.argmax(c < 3))
        raise GeometryError(field, f"value {int(c[i])} at position {i} is less than 3")
    total = int(c.sum())
    if total > n_points:
        raise GeometryError(field, f"sums to {total} vertices but coord has {n_points} points")
    return c, np.cumsum(c) - c


def _set_kwargs(ccw, solid, normals, normal_per_vertex, colors, color_per_vertex, texcoords):
    return dict(ccw=ccw, solid=solid, normals=normals, normal_per_vertex=normal_per_vertex,
                colors=colors, color_per_vertex=color_per_vertex, texcoords=texcoords)


def triangle_set(points, *, ccw=True, solid=True, normals=None, normal_per_vertex=True,
                 colors=None, color_per_vertex=True, texcoords=None) -> LocalMesh:
    """TriangleSet to LocalMesh: points (n,3) float64 taken in groups of 3.

    A partial last group is ignored.  normals (m,3), colors (c,3)/(c,4),
    texcoords (t,2) float64 or None, indexed by point number (per vertex) or
    triangle number (per face).
    """
    pts = _points(points)
    t = pts.shape[0] // 3
    tri_v = np.arange(3 * t, dtype=np.int64).reshape(-1, 3)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))


def indexed_triangle_set(points, index, *, ccw=True, solid=True, normals=None,
                         normal_per_vertex=True, colors=None, color_per_vertex=True,
                         texcoords=None) -> LocalMesh:
    """IndexedTriangleSet to LocalMesh.

    points (n,3) float64; index (k,) int64 vertex indices in groups of 3 (no
    -1; a partial last group is ignored).  normals (m,3), colors (c,3)/(c,4),
    texcoords (t,2) float64 or None, indexed by the same vertex index (per
    vertex) or by triangle number (per face).
    """
    pts = _points(points)
    idx = _index(index, "index")
    _check_range(idx, pts.shape[0], "index", "coord", separators=False)
    t = idx.size // 3
    tri_v = idx[: 3 * t].reshape(-1, 3)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))


def triangle_strip_set(points, strip_count, *, ccw=True, solid=True, normals=None,
                       normal_per_vertex=True, colors=None, color_per_vertex=True,
                       texcoords=None) -> LocalMesh:
    """TriangleStripSet to LocalMesh.

    points (n,3) float64; strip_count (s,) int64 vertices per strip (each
    >= 3, taking consecutive points, sum <= n).  Triangle k of a strip is
    (v_k, v_k+1, v_k+2) for even k and (v_k+1, v_k, v_k+2) for odd k.
    normals (m,3), colors (c,3)/(c,4), texcoords (t,2) float64 or None,
    indexed by point number (per vertex) or triangle number (per face).
    """
    pts = _points(points)
    counts, starts = _counts(strip_count, "stripCount", pts.shape[0])
    seq = np.arange(pts.shape[0], dtype=np.int64)
    tri_v = _strip_triangles(seq, starts, counts)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))


def indexed_triangle_strip_set(points, index, *, ccw=True, solid=True, normals=None,
                               normal_per_vertex=True, colors=None, color_per_vertex=True,
                               texcoords=None) -> LocalMesh:
    """IndexedTriangleStripSet to LocalMesh.

    points (n,3) float64; index (k,) int64 strips of vertex indices separated
    by -1 (strips of fewer than 3 are skipped); triangle order as in
    :func:`triangle_strip_set`.  normals (m,3), colors (c,3)/(c,4),
    texcoords (t,2) float64 or None, indexed by vertex index (per vertex) or
    triangle number (per face).
    """
    pts = _points(points)
    idx = _index(index, "index")
    _check_range(idx, pts.shape[0], "index", "coord", separators=True)
    seq, starts, counts = _runs(idx)
    tri_v = _strip_triangles(seq, starts, counts)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))


def triangle_fan_set(points, fan_count, *, ccw=True, solid=True, normals=None,
                     normal_per_vertex=True, colors=None, color_per_vertex=True,
                     texcoords=None) -> LocalMesh:
    """TriangleFanSet to LocalMesh.

    points (n,3) float64; fan_count (s,) int64 vertices per fan (each >= 3,
    taking consecutive points, sum <= n).  Triangle k of a fan is
    (v_0, v_k, v_k+1).  normals (m,3), colors (c,3)/(c,4), texcoords (t,2)
    float64 or None, indexed by point number (per vertex) or triangle number
    (per face).
    """
    pts = _points(points)
    counts, starts = _counts(fan_count, "fanCount", pts.shape[0])
    seq = np.arange(pts.shape[0], dtype=np.int64)
    tri_v = _fan_triangles(seq, starts, counts)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))


def indexed_triangle_fan_set(points, index, *, ccw=True, solid=True, normals=None,
                             normal_per_vertex=True, colors=None, color_per_vertex=True,
                             texcoords=None) -> LocalMesh:
    """IndexedTriangleFanSet to LocalMesh.

    points (n,3) float64; index (k,) int64 fans of vertex indices separated by
    -1 (fans of fewer than 3 are skipped); triangle k of a fan is
    (v_0, v_k, v_k+1).  normals (m,3), colors (c,3)/(c,4), texcoords (t,2)
    float64 or None, indexed by vertex index (per vertex) or triangle number
    (per face).
    """
    pts = _points(points)
    idx = _index(index, "index")
    _check_range(idx, pts.shape[0], "index", "coord", separators=True)
    seq, starts, counts = _runs(idx)
    tri_v = _fan_triangles(seq, starts, counts)
    return _triangles_mesh(pts, tri_v, **_set_kwargs(ccw, solid, normals, normal_per_vertex,
                                                       colors, color_per_vertex, texcoords))
