"""Read X3D files (XML encoding) into a :class:`~x3dtrace.model.nodes.SceneGraph`.

The only module that parses XML (lxml; expat for the prolog check) or sees
attribute strings.  It resolves DEF/USE to shared instances, attaches
children by containerField, loads Inline files, checks ROUTEs, and reports
every problem with file:line, node and field (:mod:`x3dtrace.model.errors`).
Classic VRML files (.x3dv, .wrl) arrive as the same element tree from
:mod:`x3dtrace.loader.classic`; prototypes are expanded by :mod:`x3dtrace.loader.proto`.

Untrusted input: no DTD or external entity is ever loaded (a resolver
answers every request libxml2 makes with nothing), entity declarations are
refused before libxml2 sees them, no URL is fetched, Inline files must lie
under the scene's folder (or a folder the caller allows), and file size,
Inline depth and element nesting are bounded.
"""

from __future__ import annotations

import dataclasses
import os
import xml.parsers.expat as expat
import zlib
from pathlib import Path

from lxml import etree

from x3dtrace.loader import classic, proto, script_decl
from x3dtrace.loader.scope import (
    MAX_NESTING,
    FileScope,
    accepts,
    event_field,
    file_version,
    local_name,
    names_a_field,
    warn_missing_field,
)
from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc, X3DError, warn
from x3dtrace.model.nodes import REGISTRY, Access, Node, Route, SceneGraph
from x3dtrace.model.urls import FileRead, is_file, quiet, resolve_local


@dataclasses.dataclass(frozen=True)
class LoadOptions:
    """Limits and permissions for loading.

    allow_outside : extra folders Inline (and later texture) URLs may reach
    max_file_bytes : largest scene or Inline file read (a pipe is read up to it; a
        device such as ``/dev/zero`` is refused)
    max_inline_depth : deepest chain of nested Inline files
    max_nodes : most nodes the scene may instantiate: every node of every file, each
        USE counted as the copy of its subtree that rendering walks, each Inline file
        and prototype instance as often as it is loaded.  Counted while the scene
        grows, so a small file whose DEF/USE or Inline graph doubles at every level
        fails fast, naming the node where the count crossed the limit.
        ``x3dtrace.load(path, max_nodes=N)`` raises it.
    """

    allow_outside: tuple[str, ...] = ()
    max_file_bytes: int = 1 << 30
    max_inline_depth: int = 16
    max_nodes: int = 500_000


_IGNORED_ATTRIBUTES = {"DEF", "USE", "containerField", "class", "id", "style"}
_HEAD_ELEMENTS = {"head", "meta", "component", "unit", "Scene"}


#: File name endings of scene files x3dtrace reads: XML, Classic VRML (X3D and VRML97),
#: and their gzipped forms (any ``*.gz``; the content decides the encoding).
SCENE_SUFFIXES = (".x3d", ".x3dv", ".wrl", ".x3dz", ".x3dvz", ".wrz", ".gz")


class _NoExternal(etree.Resolver):
    """Answer every external resource libxml2 asks for (DTD, entity) with nothing."""

    def resolve(self, system_url, public_id, context):
        return self.resolve_string("", context)


def _parser(huge: bool) -> etree.XMLParser:
    # collect_ids must stay at its default: with collect_ids=False libxml2 loads an
    # external DTD (a local file, or a network error) despite load_dtd=False.
    # huge_tree lifts libxml2's 10 MB limit on one attribute (a big coordIndex); it is
    # used only once _check_prolog has seen that the file declares no entity, since it
    # also lifts the entity-amplification limit.
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             dtd_validation=False, huge_tree=huge, remove_comments=True,
                             remove_pis=True)
    parser.resolvers.add(_NoExternal())
    return parser


class _PrologDone(Exception):
    pass


