"""The Classic VRML encodings: ``.x3dv`` (ISO/IEC 19776-2) and VRML97 ``.wrl``.

:func:`parse` reads such a file into the lxml element tree the XML encoding
of the same scene would give (one element per node with ``sourceline`` set,
field values as attribute strings in XML syntax, node-valued fields as child
elements with ``containerField``, ROUTE/PROTO/EXTERNPROTO/IS as their XML
elements), and :mod:`x3dtrace.loader.xml` loads that tree exactly as it loads
XML.  So both encodings give the same nodes, defaults, checks and messages,
with line numbers of the Classic file.

A file is Classic when it starts with ``#X3D V3.x utf8`` / ``#X3D V4.x utf8``
or ``#VRML V2.0 utf8``; a VRML97 file reads as X3D 3.0 (its defaults are the
3.x ones).  Nesting is bounded (:data:`MAX_NESTING`, as for XML) and every
syntax error is an :class:`~x3dtrace.model.errors.X3DError` naming file:line.
"""

from __future__ import annotations

import re
from pathlib import Path

from lxml import etree

from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc, X3DError
from x3dtrace.model.nodes import REGISTRY

#: Deepest node nesting read (the XML loader's limit, scope.MAX_NESTING).  Each unit costs
#: this parser at most two Python frames (a node's field values, a PROTO's interface and
#: body, a Script's own fields), so a file nested to the limit needs about 512 frames,
#: below Python's recursion limit: the nesting error comes first.
MAX_NESTING = 256

SUFFIXES = (".x3dv", ".wrl", ".x3dvz", ".wrz")

