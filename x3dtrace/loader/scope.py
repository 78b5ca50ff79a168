"""What the XML loader, PROTO expansion and the Script loader share: one file's
scope (DEF names, ROUTEs, prototypes), element names, version and field rules."""

from __future__ import annotations

import dataclasses

from lxml import etree

from x3dtrace.model.errors import FileLoc, warn
from x3dtrace.model.nodes import Access, Node

#: Deepest element nesting read, counted across Inline files (libxml2's own default;
#: it also bounds the loader's and the flattener's recursion).  A USE counts the
#: nesting of the node it names, as flatten walks it there again.
MAX_NESTING = 256

#: Nesting charged on top of an element's own for the node paths through the loader
#: that cost more Python frames per level than an element's two (``element`` and
#: ``_element``): a ProtoInstance's ``fieldValue`` and default nodes, a Script's node
#: fields (five to seven frames a level).  So each unit of :data:`MAX_NESTING` costs at
#: most two frames and a document nested to the limit stays far below Python's
#: recursion limit (1000): the nesting error comes first, never a RecursionError.
EXTRA_NESTING = 3


def local_name(tag) -> str:
    return etree.QName(tag).localname if isinstance(tag, str) else ""


def file_version(root, path: str) -> tuple[int, int]:
    text = root.get("version") or "3.3"
    try:
        major, minor = (int(x) for x in text.split(".")[:2])
    except ValueError:
        warn(f"unknown X3D version {text!r}; reading it as 4.0", FileLoc(path, root.sourceline),
             "X3D", "version")
        return (4, 0)
    return (major, minor)


@dataclasses.dataclass
class FileScope:
    """What one file's parse accumulates: its DEF names and ROUTE elements."""

    path: str
    version: tuple[int, int]
    defs: dict[str, Node] = dataclasses.field(default_factory=dict)
    route_elements: list = dataclasses.field(default_factory=list)
    protos: dict = dataclasses.field(default_factory=dict)   # name → proto.ProtoDecl
    instance: object = None     # the proto.Instance whose body this scope builds
    exports: dict = dataclasses.field(default_factory=dict)  # EXPORT AS name → Node
    dropped: set = dataclasses.field(default_factory=set)    # DEF names of ignored nodes


#: Node fields whose nodes have another default containerField than the field's name.
_FIELD_CONTAINER = {"addChildren": "children", "removeChildren": "children",
                    "proxy": "children", "backMaterial": "material", "value_nodes": "metadata",
                    "targetObject": "children",
                    # H-Anim humanoid lists
                    "skeleton": "children", "skin": "children", "joints": "children",
                    "segments": "children", "sites": "children", "viewpoints": "children",
                    "skinCoord": "coord", "skinBindingCoords": "coord",
                    "skinNormal": "normal", "skinBindingNormals": "normal"}


#: LoadSensor.watchList takes any node with a url (Inline, textures, sounds).
_WATCHABLE = {"children", "texture", "source"}


def accepts(field_name: str, child_type) -> bool:
    """Can a node of ``child_type`` fill node field ``field_name``?

    A node type's default containerField names the fields it belongs in (Box →
    geometry); the exceptions are listed in ``_FIELD_CONTAINER``, X3D 4 texture
    fields (``diffuseTexture``…) take textures, and ``navigationInfo`` a
    NavigationInfo.
    """
    if field_name == "navigationInfo":
        return child_type.name == "NavigationInfo"
    if field_name == "watchList":
        return child_type.container_field in _WATCHABLE
    want = _FIELD_CONTAINER.get(field_name) or (
        "texture" if field_name.endswith("Texture") else field_name)
    return child_type.container_field == want


def event_field(node: Node, name: str, output: bool):
    """The field an event name addresses (``set_x``/``x_changed`` aliases), or None."""
    ok = (Access.OUT, Access.INOUT) if output else (Access.IN, Access.INOUT)
    spec = node.type.field(name)
    if spec is not None and spec.access in ok:
        return spec
    base = name[4:] if (not output and name.startswith("set_")) else \
        name[:-8] if (output and name.endswith("_changed")) else None
    if base:
        spec = node.type.field(base)
        if spec is not None and spec.access is Access.INOUT:
            return spec
    return None


def names_a_field(node: Node, name: str) -> bool:
    """Does ``name`` name a field of ``node`` at all (itself, or ``set_x``/``x_changed``
    of a field ``x``), whatever its access?  A ROUTE naming none is skipped with a
    warning, as browsers do; one naming a field of the wrong access is an error."""
    if node.type.field(name) is not None:
        return True
    for prefix, suffix in (("set_", ""), ("", "_changed")):
        if name.startswith(prefix) and name.endswith(suffix) and len(name) > len(prefix + suffix):
            base = name[len(prefix):len(name) - len(suffix)]
            if node.type.field(base) is not None:
                return True
    return False


def warn_missing_field(node: Node, name: str, output: bool, loc) -> None:
    """The warning for a ROUTE naming a field ``node`` lacks: the ROUTE is skipped."""
    kind = "output" if output else "input"
    warn(f"{node.label()} has no {kind} field {name!r}; the ROUTE is skipped", loc, "ROUTE",
         "fromField" if output else "toField")