def _check_prolog(data: bytes, path: str) -> bool:
    """Read the document up to its root element with expat; refuse entity declarations.

    Returns True when the prolog was read and declares no entity, False when expat
    could not read it (an encoding it lacks, bad XML): the caller then parses with
    libxml2's limits on (no huge_tree), which also reports the error.
    """
    reader = expat.ParserCreate()
    reader.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)

    def entity(name, is_parameter, *_):
        raise X3DError(f"entity declarations are not allowed in X3D files (<!ENTITY "
                       f"{'% ' if is_parameter else ''}{name} …>)",
                       FileLoc(path, reader.CurrentLineNumber))

    def root(*_):
        raise _PrologDone

    reader.EntityDeclHandler = entity
    reader.StartElementHandler = root
    try:
        for start in range(0, len(data), 1 << 16):
            reader.Parse(data[start:start + (1 << 16)], False)
        reader.Parse(b"", True)
    except _PrologDone:
        return True
    except X3DError:
        raise
    except (expat.ExpatError, ValueError, LookupError):   # ValueError: multi-byte codecs
        return False
    return False


class _Loader:
    def __init__(self, options: LoadOptions, root_dir: Path):
        self.options = options
        self.allowed = [root_dir.resolve()] + [Path(p).resolve() for p in options.allow_outside]
        self.routes: list[Route] = []
        self.unsupported_seen: set[tuple[str, str]] = set()
        self.inline_exports: dict[int, dict] = {}    # Inline node serial → its file's EXPORTs
        self.last_exports: dict = {}                 # EXPORTs of the file loaded last
        self.nesting = 0
        self.files: dict[tuple, FileRead] = {}       # every file read (the record)
        self.documents: dict[str, object] = {}      # resolved path → parsed root element
        self.resolved: dict[tuple, Path | None] = {}  # (url, base) → resolve_url's answer
        self.instantiated = 0                        # nodes built + USE copies, so far
        self.static_inlines: dict[str, tuple] = {}   # path → (roots, Inline depth below)
        self.deepest = 0                             # deepest Inline depth loaded so far
        self.scripts = 0                             # Script nodes built
        self.extents: dict[int, tuple[int, int]] = {}   # serial → (nodes, height) walked
        self.node_fields: dict = {}                  # for _child_nodes

    # -- expansion bound -----------------------------------------------------------
    def extent(self, node: Node) -> tuple[int, int]:
        """(nodes, height) of ``node``'s subtree as rendering walks it: every shared
        node counted once per place it appears.  Memoised per node (a node never changes
        once built); iterative, so no depth reaches Python's recursion limit."""
        known = self.extents
        got = known.get(node.serial)
        if got is not None:
            return got
        size, height = 1, 1
        for child in _child_nodes(node, self.node_fields):   # the usual case: children known
            got = known.get(child.serial)
            if got is None:
                break
            size += got[0]
            height = max(height, got[1] + 1)
        else:
            known[node.serial] = (size, height)
            return size, height
        stack, opened = [(node, False)], set()
        while stack:
            item, expanded = stack.pop()
            if item.serial in known:
                continue
            children = _child_nodes(item, self.node_fields)
            if not expanded:
                if item.serial in opened:        # a cycle (never built so): not walked twice
                    continue
                opened.add(item.serial)
                stack.append((item, True))
                stack.extend((c, False) for c in children if c.serial not in known)
                continue
            size, height = 1, 1
            for child in children:
                c_size, c_height = known.get(child.serial, (1, 1))
                size += c_size
                height = max(height, c_height + 1)
            known[item.serial] = (size, height)
        return known[node.serial]

    def grown(self, node: Node, added: int | None, loc: FileLoc, label: str | None) -> None:
        """Count ``added`` instantiated nodes for ``node`` (1 when it is built; None: its
        subtree's size, when a USE names it) and check the limits: the scene's
        instantiated size (:attr:`LoadOptions.max_nodes`) and the nesting depth,
        a USE's subtree included (:data:`~x3dtrace.loader.scope.MAX_NESTING`)."""
        size, height = self.extent(node)
        self.instantiated += size if added is None else added
        limit = self.options.max_nodes
        if self.instantiated > limit or size > limit:
            raise X3DError(f"the scene expands to more than {limit} nodes here (each USE, "
                           "Inline and prototype instance counted as the copy rendering "
                           "walks; raise the limit with x3dtrace.load(path, max_nodes=N))",
                           loc, label)
        if self.nesting - 1 + height > MAX_NESTING:
            raise X3DError(f"elements nest deeper than {MAX_NESTING} (counting Inline files "
                           f"and what each USE names): {node.label()}, {height} levels deep, "
                           f"stands at level {self.nesting}", loc, label)

    # -- files -------------------------------------------------------------
    def record(self, path: Path, url: str = "", base: Path | None = None,
               loc: FileLoc | None = None, label: str | None = None) -> None:
        """Note that the resolved file ``path`` was read, named by ``url`` relative to
        ``base`` at ``loc`` (no url: the scene file).  Each (file, url, base) is kept once
        (its first place); the graph's :attr:`~x3dtrace.model.nodes.SceneGraph.files` is
        this record."""
        self.files.setdefault((path, url, base), FileRead(path, url, base, loc, label))

    def read_bytes(self, path: Path, loc: FileLoc | None, label: str | None = None) -> bytes:
        """The file's bytes; ``loc`` and ``label`` name the Inline that asked for it
        (:func:`read_limited`: never more than ``max_file_bytes``)."""
        field = "url" if label else None
        data = read_limited(path, self.options.max_file_bytes, loc, label, field)
        return gunzip(data, self.options.max_file_bytes, str(path), loc, label, field)

    def parse_document(self, data: bytes, path: str):
        if classic.is_classic(data, path):       # .x3dv / .wrl: the same element tree
            return classic.parse(data, path)
        huge = _check_prolog(data, path)
        try:
            tree = etree.fromstring(data, _parser(huge), base_url=None).getroottree()
        except etree.XMLSyntaxError as exc:
            line = exc.lineno or 0
            if "amplification" in (exc.msg or ""):
                raise X3DError("entity declarations are not allowed in X3D files (entity "
                               "expansion refused by the XML parser)", FileLoc(path, line)) \
                    from None
            raise X3DError(f"malformed XML: {exc.msg}", FileLoc(path, line)) from None
        dtd = tree.docinfo.internalDTD
        if dtd is not None and any(True for _ in dtd.iterentities()):
            raise X3DError("entity declarations are not allowed in X3D files (a DTD internal "
                           "subset with <!ENTITY>)", FileLoc(path, 1))
        return tree.getroot()

    def load_file(self, path: Path, depth: int, stack: tuple[str, ...],
                  loc: FileLoc | None = None, label: str | None = None
                  ) -> tuple[tuple[Node, ...], tuple[int, int]]:
        """Build the nodes of a file; a file Inlined again is read and parsed once (its
        element tree is only read), its nodes built afresh each time."""
        key = str(path)
        root = self.documents.get(key)
        if root is None:
            root = self.documents[key] = self.parse_document(
                self.read_bytes(path, loc, label), key)
        return self.load_root(root, key, depth, stack)

    def load_bytes(self, data: bytes, path: str, depth: int, stack: tuple[str, ...]):
        return self.load_root(self.parse_document(data, path), path, depth, stack)

    def load_root(self, root, path: str, depth: int, stack: tuple[str, ...]):
        if local_name(root.tag) != "X3D":
            raise X3DError(f"the root element is <{local_name(root.tag)}>, not <X3D>",
                           FileLoc(path, root.sourceline))
        scope = FileScope(path, file_version(root, path))
        scene = None
        for child in root:
            name = local_name(child.tag)
            if name == "Scene":
                scene = child
            elif name and name != "head":
                warn(f"unknown element <{name}> under <X3D>; ignored",
                     FileLoc(path, child.sourceline))
        if scene is None:
            raise X3DError("no <Scene> element", FileLoc(path, root.sourceline))
        roots = []
        for child in scene:
            node = self.element(child, scope, depth, stack, parent=None)
            if node is not None:
                roots.append(node)
        self.resolve_routes(scope)
        self.last_exports = scope.exports
        return tuple(roots), scope.version

    # -- elements ------------------------------------------------------------
    def element(self, elem, scope: FileScope, depth: int, stack, parent) -> Node | None:
        if self.nesting >= MAX_NESTING:
            raise X3DError(f"elements nest deeper than {MAX_NESTING} (counting Inline files)",
                           FileLoc(scope.path, elem.sourceline or 0), local_name(elem.tag) or None)
        self.nesting += 1
        try:
            return self._element(elem, scope, depth, stack, parent)
        finally:
            self.nesting -= 1

    def _element(self, elem, scope: FileScope, depth: int, stack, parent) -> Node | None:
        name = local_name(elem.tag)
        loc = FileLoc(scope.path, elem.sourceline or 0)
        if not name:
            return None
        if name == "ROUTE":
            scope.route_elements.append(elem)
            return None
        if name in _HEAD_ELEMENTS:
            return None
        if name in ("IMPORT", "EXPORT"):
            self.import_export(name, elem, scope, loc)
            return None
        if name in proto.ELEMENTS:
            return proto.element(self, elem, scope, depth, stack)
        node_type = REGISTRY.get(name)
        if node_type is None:
            if elem.get("USE") in scope.dropped:
                return None                      # the DEF was warned about already
            warn(f"unknown node: <{name}> ignored", loc, name)
            if elem.get("DEF"):
                scope.dropped.add(elem.get("DEF"))
            # Its child nodes are still read (not rendered), so that a DEF inside it
            # can be USEd elsewhere, as in a browser that knows the node.
            for child in elem:
                if local_name(child.tag) not in ("field", "IS", "fieldValue", "connect", None, ""):
                    self.element(child, scope, depth, stack, parent=None)
            return None
        use = elem.get("USE")
        if use is not None:
            node = scope.defs.get(use)
            if node is None and use in scope.dropped:
                return None                      # USE of an ignored node: nothing either
            if node is None:
                raise X3DError(f"USE {use!r} names no DEF before it in this file", loc, name,
                               "USE")
            if node.type.name != node_type.name:
                raise X3DError(f"USE {use!r} is a {node.type_name}, not a {name}", loc, name,
                               "USE")
            self.grown(node, None, loc, f"{name} USE {use!r}")
            return node
        if not node_type.supported and (name, scope.path) not in self.unsupported_seen:
            self.unsupported_seen.add((name, scope.path))
            warn(f"{name} is not rendered yet; ignored", loc, name)
        def_name = elem.get("DEF")
        label = f"{name} {def_name!r}" if def_name else name
        values = {}
        if "script" in node_type.roles:
            self.scripts += 1
            # A Script declares fields of its own: its node type is its own.
            node_type, values = script_decl.node_type(self, elem, scope, depth, stack, label)
        for attr, text in elem.attrib.items():
            attr = local_name(attr) or attr
            if attr in _IGNORED_ATTRIBUTES:
                continue
            spec = node_type.field(attr)
            if spec is None:
                warn(f"unknown field {attr!r}; ignored", loc, label, attr)
                continue
            if spec.type.is_node:
                raise X3DError(f"{spec.type.name} fields take child elements, not an "
                               "attribute", loc, label, attr)
            if spec.access in (Access.IN, Access.OUT):
                warn(f"{spec.access.value} field cannot be set in a file; ignored", loc, label,
                     attr)
                continue
            try:
                values[attr] = spec.type.parse(text)
            except F.FieldParseError as exc:
                raise X3DError(f"bad {spec.type.name} value {_short(text)}: {exc}", loc, label,
                               attr) from None
        children: dict[str, list[Node]] = {}
        for child in elem:
            child_name = local_name(child.tag)
            if not child_name:
                continue
            if child_name == "field" and "script" in node_type.roles:
                continue                      # read by script_decl.node_type
            if "inline" in node_type.roles:
                warn(f"<{child_name}> inside an Inline is ignored (an Inline's content comes "
                     "from its url)", FileLoc(scope.path, child.sourceline), label)
                continue
            child_node = self.element(child, scope, depth, stack, parent=node_type)
            if child_node is None:
                continue
            container = child.get("containerField") or child_node.type.container_field
            spec = node_type.field(container)
            if spec is None or not spec.type.is_node:
                # A node whose default container does not exist here (e.g. a Material
                # directly under a Group) is reported and dropped.
                if container != "children" and node_type.field("children") is not None \
                        and child.get("containerField") is None \
                        and child_node.type.container_field == "children":
                    spec = node_type.field("children")
                else:
                    warn(f"{child_node.type_name} cannot go in field {container!r} of {name}; "
                         "ignored", FileLoc(scope.path, child.sourceline), label, container)
                    continue
            if not accepts(spec.name, child_node.type):
                # Only the node types a field is declared for go in it (a Coordinate's
                # point, say, is read from whatever fills coord).
                warn(f"{child_node.type_name} cannot go in field {spec.name!r} of {name}; "
                     "ignored", FileLoc(scope.path, child.sourceline), label, spec.name)
                continue
            children.setdefault(spec.name, []).append(child_node)
        for field_name, nodes in children.items():
            spec = node_type.field(field_name)
            if spec.type.multi:
                values[field_name] = tuple(nodes)
            else:
                if len(nodes) > 1:
                    warn(f"{len(nodes)} nodes given for single-node field; the first is used",
                         loc, label, field_name)
                values[field_name] = nodes[0]
        exports = {}
        if "inline" in node_type.roles and values.get("load", True):
            self.last_exports = {}
            values["children"] = self.inline(values.get("url", ()), scope, loc, label, depth,
                                             stack)
            exports = self.last_exports
        node = Node(node_type, values, def_name, loc, scope.version)
        if exports:
            self.inline_exports[node.serial] = exports
        if scope.instance is not None:
            proto.connect(self, elem, node, scope)
        self.grown(node, 1, loc, label)
        if def_name:
            scope.defs[def_name] = node
        return node

    # -- IMPORT / EXPORT (ISO/IEC 19775-1 4.4.6) ------------------------------------
    def import_export(self, name: str, elem, scope: FileScope, loc: FileLoc) -> None:
        """EXPORT offers a DEF node of an Inline file to the file inlining it; IMPORT
        gives an exported node a DEF name there (for ROUTEs)."""
        if name == "EXPORT":
            local = elem.get("localDEF")
            node = scope.defs.get(local or "")
            if node is None:
                raise X3DError(f"EXPORT localDEF {local!r} names no DEF before it in this file",
                               loc, "EXPORT", "localDEF")
            scope.exports[elem.get("AS") or local] = node
            return
        inline_def, imported = elem.get("inlineDEF"), elem.get("importedDEF")
        inline = scope.defs.get(inline_def or "")
        if inline is None or "inline" not in inline.type.roles:
            raise X3DError(f"IMPORT inlineDEF {inline_def!r} names no Inline DEF before it",
                           loc, "IMPORT", "inlineDEF")
        node = self.inline_exports.get(inline.serial, {}).get(imported or "")
        if node is None:
            warn(f"{inline.label()} exports no {imported!r} (or was not loaded); IMPORT ignored",
                 loc, "IMPORT", "importedDEF")
            scope.dropped.add(elem.get("AS") or imported)
            return
        scope.defs[elem.get("AS") or imported] = node

    # -- Inline ----------------------------------------------------------------
    def inline(self, urls, scope: FileScope, loc: FileLoc, label: str, depth: int, stack):
        if depth + 1 > self.options.max_inline_depth:
            raise X3DError(f"Inline files nest deeper than {self.options.max_inline_depth}", loc,
                           label, "url")
        base = self.base_of(scope)
        tried = []
        for url in urls:
            target = self.resolve_url(url, base, loc, label)
            if target is None:
                continue
            if str(target) in stack:
                raise X3DError(f"Inline includes itself through {target.name} (a cycle)", loc,
                               label, "url")
            if not is_file(target, url, loc, label, quiet):
                tried.append(url)
                continue
            key = str(target)
            shared = self.static_inlines.get(key)
            if shared is not None:
                roots, below = shared
                if depth + 1 + below > self.options.max_inline_depth:
                    raise X3DError(f"Inline files nest deeper than "
                                   f"{self.options.max_inline_depth}", loc, label, "url")
                for root in roots:                  # shared as a USE is: count the copy
                    self.grown(root, None, loc, label)
                self.last_exports = {}
                self.deepest = max(self.deepest, depth + 1 + below)
            else:
                before, outer = self.dynamic_marks(), self.deepest
                self.deepest = depth + 1
                roots, _ = self.load_file(target, depth + 1, stack + (key,), loc, label)
                if self.dynamic_marks() == before and not self.last_exports:
                    self.static_inlines[key] = (roots, self.deepest - depth - 1)
                self.deepest = max(outer, self.deepest)
            self.record(target, url, base, loc, label)
            return roots
        if tried or not urls:
            warn(f"no Inline file found (tried {', '.join(map(repr, tried)) or 'nothing'})",
                 loc, label, "url")
        return ()

    def dynamic_marks(self) -> tuple[int, int, int]:
        """What an Inline file's load may add that makes its nodes its own: ROUTEs,
        Scripts, prototype body nodes outside the hierarchy.  A file whose load adds none
        of them (and EXPORTs nothing) is static: Inlined again, its nodes are shared as a
        USE shares them (each copy still counted, :meth:`grown`), and the copy is not
        built again."""
        state = getattr(self, "proto_state", None)
        return (len(self.routes), self.scripts, len(state.unrendered) if state else 0)

    def base_of(self, scope: FileScope) -> Path:
        """The folder relative URLs in ``scope``'s file resolve against (a string
        scene's: the ``base_dir`` it was loaded with)."""
        return self.allowed[0] if scope.path == "<string>" else Path(scope.path).parent

    def resolve_url(self, url: str, base: Path, loc: FileLoc, label: str) -> Path | None:
        """A local file URL resolved against ``base``, or None (with a warning, the first
        time: the answer is kept for the URL and base)."""
        key = (url, base)
        if key not in self.resolved:
            self.resolved[key] = resolve_local(url, base, self.allowed, loc, label)
        return self.resolved[key]

    # -- ROUTE -------------------------------------------------------------------
    def resolve_routes(self, scope: FileScope):
        for elem in scope.route_elements:
            loc = FileLoc(scope.path, elem.sourceline or 0)
            names = {k: elem.get(k) for k in ("fromNode", "fromField", "toNode", "toField")}
            missing = [k for k, v in names.items() if not v]
            if missing:
                raise X3DError(f"ROUTE lacks {', '.join(missing)}", loc, "ROUTE")
            src = scope.defs.get(names["fromNode"])
            dst = scope.defs.get(names["toNode"])
            ignored = [names[k] for k, n in (("fromNode", src), ("toNode", dst))
                       if n is None and names[k] in scope.dropped]
            if ignored:
                warn(f"ROUTE {names['fromNode']}.{names['fromField']} TO {names['toNode']}."
                     f"{names['toField']} ignored: {' and '.join(map(repr, ignored))} "
                     "was not loaded (an unknown or unavailable node)", loc, "ROUTE")
                continue
            for which, node in (("fromNode", src), ("toNode", dst)):
                if node is None:
                    raise X3DError(f"no node DEF {names[which]!r} in this file", loc, "ROUTE",
                                   which)
            if proto.route(self, src, names["fromField"], dst, names["toField"], loc):
                continue
            out_spec = event_field(src, names["fromField"], output=True)
            if out_spec is None and not names_a_field(src, names["fromField"]):
                warn_missing_field(src, names["fromField"], True, loc)
                continue
            in_spec = event_field(dst, names["toField"], output=False)
            if in_spec is None and not names_a_field(dst, names["toField"]):
                warn_missing_field(dst, names["toField"], False, loc)
                continue
            if out_spec is None:
                raise X3DError(f"{src.label()} has no output field {names['fromField']!r}", loc,
                               "ROUTE", "fromField")
            if in_spec is None:
                raise X3DError(f"{dst.label()} has no input field {names['toField']!r}", loc,
                               "ROUTE", "toField")
            if out_spec.type is not in_spec.type:
                raise X3DError(f"type mismatch: {src.label()}.{out_spec.name} is "
                               f"{out_spec.type.name}, {dst.label()}.{in_spec.name} is "
                               f"{in_spec.type.name}", loc, "ROUTE")
            self.routes.append(Route(src, out_spec.name, dst, in_spec.name, loc))


