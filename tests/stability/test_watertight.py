"""Closed meshes are watertight: a ray aimed exactly at a shared edge or vertex hits.

Reference: a ray aimed at a point of a closed surface that is strictly inside
the visible region (every triangle around the point faces the ray, at more
than ~3° from grazing) must hit something; a miss would show the background
through the mesh (a "leak").  Embree's robust mode (RTC_SCENE_FLAG_ROBUST,
EMBREEX-NOTES section 6) promises this for edges whose end points are the
same float32 values.

Three ways in:

* rays built directly with x3dtrace.trace.accel.Accelerator from 24 camera positions
  to every vertex and to points at 1/4, 1/2 and 4/5 of every edge (also with the
  scene moved to 1e5, where the float32 re-centring matters); a ray leaks when
  its first hit is not at the aimed point (within 1e-5 of its distance);
* an orthographic view of a plane made of 8×8 quads whose pixel centres fall
  exactly (binary fractions) on grid lines, diagonals and vertices;
* perspective renders of a closed cube and sphere from oblique views, counting
  background pixels whose rays (float64 analytic test) pass well inside.

Measured on the reference machine: 0 leaks at edges and triangle interiors on
every mesh below, at the origin and at 1e5; at exact vertices the 48-segment
sphere leaks 104 of 9129 rays, the 24-segment cylinder 1 of 143 and the
24-segment cone 42 of 6998 (xfail below; the 16-segment sphere 0 of 767).  Points on the silhouette are excluded: there a ray grazing one
triangle's plane may hit or miss (measured: 2 of 1.27 M rays on a 128-segment
sphere, both at cos 0.000).
"""

from __future__ import annotations

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.values import evaluate
from x3dtrace.frame.flatten import flatten
from x3dtrace.frame.types import FlattenOptions
from x3dtrace.trace.accel import Accelerator

IFS_CUBE = ('<IndexedFaceSet coordIndex="0 1 2 3 -1 7 6 5 4 -1 0 4 5 1 -1 1 5 6 2 -1 '
            '2 6 7 3 -1 3 7 4 0 -1"><Coordinate point="-1 -1 1 1 -1 1 1 1 1 -1 1 1 -1 -1 -1 '
            '1 -1 -1 1 1 -1 -1 1 -1"/></IndexedFaceSet>')
MESHES = {
    "Box": ("<Box/>", None),
    "IndexedFaceSet cube": (IFS_CUBE, None),
    "Sphere 16": ("<Sphere/>", 16),
    "Sphere 48": ("<Sphere/>", 48),
    "Cylinder 24": ("<Cylinder/>", 24),
    "Cone 24": ("<Cone/>", 24),
}
#: Minimum cosine between the reverse ray and every triangle around a target point.
FACING = 0.05


def world_mesh(geometry: str, segments):
    graph = x3dtrace.loads(x3d(f"<Shape>{geometry}</Shape>")).graph
    frame = flatten(graph, evaluate(graph, 0.0), (64, 64), FlattenOptions(tessellation=segments))
    return frame.mesh.positions, frame.mesh.triangles


