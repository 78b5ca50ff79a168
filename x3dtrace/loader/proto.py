"""Prototypes (ISO/IEC 19775-1 4.4.4): ProtoDeclare, ExternProtoDeclare, ProtoInstance.

Prototypes are expanded while loading, so the rest of x3dtrace only ever sees
built-in nodes.  Each ProtoInstance becomes a fresh copy of its ProtoBody,
built by the ordinary loader (:mod:`x3dtrace.loader.xml`) in a scope of its own:

* DEF names inside a body are private to each instance; ROUTEs inside the
  body connect that instance's nodes.
* ``<IS><connect nodeField protoField/></IS>`` gives a body node's field the
  instance's value of an interface field (``fieldValue`` or the declared
  default); ROUTEs to and from an interface field reach the connected fields.
* The instance *is* its body's first node (its type decides where the
  instance may go, e.g. a ``geometry`` field); the other body nodes are built
  (their ROUTEs and TimeSensors work: ``SceneGraph.unrendered``) but, as the
  standard says, not rendered.
* ExternProtoDeclare reads a local file ``"file.x3d#Name"`` with the same URL
  rules and folder limits as Inline.

Expansion is bounded: a prototype that instantiates itself is an error, and
the total number of elements expanded is capped (:data:`MAX_EXPANDED`), and
each level of expansion counts against the loader's nesting limit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from x3dtrace.loader.scope import (
    EXTRA_NESTING,
    FileScope,
    event_field,
    file_version,
    local_name,
    names_a_field,
    warn_missing_field,
)
from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc, X3DError, warn
from x3dtrace.model.nodes import Access, Node, Route
from x3dtrace.model.urls import is_file, quiet

#: Element names this module handles (the loader hands them over).
ELEMENTS = {"ProtoDeclare", "ExternProtoDeclare", "ProtoInstance", "IS", "connect",
            "fieldValue", "field", "ProtoInterface", "ProtoBody"}

#: Most elements copied by prototype expansion in one load (a guard against
#: exponential nesting: ten instances of a body of ten instances of …).
MAX_EXPANDED = 200_000

#: Nesting charged per level of prototype expansion, on top of the elements
#: themselves: each level costs several Python frames, and the loader's
#: element-nesting bound (parse.MAX_NESTING) must keep them below the
#: interpreter's recursion limit.
_NESTING_PER_INSTANCE = 3

_ACCESS = {a.value: a for a in Access}
# VRML97 spellings, as the Classic encoding reader passes them on.
_ACCESS.update({"field": Access.INIT, "exposedField": Access.INOUT, "eventIn": Access.IN,
                "eventOut": Access.OUT})


@dataclasses.dataclass
class ProtoField:
    """One interface field: type, access, and its default (a value, or node elements)."""

    name: str
    type: F.FieldType
    access: Access
    default: object
    node_elements: tuple = ()
    loc: FileLoc | None = None


@dataclasses.dataclass
class ProtoDecl:
    """A declared prototype: interface, body elements, and the scope it was declared in."""

    name: str
    fields: dict[str, ProtoField]
    body: tuple
    path: str
    version: tuple[int, int]
    protos: dict            # prototypes visible in the body (the declaring file's)
    loc: FileLoc
    size: int               # elements in the body, counted against MAX_EXPANDED


@dataclasses.dataclass
class Instance:
    """One expanded ProtoInstance: its field values and where each field is connected."""

    decl: ProtoDecl
    values: dict
    connections: dict = dataclasses.field(default_factory=dict)   # field → [(node, name)]


@dataclasses.dataclass
class _State:
    expanded: int = 0
    active: list = dataclasses.field(default_factory=list)        # decls being expanded
    instances: dict = dataclasses.field(default_factory=dict)     # id(node) → [Instance]
    private: set = dataclasses.field(default_factory=set)         # ids of body DEF nodes
    unrendered: list = dataclasses.field(default_factory=list)    # body nodes after the first
    extern_files: dict = dataclasses.field(default_factory=dict)  # path → protos dict
    loading: set = dataclasses.field(default_factory=set)


def _state(loader) -> _State:
    state = getattr(loader, "proto_state", None)
    if state is None:
        state = loader.proto_state = _State()
    return state


def private_nodes(loader) -> set:
    """ids of nodes whose DEF name lives inside a prototype body (not the file's)."""
    state = getattr(loader, "proto_state", None)
    return state.private if state is not None else set()


def unrendered_nodes(loader) -> tuple:
    """Body nodes after each instance's first: in events, not in the hierarchy."""
    state = getattr(loader, "proto_state", None)
    return tuple(state.unrendered) if state is not None else ()


def _local(elem) -> str:
    return local_name(elem.tag)


def _loc(scope, elem) -> FileLoc:
    return FileLoc(scope.path, elem.sourceline or 0)


def element(loader, elem, scope, depth, stack):
    """Handle one prototype element met where a node may stand; the node or None."""
    name = _local(elem)
    if name == "ProtoDeclare":
        decl = declare(loader, elem, scope)
        scope.protos[decl.name] = decl
        return None
    if name == "ExternProtoDeclare":
        extern(loader, elem, scope, depth, stack)
        return None
    if name == "ProtoInstance":
        return instance(loader, elem, scope, depth, stack)
    if name == "IS":
        if scope.instance is None:
            warn("<IS> outside a ProtoBody; ignored", _loc(scope, elem), "IS")
        return None                           # connections are applied by connect()
    warn(f"<{name}> is out of place here; ignored", _loc(scope, elem), name)
    return None


# -- declarations ------------------------------------------------------------------
def _zero(ftype: F.FieldType):
    """The value of a field declared without one (ISO/IEC 19775-1 5: zero, empty)."""
    if ftype.is_node or ftype.multi or ftype.kind == "image":
        return ftype.frozen(None)
    if ftype.kind == "bool":
        return False
    if ftype.kind == "string":
        return ""
    return ftype.frozen(0 if ftype.width == 1 else np.zeros(ftype.width))


def interface_field(elem, scope, label: str, with_values: bool) -> ProtoField:
    """One ``<field name type accessType value>`` of a prototype or Script."""
    loc = _loc(scope, elem)
    name = elem.get("name")
    if not name:
        raise X3DError("<field> lacks a name", loc, label)
    type_name = elem.get("type")
    ftype = F.BY_NAME.get(type_name or "")
    if ftype is None:
        raise X3DError(f"field {name!r} has unknown type {type_name!r}", loc, label, name)
    access_text = elem.get("accessType") or "initializeOnly"
    access = _ACCESS.get(access_text)
    if access is None:
        raise X3DError(f"field {name!r} has unknown accessType {access_text!r}", loc, label,
                       name)
    default = _zero(ftype)
    text = elem.get("value")
    nodes = ()
    if ftype.is_node:
        if text is not None and text.strip() not in ("", "NULL"):
            raise X3DError(f"{ftype.name} field {name!r} takes child nodes, not a value", loc,
                           label, name)
        nodes = tuple(c for c in elem if _local(c))
    elif text is not None and with_values:
        try:
            default = ftype.parse(text)
        except F.FieldParseError as exc:
            raise X3DError(f"bad {ftype.name} value: {exc}", loc, label, name) from None
    return ProtoField(name, ftype, access, default, nodes, loc)


def declare(loader, elem, scope) -> ProtoDecl:
    """A ProtoDeclare element → :class:`ProtoDecl` (checked, not yet expanded)."""
    loc = _loc(scope, elem)
    name = elem.get("name")
    if not name:
        raise X3DError("ProtoDeclare lacks a name", loc, "ProtoDeclare", "name")
    fields, body = {}, None
    for child in elem:
        kind = _local(child)
        if kind == "ProtoInterface":
            for field in child:
                if _local(field) == "field":
                    spec = interface_field(field, scope, f"ProtoDeclare {name!r}", with_values=True)
                    fields[spec.name] = spec
                elif _local(field):
                    warn(f"<{_local(field)}> in a ProtoInterface; ignored", _loc(scope, field),
                         f"ProtoDeclare {name!r}")
        elif kind == "ProtoBody":
            body = tuple(c for c in child if _local(c))
        elif kind and kind != "IS":
            warn(f"<{kind}> in a ProtoDeclare; ignored", _loc(scope, child),
                 f"ProtoDeclare {name!r}")
    if body is None:
        raise X3DError("ProtoDeclare has no <ProtoBody>", loc, f"ProtoDeclare {name!r}")
    size = sum(1 for b in body for _ in b.iter())
    return ProtoDecl(name, fields, body, scope.path, scope.version, scope.protos, loc, size)


def extern(loader, elem, scope, depth, stack) -> None:
    """ExternProtoDeclare: find the named ProtoDeclare in a local file and register it."""
    loc = _loc(scope, elem)
    name = elem.get("name")
    label = f"ExternProtoDeclare {name!r}"
    if not name:
        raise X3DError("ExternProtoDeclare lacks a name", loc, "ExternProtoDeclare", "name")
    try:
        urls = F.MFString.parse(elem.get("url") or "")
    except F.FieldParseError as exc:
        raise X3DError(f"bad url: {exc}", loc, label, "url") from None
    declared = [interface_field(c, scope, f"ExternProtoDeclare {name!r}", with_values=False) for c in elem
                if _local(c) == "field"]
    base = loader.base_of(scope)
    for url in urls:
        file_part, _, wanted = url.partition("#")
        if not file_part:                          # "#Name": a prototype of this file
            decl = scope.protos.get(wanted)
            if decl is not None:
                break
            continue
        target = loader.resolve_url(file_part, base, loc, label)
        if target is None or not is_file(target, file_part, loc, label, quiet):
            continue
        protos = _extern_file(loader, target, depth, stack, loc, label)
        loader.record(target, file_part, base, loc, label)
        decl = protos.get(wanted) if wanted else next(iter(protos.values()), None)
        if decl is None:
            raise X3DError(f"{target.name} declares no prototype {wanted or '(any)'!r}", loc,
                           label, "url")
        break
    else:
        # As browsers do: the declaration stays unavailable, its instances are skipped.
        warn(f"no prototype file found (tried {', '.join(map(repr, urls)) or 'nothing'}); "
             f"instances of {name!r} are ignored", loc, label, "url")
        scope.protos[name] = None
        return
    for spec in declared:
        real = decl.fields.get(spec.name)
        if real is None or real.type is not spec.type:
            raise X3DError(f"field {spec.name!r} ({spec.type.name}) is not in the interface of "
                           f"{decl.name!r} in {Path(decl.path).name}", spec.loc, label, spec.name)
    scope.protos[name] = decl


def _extern_file(loader, target: Path, depth, stack, loc, label) -> dict:
    """The prototypes a local file declares at its Scene's top level (cached per file)."""
    state = _state(loader)
    key = str(target)
    if key in state.extern_files:
        return state.extern_files[key]
    if key in state.loading or key in stack:
        raise X3DError(f"ExternProtoDeclare reaches {target.name} again (a cycle)", loc, label,
                       "url")
    if len(state.loading) + depth + 1 > loader.options.max_inline_depth:
        raise X3DError(f"prototype files nest deeper than {loader.options.max_inline_depth}",
                       loc, label, "url")
    state.loading.add(key)
    try:
        root = loader.parse_document(loader.read_bytes(target, loc, label), key)
        file_scope = FileScope(key, file_version(root, key))
        for part in root:
            if _local(part) != "Scene":
                continue
            for child in part:
                if _local(child) in ("ProtoDeclare", "ExternProtoDeclare"):
                    element(loader, child, file_scope, depth + 1, stack + (key,))
    finally:
        state.loading.discard(key)
    state.extern_files[key] = file_scope.protos
    return file_scope.protos


# -- instances ---------------------------------------------------------------------
def build_nodes(loader, elems, scope, depth, stack) -> list:
    """The nodes of ``elems`` (a fieldValue's, a field's default, a Script field's),
    built one level deeper with :data:`~x3dtrace.loader.scope.EXTRA_NESTING` charged
    for the frames this path costs."""
    loader.nesting += EXTRA_NESTING
    try:
        built = [loader.element(e, scope, depth, stack, parent=None) for e in elems]
    finally:
        loader.nesting -= EXTRA_NESTING
    return [n for n in built if n is not None]


def _field_value(loader, fv, decl, values, scope, depth, stack, label):
    loc = _loc(scope, fv)
    name = fv.get("name")
    spec = decl.fields.get(name or "")
    if spec is None:
        raise X3DError(f"prototype {decl.name!r} has no field {name!r}", loc, label,
                       name or "fieldValue")
    if spec.access in (Access.IN, Access.OUT):
        warn(f"{spec.access.value} field cannot be given a value; ignored", loc, label, name)
        return
    if spec.type.is_node:
        nodes = build_nodes(loader, [c for c in fv if _local(c)], scope, depth, stack)
        if spec.type.multi:
            values[name] = tuple(nodes)
        else:
            if len(nodes) > 1:
                warn(f"{len(nodes)} nodes given for single-node field; the first is used",
                     loc, label, name)
            values[name] = nodes[0] if nodes else None
        return
    text = fv.get("value")
    if text is None:
        raise X3DError("<fieldValue> lacks a value", loc, label, name)
    try:
        values[name] = spec.type.parse(text)
    except F.FieldParseError as exc:
        raise X3DError(f"bad {spec.type.name} value: {exc}", loc, label, name) from None


def instance(loader, elem, scope, depth, stack) -> Node | None:
    """Expand a ProtoInstance into a fresh copy of its body; the body's first node."""
    loc = _loc(scope, elem)
    use = elem.get("USE")
    if use is not None:
        node = scope.defs.get(use)
        if node is None:
            raise X3DError(f"USE {use!r} names no DEF before it in this file", loc,
                           "ProtoInstance", "USE")
        loader.grown(node, None, loc, f"ProtoInstance USE {use!r}")
        return node
    name = elem.get("name")
    label = f"ProtoInstance {name!r}"
    if name in scope.protos and scope.protos[name] is None:
        warn(f"{label} ignored: its ExternProtoDeclare was not found", loc, "ProtoInstance",
             "name")
        if elem.get("DEF"):
            scope.dropped.add(elem.get("DEF"))
        return None
    decl = scope.protos.get(name or "")
    if decl is None:
        known = ", ".join(sorted(scope.protos)) or "none"
        raise X3DError(f"unknown prototype {name!r} (declared here: {known})", loc,
                       "ProtoInstance", "name")
    state = _state(loader)
    if any(d is decl for d in state.active):
        raise X3DError(f"prototype {decl.name!r} instantiates itself (recursion)", loc, label)
    state.expanded += decl.size
    if state.expanded > MAX_EXPANDED:
        raise X3DError(f"prototype expansion exceeds {MAX_EXPANDED} elements", loc, label)

    # Interface values: declared defaults (node defaults built afresh), then fieldValues.
    values = {}
    for spec in decl.fields.values():
        if spec.type.is_node and spec.node_elements:
            default_scope = FileScope(decl.path, decl.version)
            default_scope.protos = decl.protos
            nodes = build_nodes(loader, spec.node_elements, default_scope, depth, stack)
            values[spec.name] = tuple(nodes) if spec.type.multi else (nodes[0] if nodes else None)
        else:
            values[spec.name] = spec.default
    inner_is = []
    for child in elem:
        kind = _local(child)
        if kind == "fieldValue":
            _field_value(loader, child, decl, values, scope, depth, stack, label)
        elif kind == "IS":
            inner_is.append(child)
        elif kind:
            warn(f"<{kind}> in a ProtoInstance; ignored (give values with <fieldValue>)",
                 _loc(scope, child), label)
    inst = Instance(decl, values)
    # A ProtoInstance inside another body may take its fields from the outer interface.
    outer_links = _instance_is(inner_is, inst, scope, label) if inner_is else []

    body_scope = FileScope(decl.path, decl.version)
    body_scope.protos = dict(decl.protos)
    body_scope.instance = inst
    state.active.append(decl)
    loader.nesting += _NESTING_PER_INSTANCE
    try:
        nodes = [n for n in (loader.element(b, body_scope, depth, stack, parent=None)
                             for b in decl.body) if n is not None]
        loader.resolve_routes(body_scope)
    finally:
        loader.nesting -= _NESTING_PER_INSTANCE
        state.active.pop()
    for node in body_scope.defs.values():
        state.private.add(id(node))
    if not nodes:
        warn(f"prototype {decl.name!r} has no node in its body; the instance is empty", loc,
             label)
        return None
    first = nodes[0]
    state.unrendered.extend(nodes[1:])
    state.instances.setdefault(id(first), []).append(inst)
    for outer_field, field in outer_links:
        scope.instance.connections.setdefault(outer_field, []).extend(
            inst.connections.get(field, []))
    def_name = elem.get("DEF")
    if def_name:
        first.def_name = def_name
        state.private.discard(id(first))
        scope.defs[def_name] = first
    return first


def _check_is(node_spec_type, node_access, proto_field: ProtoField, where, loc, label):
    if node_spec_type is not proto_field.type:
        raise X3DError(f"IS connects {where} ({node_spec_type.name}) to prototype field "
                       f"{proto_field.name!r} ({proto_field.type.name}): the types differ",
                       loc, label)
    if node_access is not Access.INOUT and node_access is not proto_field.access:
        raise X3DError(f"IS connects {node_access.value} {where} to {proto_field.access.value} "
                       f"prototype field {proto_field.name!r}", loc, label)


def _connects(is_elems, scope, label):
    for is_elem in is_elems:
        for conn in is_elem:
            if _local(conn) != "connect":
                continue
            cloc = _loc(scope, conn)
            node_field, proto_field = conn.get("nodeField"), conn.get("protoField")
            if not node_field or not proto_field:
                raise X3DError("<connect> needs nodeField and protoField", cloc, label, "IS")
            spec = scope.instance.decl.fields.get(proto_field)
            if spec is None:
                raise X3DError(f"prototype {scope.instance.decl.name!r} has no field "
                               f"{proto_field!r}", cloc, label, node_field)
            yield cloc, node_field, spec


def _instance_is(is_elems, inst, scope, label):
    """IS inside a ProtoInstance (nested prototypes): copy outer values in; the links."""
    links = []
    for cloc, node_field, outer in _connects(is_elems, scope, label):
        inner = inst.decl.fields.get(node_field)
        if inner is None:
            raise X3DError(f"prototype {inst.decl.name!r} has no field {node_field!r}", cloc,
                           label, node_field)
        _check_is(inner.type, inner.access, outer, f"field {node_field!r}", cloc, label)
        if outer.access.readable_at_load and inner.access.readable_at_load:
            inst.values[node_field] = scope.instance.values[outer.name]
        links.append((outer.name, node_field))
    return links


def connect(loader, elem, node: Node, scope) -> None:
    """Apply a body node's ``<IS>`` connections from the instance's field values."""
    is_elems = [c for c in elem if _local(c) == "IS"]
    if not is_elems:
        return
    inst = scope.instance
    label = node.label()
    for cloc, node_field, spec in _connects(is_elems, scope, label):
        target = node.type.field(node_field)
        if target is None and spec.access in (Access.IN, Access.OUT):
            target = event_field(node, node_field, output=spec.access is Access.OUT)
        if target is None:
            raise X3DError(f"{node.type_name} has no field {node_field!r}", cloc, label,
                           node_field)
        _check_is(target.type, target.access, spec, f"{node.type_name}.{target.name}", cloc,
                  label)
        if spec.access.readable_at_load and target.access.readable_at_load:
            node.values[target.name] = inst.values[spec.name]
        inst.connections.setdefault(spec.name, []).append((node, target.name))


# -- ROUTEs to and from interface fields ---------------------------------------------
def route(loader, src, from_field, dst, to_field, loc) -> bool:
    """Resolve a ROUTE that names a prototype instance's interface field.

    Returns False when neither end is such a field (the loader then resolves the
    ROUTE as usual).  Otherwise adds one Route per connected inner field.
    """
    state = getattr(loader, "proto_state", None)
    if state is None:
        return False

    def ends(node, field, output):
        for inst in reversed(state.instances.get(id(node), [])):
            spec = inst.decl.fields.get(field)
            if spec is None and output and field.endswith("_changed"):
                spec = inst.decl.fields.get(field[:-8])
            if spec is None and not output and field.startswith("set_"):
                spec = inst.decl.fields.get(field[4:])
            if spec is not None:
                ok = (Access.OUT, Access.INOUT) if output else (Access.IN, Access.INOUT)
                if spec.access not in ok:
                    raise X3DError(f"prototype field {spec.name!r} of {node.label()} is "
                                   f"{spec.access.value}", loc, "ROUTE",
                                   "fromField" if output else "toField")
                return inst, spec, inst.connections.get(spec.name, [])
        return None

    src_end, dst_end = ends(src, from_field, True), ends(dst, to_field, False)
    if src_end is None and dst_end is None:
        return False
    if src_end is not None:
        sources = [(n, f) for n, f in src_end[2]]
        out_type = src_end[1].type
    else:
        spec = event_field(src, from_field, output=True)
        if spec is None and not names_a_field(src, from_field):
            warn_missing_field(src, from_field, True, loc)
            return True
        if spec is None:
            raise X3DError(f"{src.label()} has no output field {from_field!r}", loc, "ROUTE",
                           "fromField")
        sources, out_type = [(src, spec.name)], spec.type
    if dst_end is not None:
        targets = [(n, f) for n, f in dst_end[2]]
        in_type = dst_end[1].type
    else:
        spec = event_field(dst, to_field, output=False)
        if spec is None and not names_a_field(dst, to_field):
            warn_missing_field(dst, to_field, False, loc)
            return True
        if spec is None:
            raise X3DError(f"{dst.label()} has no input field {to_field!r}", loc, "ROUTE",
                           "toField")
        targets, in_type = [(dst, spec.name)], spec.type
    if out_type is not in_type:
        raise X3DError(f"type mismatch: {src.label()}.{from_field} is {out_type.name}, "
                       f"{dst.label()}.{to_field} is {in_type.name}", loc, "ROUTE")
    if not sources or not targets:
        warn("the prototype field is connected to nothing inside the body; the ROUTE does "
             "nothing", loc, "ROUTE")
    for s_node, s_field in sources:
        for t_node, t_field in targets:
            loader.routes.append(Route(s_node, s_field, t_node, t_field, loc))
    return True