_HEADER_X3D = re.compile(r"#X3D V(\d+)\.(\d+) utf8(?:\s|$)")
_HEADER_VRML = re.compile(r"#VRML V2\.0 utf8(?:\s|$)")
_SKIP = re.compile(r"(?:[\s,]+|#[^\n\r]*)+")
_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[{}\[\]]|[^\s,"#{}\[\]]+', re.S)
_NUMERIC = re.compile(r"[+\-]?(?:\d|\.\d)")
_UNESCAPE = re.compile(r"\\(.)", re.S)

# Interface access keywords, X3D and VRML97 spellings → the XML accessType.
_ACCESS = {"initializeOnly": "initializeOnly", "inputOnly": "inputOnly",
           "outputOnly": "outputOnly", "inputOutput": "inputOutput",
           "field": "initializeOnly", "eventIn": "inputOnly", "eventOut": "outputOnly",
           "exposedField": "inputOutput"}
_WITH_VALUE = {"initializeOnly", "inputOutput"}
_HEAD_STATEMENTS = {"PROFILE": 1, "COMPONENT": 1, "META": 2, "UNIT": 3}
# VRML97 field names that X3D renamed (ISO/IEC 19775-1 Annex: VRML97 differences).
_VRML97_FIELDS = {("LOD", "level"): "children", ("Switch", "choice"): "children",
                  ("Collision", "collide"): "enabled"}


def is_classic(data: bytes, path: str) -> bool:
    """Does this file use a Classic encoding (by its header, or its name)?"""
    head = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    return head.startswith((b"#X3D", b"#VRML")) or Path(path).suffix.lower() in SUFFIXES


def parse(data: bytes, path: str):
    """The ``<X3D>`` element equivalent to a Classic VRML file.  Raises X3DError."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise X3DError("the file is not UTF-8 (the Classic encoding requires it)",
                       FileLoc(path, data[:exc.start].count(b"\n") + 1)) from None
    first = text.split("\n", 1)[0].rstrip("\r")
    x3d, vrml = _HEADER_X3D.match(first), _HEADER_VRML.match(first)
    if x3d:
        version = f"{x3d.group(1)}.{x3d.group(2)}"
    elif vrml:
        version = "3.0"                      # VRML97 reads with X3D 3.x defaults
    else:
        raise X3DError(f"no Classic VRML header: the first line is {_clip(first)!r}, not "
                       "'#X3D V3.3 utf8' or '#VRML V2.0 utf8'", FileLoc(path, 1))
    root = etree.Element("X3D")
    root.set("version", version)
    root.sourceline = 1
    scene = etree.SubElement(root, "Scene")
    scene.sourceline = 1
    _Parser(text, path, vrml is not None).statements(scene, 0, None)
    return root


def _clip(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[:limit] + "…"


class _Parser:
    def __init__(self, text: str, path: str, vrml97: bool):
        self.text = text
        self.path = path
        self.vrml97 = vrml97
        self.pos = 0
        self.line = 1
        self.peeked = None
        self.protos: dict[str, dict] = {}      # PROTO name → {field: FieldType}
        self.defs: list[dict[str, str]] = [{}]  # DEF name → element tag, per body

    # -- tokens ------------------------------------------------------------------
    def error(self, reason: str, line: int | None = None):
        return X3DError(f"syntax error: {reason}", FileLoc(self.path, line or self.line))

    def _scan(self):
        skip = _SKIP.match(self.text, self.pos)
        if skip:
            self.line += skip.group().count("\n")
            self.pos = skip.end()
        if self.pos >= len(self.text):
            return (None, None, self.line)
        match = _TOKEN.match(self.text, self.pos)
        if match is None:                      # a lone '"'
            raise self.error("a string is not closed (missing '\"')")
        token, line = match.group(), self.line
        self.pos = match.end()
        if token[0] == '"':
            self.line += token.count("\n")
            return ("string", token, line)
        if token in "{}[]":
            return ("punct", token, line)
        return ("word", token, line)

    def peek(self):
        if self.peeked is None:
            self.peeked = self._scan()
        return self.peeked

    def next(self):
        token = self.peek()
        self.peeked = None
        return token

    def describe(self, token) -> str:
        kind, value, _ = token
        return "the end of the file" if kind is None else repr(_clip(value))

    def expect(self, value: str, what: str):
        token = self.next()
        if token[1] != value or token[0] != "punct":
            raise self.error(f"expected '{value}' {what}, found {self.describe(token)}", token[2])
        return token

    def word(self, what: str) -> tuple[str, int]:
        token = self.next()
        if token[0] != "word":
            raise self.error(f"expected {what}, found {self.describe(token)}", token[2])
        return token[1], token[2]

    def element(self, parent, tag: str, line: int, **attrs):
        try:
            elem = etree.SubElement(parent, tag)
            for key, value in attrs.items():
                elem.set(key, value)
        except ValueError as exc:
            raise self.error(f"{_clip(tag)!r}: {exc}", line) from None
        # libxml2 keeps line numbers in 16 bits here: lines past 65535 read as 65535.
        elem.sourceline = min(line, 65535)
        return elem

    def set(self, elem, name: str, value: str, line: int):
        try:
            elem.set(name, value)
        except ValueError as exc:                 # a control character, a bad name
            raise X3DError(f"field {_clip(name)!r} cannot be stored: {exc}",
                           FileLoc(self.path, line)) from None

    # -- statements --------------------------------------------------------------
    def statements(self, parent, depth: int, closing: str | None):
        """Statements up to ``closing`` ('}' of a PROTO body) or the end of the file."""
        while True:
            token = self.peek()
            kind, value, line = token
            if kind is None:
                if closing:
                    raise self.error(f"missing '{closing}' at the end of the file")
                return
            if kind == "punct" and value == closing:
                self.next()
                return
            if kind == "word" and value in _HEAD_STATEMENTS and depth == 0 and not closing:
                self.next()
                for _ in range(_HEAD_STATEMENTS[value]):
                    if self.next()[0] is None:
                        raise self.error(f"{value} statement is incomplete", line)
                continue
            if not self.statement(parent, depth):
                self.node(parent, depth + 1, None)

    def statement(self, parent, depth: int) -> bool:
        """A ROUTE, PROTO, EXTERNPROTO, IMPORT or EXPORT statement, if one is next."""
        kind, value, line = self.peek()
        if kind != "word":
            return False
        if value == "ROUTE":
            self.next()
            src, _ = self.word("fromNode.fromField after ROUTE")
            to, to_line = self.word("TO")
            if to != "TO":
                raise self.error(f"expected TO in ROUTE, found {to!r}", to_line)
            dst, _ = self.word("toNode.toField after TO")
            if "." not in src or "." not in dst:
                raise self.error("ROUTE ends are written node.field", line)
            (from_node, from_field), (to_node, to_field) = src.split(".", 1), dst.split(".", 1)
            self.element(parent, "ROUTE", line, fromNode=from_node, fromField=from_field,
                         toNode=to_node, toField=to_field)
            return True
        if value in ("PROTO", "EXTERNPROTO"):
            self.next()
            if depth > MAX_NESTING:
                raise X3DError(f"nodes nest deeper than {MAX_NESTING}", FileLoc(self.path, line))
            (self.proto if value == "PROTO" else self.externproto)(parent, line, depth)
            return True
        if value in ("IMPORT", "EXPORT"):
            self.next()
            first = self.word("a name")[0]
            alias = None
            if self.peek()[1] == "AS":
                self.next()
                alias = self.word("a name after AS")[0]
            if value == "EXPORT":
                attrs = dict(localDEF=first)
            else:
                inline_def, _, imported = first.partition(".")
                if not imported:
                    raise self.error(f"IMPORT needs InlineName.ExportedName, not {first!r}", line)
                attrs = dict(inlineDEF=inline_def, importedDEF=imported)
            if alias is not None:
                attrs["AS"] = alias
            self.element(parent, value, line, **attrs)
            return True
        return False

    def interface(self, parent, line: int, depth: int, with_values: bool) -> dict:
        """``[ access type name [value] … ]`` → <field> elements; {name: FieldType}."""
        types = {}
        self.expect("[", "to open the interface")
        while True:
            token = self.next()
            if token[0] == "punct" and token[1] == "]":
                return types
            self.interface_field(parent, token, depth, with_values, types)

    def interface_field(self, parent, token, depth, with_values, types, node_is=None):
        kind, access, line = token
        if kind != "word" or access not in _ACCESS:
            raise self.error(f"expected a field declaration (inputOutput SFFloat name …), "
                             f"found {self.describe(token)}", line)
        type_name, _ = self.word("a field type")
        ftype = F.BY_NAME.get(type_name)
        if ftype is None:
            raise self.error(f"unknown field type {type_name!r}", line)
        name, _ = self.word("a field name")
        field = self.element(parent, "field", line, name=name, type=type_name,
                             accessType=_ACCESS[access])
        types[name] = ftype
        if node_is is not None and self.peek()[1] == "IS":
            self.next()
            node_is(name, self.word("a prototype field name after IS")[0], line)
        elif with_values and _ACCESS[access] in _WITH_VALUE:
            # depth + 1: this path costs a frame more per level than node → value → node,
            # and every unit of MAX_NESTING may cost at most two frames.
            text = self.value(ftype, field, None, depth + 1)
            if text is not None:
                self.set(field, "value", text, line)

    def proto(self, parent, line: int, depth: int):
        name, _ = self.word("a prototype name after PROTO")
        decl = self.element(parent, "ProtoDeclare", line, name=name)
        iface = self.element(decl, "ProtoInterface", line)
        self.protos[name] = self.interface(iface, line, depth + 1, with_values=True)
        open_line = self.expect("{", f"to open the body of PROTO {name}")[2]
        body = self.element(decl, "ProtoBody", open_line)
        self.defs.append({})
        try:
            self.statements(body, depth + 1, "}")
        finally:
            self.defs.pop()

    def externproto(self, parent, line: int, depth: int):
        name, _ = self.word("a prototype name after EXTERNPROTO")
        decl = self.element(parent, "ExternProtoDeclare", line, name=name)
        self.protos[name] = self.interface(decl, line, depth, with_values=False)
        url = self.value(F.MFString, decl, None, depth)
        if url is None:
            raise self.error(f"EXTERNPROTO {name} needs a url", line)
        self.set(decl, "url", url, line)

    # -- nodes -------------------------------------------------------------------
    def node(self, parent, depth: int, container: str | None):
        """``[DEF name] Type { … }`` or ``USE name``, appended to ``parent``."""
        kind, value, line = self.next()
        if kind != "word" or _NUMERIC.match(value):
            raise self.error(f"expected a node, found {self.describe((kind, value, line))}",
                             line)
        if depth > MAX_NESTING:
            raise X3DError(f"nodes nest deeper than {MAX_NESTING}", FileLoc(self.path, line),
                           value)
        if value == "USE":
            name, _ = self.word("a DEF name after USE")
            tag = self.defs[-1].get(name)
            if tag is None:
                raise X3DError(f"USE {name!r} names no DEF before it in this file",
                               FileLoc(self.path, line), None, "USE")
            elem = self.element(parent, tag, line, USE=name)
            if container:
                elem.set("containerField", container)
            return
        def_name = None
        if value == "DEF":
            def_name, _ = self.word("a name after DEF")
            value, line = self.word(f"a node type after DEF {def_name}")
        type_name = value
        self.expect("{", f"after node type {type_name}")
        is_proto = type_name in self.protos
        tag = "ProtoInstance" if is_proto else type_name
        elem = self.element(parent, tag, line)
        if is_proto:
            elem.set("name", type_name)
            types = self.protos[type_name]
        else:
            node_type = REGISTRY.get(type_name)
            types = {n: s.type for n, s in node_type.fields.items()} if node_type else {}
        if def_name:
            elem.set("DEF", def_name)
        if container:
            elem.set("containerField", container)
        is_elem = None

        def connect(node_field, proto_field, at):
            nonlocal is_elem
            if is_elem is None:
                is_elem = self.element(elem, "IS", at)
            self.element(is_elem, "connect", at, nodeField=node_field, protoField=proto_field)

        while True:
            token = self.next()
            kind, value, fline = token
            if kind == "punct" and value == "}":
                break
            if kind is None:
                raise self.error(f"missing '}}' for {type_name} opened at line {line}")
            if kind != "word":
                raise self.error(f"expected a field name in {type_name}, found "
                                 f"{self.describe(token)}", fline)
            if value in ("ROUTE", "PROTO", "EXTERNPROTO", "IMPORT", "EXPORT"):
                self.peeked = token
                self.statement(elem, depth)
                continue
            if value in _ACCESS:                 # a Script's or shader's own fields
                self.interface_field(elem, token, depth, True, {}, connect)
                continue
            if self.peek()[1] == "IS":
                self.next()
                connect(value, self.word("a prototype field name after IS")[0], fline)
                continue
            if self.vrml97:
                value = _VRML97_FIELDS.get((type_name, value), value)
            ftype = types.get(value)
            if is_proto:
                holder = self.element(elem, "fieldValue", fline, name=value)
                text = self.value(ftype, holder, None, depth)
                if text is not None:
                    self.set(holder, "value", text, fline)
            else:
                text = self.value(ftype, elem, value, depth)
                if text is not None:
                    self.set(elem, value, text, fline)
        if def_name:
            self.defs[-1][def_name] = tag

    # -- values ------------------------------------------------------------------
    def starts_node(self, token) -> bool:
        kind, value, _ = token
        return kind == "word" and not _NUMERIC.match(value) and value not in (
            "TRUE", "FALSE", "NULL")

    def value(self, ftype, holder, container, depth) -> str | None:
        """One field value.  Nodes are appended to ``holder`` (None returned); any
        other value is returned as an XML attribute string."""
        token = self.peek()
        kind, value, line = token
        if kind is None or (kind == "punct" and value in "}]"):
            raise self.error(f"a field has no value before {self.describe(token)}", line)
        if kind == "punct" and value == "[":
            self.next()
            if ftype is not None and ftype.kind in ("int", "float", "bool"):
                fast = self.bracketed_numbers()
                if fast is not None:
                    return fast
            items = []
            while True:
                token = self.peek()
                kind, value, iline = token
                if kind == "punct" and value == "]":
                    self.next()
                    break
                if kind is None or kind == "punct":
                    raise self.error(f"expected ']' to close the list opened at line {line}, "
                                     f"found {self.describe(token)}", iline)
                if (ftype is None or ftype.is_node) and self.starts_node(token):
                    self.node(holder, depth + 1, container)
                    continue
                self.next()
                items.append(token)
            if not items and (ftype is None or ftype.is_node):
                return None
            return self.scalar_text(ftype, items, line)
        if kind == "word" and value == "NULL":
            self.next()
            return None
        if self.starts_node(token):
            self.node(holder, depth + 1, container)
            return None
        if kind == "string":
            self.next()
            return self.scalar_text(ftype, [token], line)
        items = []
        while True:                              # numbers, TRUE/FALSE: up to the next name
            kind, value, _ = self.peek()
            if kind != "word" or not (_NUMERIC.match(value) or value in ("TRUE", "FALSE")):
                break
            items.append(self.next())
        if not items:
            raise self.error(f"expected a field value, found {self.describe(token)}", line)
        return self.scalar_text(ftype, items, line)

    def bracketed_numbers(self) -> str | None:
        """A ``[ … ]`` list of plain numbers read in one step (big coordIndex arrays)."""
        if self.peeked is not None:
            return None
        end = self.text.find("]", self.pos)
        if end < 0:
            return None
        segment = self.text[self.pos:end]
        if any(c in segment for c in '"{}[#'):     # a comment may hide a ']'
            return None
        self.line += segment.count("\n")
        self.pos = end + 1
        return segment.replace(",", " ").strip()

    def scalar_text(self, ftype, items, line) -> str:
        """Tokens of a non-node value, written back in XML attribute syntax."""
        strings = [t for t in items if t[0] == "string"]
        if strings and len(strings) != len(items):
            raise self.error("a value mixes strings and other tokens", line)
        if ftype is not None and ftype.is_node:
            raise self.error(f"expected a node, NULL or [nodes], found {self.describe(items[0])}",
                             line)
        if not strings:
            return " ".join(t[1] for t in items)
        values = [_UNESCAPE.sub(r"\1", t[1][1:-1]) for t in strings]
        if ftype is not None and ftype.kind == "string" and not ftype.multi:
            if len(values) != 1:
                raise self.error(f"{ftype.name} takes one string, got {len(values)}", line)
            return values[0]
        return " ".join('"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values)
