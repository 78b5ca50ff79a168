"""Script nodes with ECMAScript (ISO/IEC 19777-1), run in QuickJS.

A Script declares its own fields (``<field name type accessType value>``), so
each Script gets a :class:`ScriptType` of its own: the standard Script fields
plus the declared ones, and the source found in ``url`` (``ecmascript:`` or
``javascript:`` text, or a local ``.js`` file under the scene's folder) or in
the element's CDATA.

Running follows the rule the rest of the animation follows: a frame depends on
its time alone.  :class:`Runtime` belongs to one event cascade (one timestamp):
each Script gets a fresh JavaScript context in which its code runs, then
``initialize()`` (its output events are the load-time events, re-sent at every
frame), then the functions named by the fields that receive events at this
timestamp, then ``eventsProcessed()``.  So global variables of a script do not
carry over from one frame to the next; a script whose output depends on the
history of its events (a counter) sees only this timestamp's events, as
BooleanToggle does.  ``Math.random`` is seeded by the script and the time, and
``Date``/``Browser.getCurrentTime()`` read the scene clock, so the same frame
gives the same values in any process, in any order.

A script is untrusted code: QuickJS has no file, network or process access
here; each call is limited to :data:`TIME_LIMIT_S` seconds of running and the
context to :data:`MEMORY_LIMIT_BYTES`.  Errors in a script are warnings naming
the file, line, Script node and field; that call's events are dropped.

Through SFNode fields a script can read the fields of other nodes and, with
``directOutput TRUE``, set them (the change is an event into that node).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
import zlib
from pathlib import Path

import numpy as np

from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc, warn
from x3dtrace.model.nodes import Access, Node
from x3dtrace.model.scripts import CODE_OFFSET, MEMORY_LIMIT_BYTES, TIME_LIMIT_S, Source

_PRELUDE = (Path(__file__).with_name("script_prelude.js")).read_text(encoding="utf-8")
_LOG = logging.getLogger("x3dtrace.animation.script")


# -- values between Python and JavaScript ---------------------------------------------
def _to_json(ftype: F.FieldType, value):
    """A typed field value as JSON-ready data (nodes by serial)."""
    if ftype.is_node:
        if ftype.multi:
            return [n.serial for n in value]
        return None if value is None else value.serial
    if ftype.kind == "image":
        w, h, c, pixels = value
        return [w, h, c, *np.asarray(pixels).tolist()]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


class ScriptValueError(ValueError):
    pass


def _from_json(ftype: F.FieldType, data, nodes: dict):
    """JSON data a script sent → a typed value of ``ftype``; raise ScriptValueError."""
    try:
        if ftype.is_node:
            if ftype.multi:
                return tuple(nodes[s] for s in data if s is not None)
            return None if data is None else nodes[data]
        if ftype.kind == "string":
            return tuple(str(s) for s in data) if ftype.multi else str(data)
        if ftype.kind == "bool":
            return tuple(bool(b) for b in data) if ftype.multi else bool(data)
        if ftype.kind == "image":
            w, h, c, *pixels = (int(v) for v in data)
            return (w, h, c, F._frozen(np.array(pixels, dtype=np.int64)))
        array = np.asarray(data if data is not None else np.nan, dtype=np.float64).reshape(-1)
    except (KeyError, TypeError, ValueError) as exc:
        raise ScriptValueError(f"not a {ftype.name} value ({exc})") from None
    if not np.all(np.isfinite(array)):
        raise ScriptValueError(f"a {ftype.name} value with NaN or infinite numbers")
    if ftype.kind == "int":
        array = array.astype(np.int64)
    try:
        return ftype.from_array(array)
    except F.FieldParseError as exc:
        raise ScriptValueError(str(exc)) from None


# -- running --------------------------------------------------------------------------
#: Most times one timestamp's calls of a Script are run again because the script read
#: a node field x3dtrace had not handed over yet (see script_prelude.js).
MAX_REFETCH = 64


class _Miss(Exception):
    """The script read node fields not handed over: ``fields`` lists them."""

    def __init__(self, fields):
        super().__init__("node fields missing")
        self.fields = fields


def _raise_missing(pairs) -> None:
    """Raise :class:`_Miss` for the [serial, field] pairs the prelude recorded, if any."""
    if pairs:
        raise _Miss({(int(serial), str(name)) for serial, name in pairs})


def _warn_refetch(node: Node) -> None:
    warn(f"the script reads more than {MAX_REFETCH} batches of node fields; stopped",
         node.loc, node.label(), "url")


def _sandbox():
    """A fresh QuickJS context with the time and memory limits."""
    import quickjs

    context = quickjs.Context()
    context.set_memory_limit(MEMORY_LIMIT_BYTES)
    context.set_time_limit(TIME_LIMIT_S)
    return context


@dataclasses.dataclass
class _State:
    """One Script's context at this timestamp and the calls made in it so far."""

    context: object
    history: list                           # [(data JSON, JS text)] in order
    wanted: set                             # {(serial, field)} handed over before calls