def targets(P, T):
    """Target points, their kind, and (target, triangle) adjacency pairs.

    Vertices are merged by position (rounded to 1e-9), so seams and the Box's
    per-face copies of a corner count as one point touching every face there.
    Returns points (k, 3), kind (k,) in {"vertex", "edge", "centroid"},
    pair_target (m,), pair_tri (m,), unit normals (nt, 3).
    """
    _, vid = np.unique(np.round(P, 9) + 0.0, axis=0, return_inverse=True)
    vid = vid.ravel()
    where = np.zeros((vid.max() + 1, 3))
    where[vid] = P
    tv = vid[T]
    n = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    unit = n / np.where(ok, length, 1.0)[:, None]
    tris = np.flatnonzero(ok)
    # Vertices: one target per merged vertex, paired with every triangle touching it.
    v_target = tv[tris].ravel()
    v_tri = np.repeat(tris, 3)
    # Edges: sorted vertex pairs; three points along each, paired with its triangles.
    a = tv[tris][:, [0, 1, 2]].ravel()
    b = tv[tris][:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    edges, e_of = np.unique(np.stack([lo, hi], 1), axis=0, return_inverse=True)
    e_of = e_of.ravel()
    fractions = np.array([0.5, 0.25, 0.8])
    e_points = (where[edges[:, 0]][:, None] * (1 - fractions)[None, :, None]
                + where[edges[:, 1]][:, None] * fractions[None, :, None]).reshape(-1, 3)
    e_tri = np.repeat(np.repeat(tris, 3), 3)
    e_target = (e_of[:, None] * 3 + np.arange(3)[None, :]).ravel()
    # Triangle centroids (trivially inside): they let the control find a hole.
    c_points = P[T[tris]].mean(axis=1)
    nv, ne = len(where), len(e_points)
    points = np.vstack([where, e_points, c_points])
    kind = np.array(["vertex"] * nv + ["edge"] * ne + ["centroid"] * len(tris))
    pair_target = np.concatenate([v_target, nv + e_target, nv + ne + np.arange(len(tris))])
    pair_tri = np.concatenate([v_tri, e_tri, tris])
    return points, kind, pair_target, pair_tri, unit


def cameras(n=24, distance=5.0, seed=6):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return distance * v / np.linalg.norm(v, axis=1, keepdims=True)


def count_leaks(P, T, offset=np.zeros(3), cast_triangles=None) -> dict:
    """{kind: (rays cast, rays leaking)} over all cameras (cast at ``cast_triangles``
    instead of ``T`` when given: the control below)."""
    points, kind, pair_target, pair_tri, unit = targets(P, T)
    counts = {k: [0, 0] for k in ("vertex", "edge", "centroid")}
    for eye in cameras():
        to_eye = eye - points[pair_target]
        cos = np.einsum("ij,ij->i", unit[pair_tri], to_eye) / np.linalg.norm(to_eye, axis=1)
        worst = np.full(len(points), np.inf)
        np.minimum.at(worst, pair_target, cos)
        sel = np.flatnonzero(worst > FACING)
        d = points[sel] - eye
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hits = Accelerator(P + offset, T if cast_triangles is None else cast_triangles,
                           eye + offset).intersect(d)
        # A hit counts only at the aimed point (not the far side of the closed mesh).
        expected = np.linalg.norm(points[sel] - eye, axis=1)[hits.ray]
        good = np.zeros(len(sel), bool)
        good[hits.ray[np.abs(hits.t - expected) <= 1e-5 * expected]] = True
        for k, c in counts.items():
            mine = kind[sel] == k
            c[0] += int(mine.sum())
            c[1] += int((mine & ~good).sum())
    return {k: tuple(c) for k, c in counts.items()}


VERTEX_LEAKS = pytest.mark.xfail(strict=True, reason=(
    "Embree robust mode still lets some rays through exactly at a vertex (embree issues "
    "#181/#381/#387): measured 104 of 9129 vertex rays on the 48-segment sphere, 1 of 143 "
    "on the 24-segment cylinder, 42 of 6998 on the 24-segment cone; the renderer then "
    "culls the far side (solid) and shows the background "
    "(test_pixel_through_a_sphere_vertex_is_covered)"))
LEAKY = ("Sphere 48", "Cylinder 24", "Cone 24")
MESH_PARAMS = [pytest.param(name, marks=[VERTEX_LEAKS] if name in LEAKY else [])
               for name in MESHES]


@pytest.mark.parametrize("offset", [0.0, 1e5], ids=["at origin", "at 1e5"])
@pytest.mark.parametrize("name", list(MESHES))
def test_rays_at_shared_edges_never_leak(name, offset):
    P, T = world_mesh(*MESHES[name])
    counts = count_leaks(P, T, np.array([offset, -0.5 * offset, 0.3 * offset]))
    total, leaks = counts["edge"]
    assert total > 200, total                         # the test aims at many points
    assert leaks == 0, f"{leaks} of {total} rays at edges went through {name}"
    assert counts["centroid"][1] == 0


@pytest.mark.parametrize("offset", [0.0, 1e5], ids=["at origin", "at 1e5"])
@pytest.mark.parametrize("name", MESH_PARAMS)
def test_rays_at_shared_vertices_never_leak(name, offset):
    P, T = world_mesh(*MESHES[name])
    total, leaks = count_leaks(P, T, np.array([offset, -0.5 * offset, 0.3 * offset]))["vertex"]
    assert total > 5, total                           # a cube shows 1 corner at most
    assert leaks == 0, f"{leaks} of {total} rays at vertices went through {name}"


def test_pixel_through_a_sphere_vertex_is_covered():
    """A 1-pixel render whose one ray passes exactly through a front-facing vertex of
    the 48-segment sphere (found by the count above, camera 0) must see the sphere:
    Embree lets the ray through (the xfails above), and the tracer, meeting the far
    side's back face, re-casts it moved sideways by the surface offset and takes the
    front surface it finds nearer."""
    P, T = world_mesh("<Sphere/>", 48)
    eye = cameras()[0]
    vertex = P[np.argmin(np.linalg.norm(P - [-0.46193977, 0.38268343, -0.80010315], axis=1))]
    forward = (vertex - eye) / np.linalg.norm(vertex - eye)
    axis = np.cross([0.0, 0.0, -1.0], forward)
    angle = float(np.arccos(-forward[2]))
    axis /= np.linalg.norm(axis)
    e, a = (" ".join(repr(float(x)) for x in v) for v in (eye, axis))
    scene = x3dtrace.loads(x3d(f'<Viewpoint position="{e}" orientation="{a} {angle!r}"/>'
                               '<Shape><Appearance><Material/></Appearance><Sphere/></Shape>'))
    result = scene.render_result(1, 1, spp=1, tessellation=48)
    assert abs(result.frame.camera.forward @ forward - 1) < 1e-12
    assert result.alpha[0, 0] == 1


def test_pixel_centres_exactly_on_edges_and_vertices_of_a_quad_grid():
    """8×8 quads on [-1, 1]² seen by an OrthoViewpoint whose pixel centres are
    x, y = −1 + k/16 (exactly, once in float32): every grid line, vertex and quad
    diagonal passes through pixel centres."""
    n = 8
    g = np.linspace(-1, 1, n + 1)
    points = " ".join(f"{float(x)!r} {float(y)!r} 0" for y in g for x in g)
    quads = " ".join(f"{j * (n + 1) + i} {j * (n + 1) + i + 1} {(j + 1) * (n + 1) + i + 1} "
                     f"{(j + 1) * (n + 1) + i} -1" for j in range(n) for i in range(n))
    side = 33                                         # spacing 2.0625/33 = 1/16 exactly
    half = 1.03125
    scene = x3dtrace.loads(x3d(
        f'<OrthoViewpoint position="0 0 5" fieldOfView="{-half} {-half} {half} {half}"/>'
        '<Background skyColor="1 0 1"/><Shape><Appearance><Material emissiveColor="0 1 0"/>'
        f'</Appearance><IndexedFaceSet coordIndex="{quads}"><Coordinate point="{points}"/>'
        "</IndexedFaceSet></Shape>"))
    result = scene.render_result(side, side, spp=1)
    # The ray origins Embree sees (float32, re-centred on the camera) are exactly k/16.
    cam = result.frame.camera
    k = np.arange(side)
    o, _ = cam.rays(k + 0.5, np.full(side, 16.5), side, side)
    centres = (o - cam.position)[:, 0].astype(np.float32)
    assert np.array_equal(centres, (-1 + k / 16).astype(np.float32))
    inside = np.abs(centres) < 1                      # the outer boundary itself excluded
    mask = inside[:, None] & inside[None, :]
    assert mask.sum() == 31 * 31
    assert (result.alpha[mask] == 1).all(), f"{(result.alpha[mask] < 1).sum()} leaks"


def _box_hit(o, d, half):
    """Slab test in float64: does each ray hit the box [−half, half]³?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return far > np.maximum(near, 0)


@pytest.mark.parametrize("geometry", ["<Box/>", IFS_CUBE, "<Sphere/>"],
                         ids=["Box", "IndexedFaceSet cube", "Sphere"])
def test_oblique_render_shows_no_background_inside_the_silhouette(geometry):
    w = h = 96
    scene = x3dtrace.loads(x3d(
        '<Viewpoint position="0 0 4.5" fieldOfView="0.8"/><Transform rotation="1 1 0.3 0.7">'
        f'<Shape><Appearance><Material/></Appearance>{geometry}</Shape></Transform>'))
    result = scene.render_result(w, h, spp=1, tessellation=24)
    cam = result.frame.camera
    j, i = np.mgrid[0:h, 0:w]
    o, d = cam.rays(i.ravel() + 0.5, j.ravel() + 0.5, w, h)
    # Into the object's frame: the inverse of the Transform's rotation.
    m = result.frame.shapes[0].world_from_local
    o, d = (o - m[:3, 3]) @ m[:3, :3], d @ m[:3, :3]
    if "Sphere" in geometry:
        # Well inside the 24-segment polygon: closer to the centre than 0.9·r.
        closest = np.linalg.norm(np.cross(d, -o), axis=1)
        inside = closest < 0.9
    else:
        inside = _box_hit(o, d, 0.97)                 # a 3 % smaller box
    inside = inside.reshape(h, w)
    assert inside.sum() > 1000
    assert (result.alpha[inside] == 1).all(), f"{(result.alpha[inside] < 1).sum()} leaks"


def test_the_leak_count_sees_a_hole():
    """Control: the same rays cast at the cube with one triangle removed find the hole
    (every ray aimed at its three corners and edges, from the cameras that see it)."""
    P, T = world_mesh(IFS_CUBE, None)
    counts = count_leaks(P, T, cast_triangles=T[1:])
    assert counts["centroid"][1] > 0
