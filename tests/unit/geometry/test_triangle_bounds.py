"""The triangle bound each geometry builder declares (``Builder.triangles``), which the memory
budget is charged with before tessellating: never fewer than the builder makes, read from
the field lengths alone, and cheap."""

import glob
import time
import warnings

import pytest

import x3dtrace
from tests.conftest import ROOT, x3d
from x3dtrace.animation.values import evaluate
from x3dtrace.geometry import tessellate as tess

#: One or more nodes of every builder, odd cases included (faces of one or two vertices,
#: a concave face, runs of exactly three points, surplus heights, an open Extrusion).
EVERY = x3d("".join(f"<Shape>{g}</Shape>" for g in [
    "<Box/>", "<Sphere/>", "<Cylinder/>", "<Cone/>", "<Cylinder top='false' bottom='false'/>",
    ("<IndexedFaceSet coordIndex='0 1 2 3 -1 0 1 -1 2 -1 0 1 2 3 4 5'><Coordinate point='0 0 0 "
    "1 0 0 1 1 0 0 1 0 .5 .5 0 .2 .8 0'/></IndexedFaceSet>"),
    ("<IndexedFaceSet convex='false' coordIndex='0 1 2 3 4'><Coordinate point='0 0 0 2 0 0 "
    "2 2 0 1 .5 0 0 2 0'/></IndexedFaceSet>"),
    "<TriangleSet><Coordinate point='0 0 0 1 0 0 0 1 0 1 1 0'/></TriangleSet>",
    ("<IndexedTriangleSet index='0 1 2 2 1 3 0'><Coordinate point='0 0 0 1 0 0 0 1 0 1 1 0'/>"
    "</IndexedTriangleSet>"),
    ("<TriangleStripSet stripCount='3 4'><Coordinate point='0 0 0 1 0 0 0 1 0 0 0 1 1 0 1 0 1 "
    "1 1 1 1'/></TriangleStripSet>"),
    ("<IndexedTriangleStripSet index='0 1 2 3 -1 1 2 3'><Coordinate point='0 0 0 1 0 0 0 1 0 "
    "1 1 0'/></IndexedTriangleStripSet>"),
    ("<TriangleFanSet fanCount='5 3'><Coordinate point='0 0 0 1 0 0 1 1 0 0 1 0 -1 1 0 0 0 1 "
    "1 0 1 0 1 1'/></TriangleFanSet>"),
    ("<IndexedTriangleFanSet index='0 1 2 3 -1 0 2 3'><Coordinate point='0 0 0 1 0 0 1 1 0 0 "
    "1 0'/></IndexedTriangleFanSet>"),
    "<ElevationGrid xDimension='4' zDimension='3' height='0 1 0 1 0 1 0 1 0 1 0 1 9 9'/>",
    "<Extrusion/>", ("<Extrusion beginCap='false' endCap='false' crossSection='0 0 1 0 1 1' "
    "spine='0 0 0 0 1 0 0 2 0'/>"),
    "<QuadSet><Coordinate point='0 0 0 1 0 0 1 1 0 0 1 0 5 5 5'/></QuadSet>",
    ("<IndexedQuadSet index='0 1 2 3 0 1'><Coordinate point='0 0 0 1 0 0 1 1 0 0 1 0'/>"
    "</IndexedQuadSet>"),
    "<Text string='\"Hi\"'/>",
    "<ArcClose2D/>", "<ArcClose2D closureType='CHORD' endAngle='6'/>", "<Disk2D/>",
    "<Disk2D innerRadius='0.5'/>", "<Rectangle2D/>",
    "<TriangleSet2D vertices='0 0 1 0 0 1 1 1 2 1 1 2 5 5'/>",
]))


def cases(graph):
    values = evaluate(graph, 0.0)
    for node in graph.walk():
        if node.type_name in tess.BUILDERS:
            for segments in ((8, 12, 64, 512) if node.type_name in tess.CURVED else (0,)):
                yield node, values, segments


def test_every_builder_is_covered_here():
    graph = x3dtrace.loads(EVERY).graph
    assert {node.type_name for node, _, _ in cases(graph)} == set(tess.BUILDERS)


def test_the_bound_is_never_below_the_triangles_made():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        graph = x3dtrace.loads(EVERY).graph
        for node, values, segments in cases(graph):
            made = tess.tessellate(node, values, segments).n_triangles
            bound = tess.triangle_bound(node, values, segments)
            if node.type_name == "Text":
                assert bound is None                   # glyph outlines: not known before
                continue
            assert made <= bound, (node.type_name, segments, made, bound)


def test_the_bounds_hold_on_the_repository_scenes():
    files = sorted(glob.glob(str(ROOT / "scenes" / "**" / "*.x3d*"), recursive=True))
    checked = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for path in files:
            try:
                graph = x3dtrace.load(path).graph
            except x3dtrace.X3DError:
                continue
            for node, values, segments in cases(graph):
                bound = tess.triangle_bound(node, values, segments)
                if bound is not None:
                    made = tess.tessellate(node, values, segments).n_triangles
                    assert made <= bound, (path, node.type_name, segments)
                    checked += 1
    assert checked > 50


@pytest.mark.parametrize("body, expected", [
    ("<IndexedFaceSet coordIndex='0 1 2 -1 0 1 2 3 -1 0 1'/>", 1 + 2),
    ("<IndexedTriangleSet index='0 1 2 3 4 5 6'/>", 2),
    ("<TriangleStripSet stripCount='5 3'/>", 0),              # no coord: nothing
    ("<ElevationGrid xDimension='1000000' zDimension='1000000' height='0 0 0 0'/>", 8),
    ("<Extrusion crossSection='0 0 1 0 1 1' spine='0 0 0 0 1 0'/>", 2 * 3 * 2 + 2 * 3),
])
def test_the_bound_reads_the_fields_not_a_guess(body, expected):
    graph = x3dtrace.loads(x3d(f"<Shape>{body}</Shape>")).graph
    (node, values, segments), = cases(graph)
    assert tess.triangle_bound(node, values, segments) == expected


def test_the_bound_of_a_million_faces_takes_milliseconds():
    faces = " ".join(["0 1 2 -1"] * 1_000_000)
    graph = x3dtrace.loads(x3d(f"<Shape><IndexedFaceSet coordIndex='{faces}'/></Shape>")).graph
    (node, values, segments), = cases(graph)
    start = time.perf_counter()
    assert tess.triangle_bound(node, values, segments) == 1_000_000
    assert time.perf_counter() - start < 0.5