class Runtime:
    """The Scripts of one scene at one timestamp (see the module docstring).

    nodes : every node of the scene (``graph.walk()``), which SFNode values name
    overlay : the cascade's ``{(serial, field): value}``, read when a script
        looks at a node's field, so it sees the values this timestamp's events left.
    """

    def __init__(self, graph, nodes, time: float, overlay: dict):
        self.time = float(time)
        self.overlay = overlay
        self.nodes = {n.serial: n for n in nodes}
        self.world = Path(graph.path).name
        self.states: dict[int, _State] = {}

    # Each call returns events (node, field, value, direct): direct events go *into*
    # node (a directOutput write), the others out of the script along its ROUTEs.
    def start(self, node: Node) -> list:
        """Run ``node``'s code in a fresh context, then ``initialize()``."""
        if node.type.source is None:
            return []
        state = _State(None, [], set())
        self.states[node.serial] = state
        try:
            self._rebuild(node, state)
        except _ScriptFailed:
            del self.states[node.serial]
            return []
        return self._call(node, "initialize()", "__callIf('initialize', %r)" % self.time)

    def receive(self, node: Node, field: str, value) -> list:
        if node.serial not in self.states:
            return []
        spec = node.type.field(field)
        call = "__deliver(%s, %s, %s, %s, %r)" % (
            json.dumps(field), json.dumps(spec.type.name), json.dumps(_to_json(spec.type, value)),
            json.dumps(spec.access.value), self.time)
        return self._call(node, f"{field}()", call)

    def events_processed(self, node: Node) -> list:
        if node.serial not in self.states:
            return []
        return self._call(node, "eventsProcessed()",
                          "__callIf('eventsProcessed', %r)" % self.time)

    # -- contexts --------------------------------------------------------------------
    def _new_context(self, node: Node):
        from x3dtrace._version import __version__

        context = _sandbox()
        seed = zlib.crc32(f"{node.loc}|{self.time!r}".encode())
        context.eval(_PRELUDE)
        context.eval("__install(%r, %d, %s, %s)" % (self.time, seed, json.dumps(__version__),
                                                   json.dumps(self.world)))
        for name in node.type.declared:
            spec = node.type.field(name)
            context.eval("__declare(%s, %s, %s, %s)" % (
                json.dumps(name), json.dumps(spec.type.name), json.dumps(spec.access.value),
                json.dumps(_to_json(spec.type, node.values[name]))))
        return context

    def _rebuild(self, node: Node, state: _State) -> None:
        """A fresh context that has run the code and ``state.history`` again."""
        for _ in range(MAX_REFETCH):
            state.context = self._new_context(node)
            try:
                data = self._data(state.wanted)
                self._eval(node, state, data, "\n" * CODE_OFFSET + node.type.source.code,
                           "the script's code")
                for data, text in state.history:
                    self._eval(node, state, data, text, None)
                return
            except _Miss as miss:
                state.wanted.update(miss.fields)
        _warn_refetch(node)
        raise _ScriptFailed

    def _eval(self, node: Node, state: _State, data: str, text: str, what: str | None):
        """Evaluate ``text`` with node fields ``data``; its result (JSON), or None on a
        script error (reported if ``what`` names the call).  Raises :class:`_Miss`."""
        import quickjs

        context = state.context
        context.eval("__data = " + data)
        try:
            result = context.eval(text)
        except quickjs.JSException as exc:
            _raise_missing(json.loads(context.eval("__takeMissing()")))
            if what is not None:
                self._report(node, what, exc)
                if what == "the script's code":
                    raise _ScriptFailed from None
            return None
        if not isinstance(result, str):
            _raise_missing(json.loads(context.eval("__takeMissing()")))
            return None
        parsed = json.loads(result)
        _raise_missing(parsed["missing"])
        return parsed

    def _call(self, node: Node, what: str, text: str) -> list:
        state = self.states[node.serial]
        for _ in range(MAX_REFETCH):
            data = self._data(state.wanted)
            try:
                result = self._eval(node, state, data, text, what)
            except _Miss as miss:
                state.wanted.update(miss.fields)
                try:
                    self._rebuild(node, state)
                except _ScriptFailed:
                    del self.states[node.serial]
                    return []
                continue
            state.history.append((data, text))
            return [] if result is None else self._events(node, what, result)
        _warn_refetch(node)
        del self.states[node.serial]
        return []

    def _data(self, wanted) -> str:
        """``{serial: {field: {t, v} | null}}`` for the wanted node fields, as JSON."""
        data: dict = {}
        for serial, name in wanted:
            node = self.nodes.get(serial)
            entry = None
            if node is not None:
                if name == "__def":
                    entry = {"t": "SFString", "v": node.def_name or ""}
                elif name == "__type":
                    entry = {"t": "SFString", "v": node.type.name}
                else:
                    spec = node.type.field(name)
                    if spec is not None and spec.access is not Access.IN:
                        value = self.overlay.get((serial, spec.name), node.values[spec.name])
                        entry = {"t": spec.type.name, "v": _to_json(spec.type, value)}
            data.setdefault(str(serial), {})[name] = entry
        return json.dumps(data)

    def _events(self, node: Node, what: str, result: dict) -> list:
        for text in result["printed"]:
            _LOG.info("%s: %s", node.label(), text)
        events = []
        for name, data in result["fields"]:
            spec = node.type.field(name)
            try:
                events.append((node, name, _from_json(spec.type, data, self.nodes), False))
            except ScriptValueError as exc:
                warn(f"{what} sent {name}: {exc}; event dropped", node.loc, node.label(), name)
        for serial, name, _, data in result["nodes"]:
            target = self.nodes.get(serial)
            if target is None:
                continue
            spec = target.type.field(name)
            if not node["directOutput"]:
                warn(f"{what} set {target.label()}.{name}, but directOutput is FALSE; "
                     "ignored", node.loc, node.label(), "directOutput")
                continue
            if spec.access not in (Access.INOUT, Access.IN):
                warn(f"{what} set {target.label()}.{name}, an {spec.access.value} field; "
                     "ignored", node.loc, node.label(), name)
                continue
            try:
                events.append((target, name, _from_json(spec.type, data, self.nodes), True))
            except ScriptValueError as exc:
                warn(f"{what} set {target.label()}.{name}: {exc}; ignored", node.loc,
                     node.label(), name)
        return events

    def _report(self, node: Node, what: str, exc) -> None:
        text = str(exc).strip()
        first = text.splitlines()[0] if text else "null"
        if first == "null" or "out of memory" in first:
            first = f"out of memory (the limit is {MEMORY_LIMIT_BYTES >> 20} MiB)"
        elif "interrupted" in first:
            first = f"ran longer than {TIME_LIMIT_S:g} s and was stopped"
        warn(f"script error in {what}: {first}", _code_loc(node.type.source, node.loc, text),
             node.label(), "url")


def _code_loc(source: Source | None, loc: FileLoc, message: str) -> FileLoc:
    """The file line of the first stack frame (or syntax error) in the script's own
    code in a QuickJS ``message``, else ``loc``."""
    for line in map(int, re.findall(r"<input>:(\d+)", message)):
        if line > CODE_OFFSET and source is not None:
            return FileLoc(source.path, source.first_line + line - CODE_OFFSET - 1)
    return loc


class _ScriptFailed(Exception):
    """The script's code failed to run: the Script sends nothing at this timestamp."""


def compile_check(source: Source | None, loc: FileLoc, label: str) -> Source | None:
    """``source`` if its code compiles, else None with a warning (file:line)."""
    import quickjs

    if source is None:
        return None
    context = _sandbox()
    try:
        # Parse without running: the code becomes the body of a function never called.
        context.eval("(function(){" + "\n" * CODE_OFFSET + source.code + "\n})")
    except quickjs.JSException as exc:
        text = str(exc).strip()
        warn(f"script does not compile: {text.splitlines()[0]}; the Script sends no events",
             _code_loc(source, loc, text), label, "url")
        return None
    return source
