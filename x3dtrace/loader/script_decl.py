"""Script nodes as the loader reads them: the declared fields and the source.

A Script declares its own fields (``<field name type accessType value>``), so
each Script gets a :class:`ScriptType` of its own: the standard Script fields
plus the declared ones, and the source found in ``url`` (``ecmascript:`` or
``javascript:`` text, or a local ``.js`` file under the scene's folder) or in
the element's CDATA.  Running them is :mod:`x3dtrace.animation.script`.
"""

from __future__ import annotations

import re

from x3dtrace.loader import proto
from x3dtrace.loader.scope import local_name
from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc, X3DError, warn
from x3dtrace.model.nodes import REGISTRY, FieldSpec
from x3dtrace.model.scripts import ScriptType, Source

_INLINE = re.compile(r"^\s*(ecmascript|javascript|vrmlscript):", re.IGNORECASE)
#: A url in another scripting language: ``castlescript:``, ``compiled_script:``, ``java:``…
_LANGUAGE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_+.-]*script[A-Za-z0-9_]*|java|python|lua):"
                       r"(?!//)", re.IGNORECASE)
#: How messages name the languages browsers other than x3dtrace run.
_LANGUAGE_NAMES = {"castlescript": "CastleScript", "compiled_script": "Castle compiled_script",
                   "java": "Java", "python": "Python", "lua": "Lua"}


def script_language(url: str) -> str | None:
    """The name of the scripting language ``url`` is written in when it is not
    ECMAScript (``"CastleScript"`` for ``castlescript:…``), else None."""
    if _INLINE.match(url):
        return None
    match = _LANGUAGE.match(url)
    if match is None:
        return None
    word = match.group(1)
    return _LANGUAGE_NAMES.get(word.lower(), word)


# -- loading ----------------------------------------------------------------------
def node_type(loader, elem, scope, depth, stack, label: str):
    """The :class:`ScriptType` of a ``<Script>`` element and its declared fields' values.

    Returns ``(type, values)``; ``values`` holds the declared fields' values
    (node-valued ones built by the loader).  Raises :class:`X3DError` for a
    malformed ``<field>``.
    """
    base = REGISTRY["Script"]
    specs = dict(base.fields)
    values, declared = {}, []
    for child in elem:
        if local_name(child.tag) != "field":
            continue
        field = proto.interface_field(child, scope, label, with_values=True)
        if field.name in base.fields:
            raise X3DError(f"field {field.name!r} is a standard Script field and cannot be "
                           "declared again", field.loc, label, field.name)
        specs[field.name] = FieldSpec(field.name, field.type, field.default, field.access)
        declared.append(field.name)
        if field.type.is_node:
            nodes = proto.build_nodes(loader, field.node_elements, scope, depth, stack)
            values[field.name] = tuple(nodes) if field.type.multi else (
                nodes[0] if nodes else None)
        else:
            values[field.name] = field.default
    from x3dtrace.animation.script import compile_check  # the runtime: for Scripts only

    source = compile_check(_source(loader, elem, scope, label),
                       FileLoc(scope.path, elem.sourceline or 0), label)
    return ScriptType("Script", specs, base.container_field, base.roles, True, source,
                      tuple(declared)), values


def _source(loader, elem, scope, label: str) -> Source | None:
    """The first usable ECMAScript source of a Script element, or None (warned)."""

    loc = FileLoc(scope.path, elem.sourceline or 0)
    urls = []
    # CDATA (or plain text) inside the element counts as the url's first entry.
    pieces = [(elem.text or "", elem.sourceline or 0)]
    for child in elem:
        last = max((d.sourceline or 0 for d in child.iter()), default=child.sourceline or 0)
        pieces.append((child.tail or "", last))
    for text, line in pieces:
        if text.strip():
            lead = len(text) - len(text.lstrip())
            urls.append((text, line + text[:lead].count("\n")))
    try:
        url_values = F.MFString.parse(elem.get("url") or "")
    except F.FieldParseError:
        url_values = ()                      # the loader reports the bad value
    urls.extend((u, elem.sourceline or 0) for u in url_values)
    tried, languages = [], []
    for text, line in urls:
        match = _INLINE.match(text)
        if match:
            return Source(text[match.end():], scope.path, line)
        language = script_language(text)
        if language is not None:
            if language not in languages:
                languages.append(language)
            continue
        stripped = text.strip()
        if "\n" in stripped or not stripped.lower().endswith((".js", ".mjs")):
            if "\n" in stripped or "(" in stripped:
                # Script text without a protocol, as some files carry in CDATA.
                return Source(text, scope.path, line)
            tried.append(stripped)
            continue
        base = loader.base_of(scope)
        target = loader.resolve_url(stripped, base, loc, label)
        if target is None or not target.is_file():
            tried.append(stripped)
            continue
        if target.stat().st_size > loader.options.max_file_bytes:
            raise X3DError(f"script file {stripped!r} is larger than "
                           f"{loader.options.max_file_bytes} bytes", loc, label, "url")
        try:
            code = target.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            if isinstance(exc, UnicodeDecodeError):        # read: its bytes decide the warning
                loader.record(target, stripped, base, loc, label)
            warn(f"script file {stripped!r} cannot be read: {exc}", loc, label, "url")
            continue
        loader.record(target, stripped, base, loc, label)
        return Source(code, str(target), 1)
    if languages:
        names = " and ".join(languages)
        verb = "is" if len(languages) == 1 else "are"
        also = f" (and no ECMAScript in {', '.join(map(repr, tried))})" if tried else ""
        warn(f"{names} {verb} not supported{also}; the Script sends no events", loc, label,
             "url")
        return None
    warn(f"no ECMAScript source found (tried {', '.join(map(repr, tried)) or 'nothing'}); "
         "the Script sends no events", loc, label, "url")
    return None