#: Bytes read from a file at a time (a pipe of unknown length is read up to the limit).
_CHUNK = 1 << 20


def read_limited(path: Path, limit: int, loc=None, label=None, field=None) -> bytes:
    """The bytes of ``path``, never more than ``limit``: a regular file's size is
    checked before reading, a pipe is read in bounded chunks up to the limit, and a
    device (``/dev/zero``, a terminal) or a folder is refused.  Raises X3DError."""
    import stat as stat_mod

    try:
        with open(path, "rb") as stream:
            info = os.fstat(stream.fileno())
            if stat_mod.S_ISREG(info.st_mode):
                if info.st_size > limit:
                    raise X3DError(f"{path} is {info.st_size} bytes, over the limit of {limit}",
                                   loc, label, field)
            elif not stat_mod.S_ISFIFO(info.st_mode) and not stat_mod.S_ISSOCK(info.st_mode):
                raise X3DError(f"cannot read {path}: it is a device or other special file, not "
                               "a regular file", loc, label, field)
            chunks, total = [], 0
            while True:
                chunk = stream.read(min(_CHUNK, limit + 1 - total))
                if not chunk:
                    break
                chunks.append(chunk)
                total += len(chunk)
                if total > limit:
                    raise X3DError(f"{path} is more than {limit} bytes, the limit", loc, label,
                                   field)
    except OSError as exc:
        raise X3DError(f"cannot read {path}: {exc.strerror or exc}", loc, label, field) \
            from None
    return b"".join(chunks)


