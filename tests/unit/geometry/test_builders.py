"""Every geometry node type declared in model/nodes.py finds its builder by one registry
lookup: tessellate.BUILDERS for meshes, lines.LINE_BUILDERS for line and point geometry
(role "lines"), or it is listed here as unsupported."""

from x3dtrace.geometry import lines
from x3dtrace.geometry import tessellate as tess
from x3dtrace.model.nodes import REGISTRY

#: Geometry node types declared but drawn by no builder (none today).
UNSUPPORTED: set[str] = set()

GEOMETRY = {name for name, t in REGISTRY.items() if "geometry" in t.roles}
LINES = {name for name, t in REGISTRY.items() if "lines" in t.roles}


def test_every_geometry_node_type_has_a_builder():
    missing = {name for name in GEOMETRY - UNSUPPORTED
               if name not in (lines.LINE_BUILDERS if name in LINES else tess.BUILDERS)}
    assert not missing, f"geometry nodes without a builder: {sorted(missing)}"


def test_every_builder_is_for_a_declared_geometry_node_type():
    assert set(tess.BUILDERS) <= GEOMETRY - LINES
    assert set(lines.LINE_BUILDERS) <= GEOMETRY
    assert not UNSUPPORTED & (set(tess.BUILDERS) | set(lines.LINE_BUILDERS))


def test_line_roles_and_curved_primitives():
    assert LINES <= GEOMETRY
    assert set(lines.LINE_NODES) == set(lines.LINE_BUILDERS)
    assert tess.CURVED == {"Sphere", "Cone", "Cylinder"}
    assert all(tess.BUILDERS[name].radius is not None for name in tess.CURVED)


def test_node_containers_match_roles():
    """A node type that fills a Shape's geometry field is one with role "geometry"."""
    assert {n for n, t in REGISTRY.items() if t.container_field == "geometry"} == GEOMETRY