def gunzip(data: bytes, limit: int, path: str, loc=None, label=None, field=None) -> bytes:
    """``data`` itself, or decompressed if it is gzip (``.x3dz``, ``.x3dvz``, ``.wrz``,
    ``.wrl.gz``), never more than ``limit`` bytes: a decompression bomb is an error."""
    if not data.startswith(b"\x1f\x8b"):
        return data
    inflate = zlib.decompressobj(16 + zlib.MAX_WBITS)
    try:
        out = inflate.decompress(data, limit + 1)
    except zlib.error as exc:
        raise X3DError(f"{Path(path).name} is not valid gzip: {exc}", loc, label, field) from None
    if len(out) > limit:
        raise X3DError(f"{Path(path).name} decompresses to more than {limit} bytes, the limit",
                       loc, label, field)
    if not inflate.eof:
        raise X3DError(f"{Path(path).name} is a truncated gzip file", loc, label, field)
    return out


def _short(text: str, limit: int = 40) -> str:
    text = " ".join(text.split())
    return repr(text if len(text) <= limit else text[:limit] + "…")


def load_file(path, options: LoadOptions = LoadOptions()) -> SceneGraph:
    """Load an X3D file.  Raises :class:`X3DError`; warns with :class:`X3DWarning`."""
    path = Path(path)
    loader = _Loader(options, path.resolve().parent)
    resolved = path.resolve()
    roots, version = loader.load_file(resolved, 0, (str(resolved),))
    loader.record(resolved)
    return _graph(str(path), version, roots, loader)


def load_string(text: str | bytes, path: str = "<string>", base_dir: str | os.PathLike = ".",
                options: LoadOptions = LoadOptions()) -> SceneGraph:
    """Load X3D from a string; Inline URLs resolve against ``base_dir``."""
    data = text.encode() if isinstance(text, str) else text
    if len(data) > options.max_file_bytes:
        raise X3DError(f"the scene is {len(data)} bytes, over the limit of "
                       f"{options.max_file_bytes}", FileLoc(path))
    data = gunzip(data, options.max_file_bytes, path)
    base = Path(base_dir).resolve()
    loader = _Loader(options, base)
    roots, version = loader.load_bytes(data, str(base / path) if path != "<string>" else path,
                                       0, ())
    return _graph(path, version, roots, loader)


def _graph(path, version, roots, loader) -> SceneGraph:
    defs = {}
    private = proto.private_nodes(loader)      # DEFs inside prototype bodies stay there
    for node in _walk(roots):
        if node.def_name and node.def_name not in defs and id(node) not in private:
            defs[node.def_name] = node
    return SceneGraph(path, version, roots, defs, tuple(loader.routes),
                      proto.unrendered_nodes(loader), tuple(loader.files.values()))


def _child_nodes(node: Node, cache: dict) -> list[Node]:
    """``list(node.children_nodes())``, each type's node fields looked up once
    (``cache``: id of the type → (the type, its node fields), per loader)."""
    entry = cache.get(id(node.type))
    if entry is None:
        entry = cache[id(node.type)] = (node.type, tuple(
            (spec.name, spec.type.multi) for spec in node.type.fields.values()
            if spec.type.is_node and spec.access is not Access.IN))
    out = []
    values = node.values
    for name, multi in entry[1]:
        value = values.get(name)
        if multi:
            out.extend(value)
        elif value is not None:
            out.append(value)
    return out


def _walk(roots):
    seen = set()
    stack = list(reversed(roots))
    while stack:
        node = stack.pop()
        if id(node) in seen or "inline" in node.type.roles:
            if id(node) not in seen:
                seen.add(id(node))
            continue
        seen.add(id(node))
        yield node
        stack.extend(reversed(list(node.children_nodes())))
