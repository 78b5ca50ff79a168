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
BooleanToggle does.  ``Math.random`` is seeded by the script's content (its code, line
and DEF name, never the file's path: :func:`random_seed`) and the time, and
``Date``/``Browser.getCurrentTime()`` read the scene clock, so the same frame
gives the same values in any process, in any order.

A script is untrusted code: QuickJS has no file, network or process access
here; each call is limited to :data:`TIME_LIMIT_S` seconds of running and the
context to :data:`MEMORY_LIMIT_BYTES`.  The contexts live in a sandbox process of
their own (:data:`SANDBOX_PROCESS_BYTES` of address space for all of them), killed
when a call runs :data:`WATCHDOG_GRACE_S` past the limit: QuickJS checks its limit
between bytecodes only, so a catastrophically backtracking regular expression or one
huge BigInt product would otherwise run on (and ignore SIGTERM).  The other Scripts'
contexts are then rebuilt in a new process (their calls replayed).  All Scripts of
one timestamp share :data:`FRAME_BUDGET_S` seconds, however many loop.  The runtime's
own functions cannot be redefined by a script, it keeps its own JSON, and whatever a
script leaves behind is read defensively.  Errors in a script are warnings naming
the file, line, Script node and field; that call's events are dropped.

Through SFNode fields a script can read the fields of other nodes and, with
``directOutput TRUE``, set them (the change is an event into that node).
"""

from __future__ import annotations

import atexit
import dataclasses
import itertools
import json
import logging
import os
import re
import threading
import weakref
import zlib
from pathlib import Path
from time import monotonic as _monotonic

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
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ScriptValueError(f"not a {ftype.name} value ({exc})") from None
    except RecursionError:
        raise ScriptValueError(f"not a {ftype.name} value (nested too deeply)") from None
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
    """Raise :class:`_Miss` for the [serial, field] pairs the prelude recorded, if any
    (anything else, from a script that tampered with the runtime, is ignored)."""
    if not pairs or not isinstance(pairs, list):
        return
    fields = {(serial, name) for serial, name in
              (p for p in pairs if isinstance(p, list) and len(p) == 2)
              if type(serial) is int and isinstance(name, str)}
    if fields:
        raise _Miss(fields)


def _read_json(text):
    """``json.loads(text)``, or None for text that is not JSON or nests too deeply."""
    if not isinstance(text, str):
        return None
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        return None


def _well_formed(result) -> bool:
    """Is ``result`` what the prelude's ``__collect`` returns (a script may have changed
    the objects it is built from)?"""
    return (isinstance(result, dict)
            and all(isinstance(result.get(key), list)
                    for key in ("fields", "nodes", "missing", "printed")))


def _warn_refetch(node: Node) -> None:
    warn(f"the script reads more than {MAX_REFETCH} batches of node fields; stopped",
         node.loc, node.label(), "url")


# -- the sandbox process ------------------------------------------------------------------
#: Seconds past :data:`TIME_LIMIT_S` a call may take before the sandbox process is killed.
#: QuickJS checks its time limit between bytecodes only: a regular expression that
#: backtracks catastrophically, or one multiplication of huge BigInts, runs on inside one
#: of them (ignoring SIGTERM too, as it never returns to Python); the kill stops it.
WATCHDOG_GRACE_S = 1.0

#: Seconds all Scripts together may run at one timestamp (one frame's cascade): many
#: Scripts each running up to the per-call limit cannot add up past it; once it is
#: spent, the frame's remaining script calls are skipped with one warning.
FRAME_BUDGET_S = 5 * TIME_LIMIT_S

#: Address space of the sandbox process, which holds every Script context of this
#: process (each one also held to MEMORY_LIMIT_BYTES): many contexts cannot add up past
#: it.  0: no limit.
SANDBOX_PROCESS_BYTES = 2 << 30

# The sandbox process: QuickJS contexts, one request at a time over stdin/stdout
# (4-byte length, then JSON).  It imports nothing of x3dtrace, so it starts in
# milliseconds and a script's worst can only end it.
_WORKER_SOURCE = r"""
import json, struct, sys
import quickjs
total = int(sys.argv[1])
if total > 0:
    try:
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (total, total))
    except (ImportError, ValueError, OSError):
        pass
read, write = sys.stdin.buffer, sys.stdout.buffer
contexts = {}
while True:
    head = read.read(4)
    if len(head) < 4:
        break
    op, key, text = json.loads(read.read(struct.unpack("<I", head)[0]))
    try:
        if op == "new":
            memory, seconds = text
            context = quickjs.Context()
            context.set_memory_limit(memory)
            context.set_time_limit(seconds)
            contexts[key] = context
            reply = ["ok", None]
        elif op == "drop":
            for k in key:
                contexts.pop(k, None)
            reply = ["ok", None]
        else:
            value = contexts[key].eval(text)
            ok = value is None or isinstance(value, (str, bool, int, float))
            reply = ["ok", value if ok else None]
    except quickjs.JSException as exc:
        reply = ["js", str(exc)]
    except MemoryError:
        reply = ["js", "InternalError: out of memory"]
    except Exception as exc:
        reply = ["js", "InternalError: " + type(exc).__name__ + ": " + str(exc)]
    try:
        data = json.dumps(reply).encode()
    except (ValueError, OverflowError, RecursionError):
        data = json.dumps(["js", "InternalError: unreadable result"]).encode()
    write.write(struct.pack("<I", len(data)) + data)
    write.flush()
"""


class _Stopped(Exception):
    """The sandbox process was killed (the call ran past the watchdog) or died."""


class _ContextLost(Exception):
    """The context lived in a sandbox process that has since been killed."""


class _Worker:
    """One sandbox process and its pipes; requests are serialised by a lock."""

    def __init__(self):
        import subprocess
        import sys

        self.owner = os.getpid()
        self.process = subprocess.Popen(
            [sys.executable, "-c", _WORKER_SOURCE, str(SANDBOX_PROCESS_BYTES)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            bufsize=0)
        self.alive = True
        self.lock = threading.Lock()
        self.dropped: list = []              # keys of collected contexts, sent later

    def request(self, op: str, key, text="") -> list:
        """Send one request; its reply ``[kind, value]``.  Raises :class:`_Stopped` (and
        kills the process) when no reply comes within the time limit and grace."""
        import select
        import struct

        with self.lock:
            if not self.alive:
                raise _ContextLost
            try:
                if self.dropped and op != "drop":
                    keys, self.dropped = self.dropped, []
                    self._send(["drop", keys, ""])
                    self._receive(TIME_LIMIT_S + WATCHDOG_GRACE_S, select, struct)
                self._send([op, key, text])
                return self._receive(TIME_LIMIT_S + WATCHDOG_GRACE_S, select, struct)
            except (OSError, ValueError, EOFError) as exc:
                self.kill()
                raise _Stopped(f"the script's process ended ({exc.__class__.__name__})") \
                    from None
            except BaseException:
                self.kill()          # interrupted mid-request: its reply would come later
                raise

    def _send(self, message) -> None:
        import struct

        data = json.dumps(message).encode()
        view = memoryview(struct.pack("<I", len(data)) + data)
        fd = self.process.stdin.fileno()
        while view:
            view = view[os.write(fd, view):]

    def _receive(self, timeout: float, select, struct):
        import time

        deadline = time.monotonic() + timeout
        head = self._read(4, deadline, select)
        return json.loads(self._read(struct.unpack("<I", head)[0], deadline, select))

    def _read(self, size: int, deadline: float, select) -> bytes:
        """``size`` bytes from the process (unbuffered: select sees what is left),
        waiting until ``deadline`` at most."""
        import time

        fd = self.process.stdout.fileno()
        chunks, got = [], 0
        while got < size:
            ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                self.kill()
                raise _Stopped(f"ran longer than {TIME_LIMIT_S:g} s and was stopped")
            chunk = os.read(fd, size - got)
            if not chunk:
                raise EOFError("end of output")
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)

    def kill(self) -> None:
        self.alive = False
        try:
            self.process.kill()
            self.process.wait(5)
        except (OSError, ValueError, TimeoutError):
            pass
        for stream in (self.process.stdin, self.process.stdout):
            try:
                stream.close()
            except (OSError, ValueError):
                pass


_WORKER_LOCK = threading.Lock()
_WORKER: _Worker | None = None
_KEYS = itertools.count()


def _worker() -> _Worker:
    """This process's live sandbox process (a new one after a kill, or in a forked
    child, which must not talk to its parent's)."""
    global _WORKER
    with _WORKER_LOCK:
        if _WORKER is None or not _WORKER.alive or _WORKER.owner != os.getpid():
            _WORKER = _Worker()
        return _WORKER


@atexit.register
def _shutdown() -> None:
    """End this process's sandbox process with it (it also ends when its stdin closes)."""
    worker = _WORKER
    if worker is not None and worker.alive and worker.owner == os.getpid():
        worker.kill()


def _drop(worker: _Worker, key: int) -> None:
    if worker.alive and worker.owner == os.getpid():
        worker.dropped.append(key)           # sent with the next request (no lock in GC)


class _Context:
    """A QuickJS context in the sandbox process, with the time and memory limits;
    ``eval`` as quickjs.Context's (a non-primitive result is None)."""

    def __init__(self):
        import quickjs

        self._error = quickjs.JSException
        self.worker = _worker()
        self.key = next(_KEYS)
        self.worker.request("new", self.key, [MEMORY_LIMIT_BYTES, TIME_LIMIT_S])
        weakref.finalize(self, _drop, self.worker, self.key)

    def eval(self, text: str):
        kind, value = self.worker.request("eval", self.key, text)
        if kind == "js":
            raise self._error(value)
        return value


def _sandbox() -> _Context:
    """A fresh QuickJS context with the time and memory limits, in the sandbox process."""
    return _Context()


@dataclasses.dataclass
class _State:
    """One Script's context at this timestamp and the calls made in it so far."""

    context: object
    history: list                           # [(data JSON, JS text)] in order
    wanted: set                             # {(serial, field)} handed over before calls


def random_seed(node: Node, time: float) -> int:
    """The seed of ``Math.random`` for ``node``'s script at ``time``: from the scene's
    content (the script's code, its line and DEF name) and the time, never from where the
    file lives, so a copy of the scene elsewhere (a cluster worker's) draws the same
    numbers."""
    source = node.type.source
    code = source.code if source is not None else ""
    line = node.loc.line if node.loc is not None else 0
    return zlib.crc32(f"{line}|{node.def_name or ''}|{time!r}|{code}".encode())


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
        self.spent = 0.0                     # seconds the scripts ran at this timestamp
        self.over_budget = False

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
        seed = random_seed(node, self.time)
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
            try:
                state.context = self._new_context(node)
            except (_Stopped, _ContextLost) as exc:
                warn(f"script error in the runtime's setup: {exc or 'process lost'}", node.loc,
                     node.label(), "url")
                raise _ScriptFailed from None
            try:
                data = self._data(state.wanted)
                self._eval(node, state, data, "\n" * CODE_OFFSET + node.type.source.code,
                           "the script's code")
                for data, text in state.history:
                    self._eval(node, state, data, text, None)
                return
            except _Miss as miss:
                state.wanted.update(miss.fields)
            except _ContextLost:
                continue                         # another script's kill: build it again
        _warn_refetch(node)
        raise _ScriptFailed

    def _eval(self, node: Node, state: _State, data: str, text: str, what: str | None):
        """Evaluate ``text`` with node fields ``data``; its result (JSON), or None on a
        script error (reported if ``what`` names the call).  Raises :class:`_Miss`."""
        import quickjs

        if self.spent > FRAME_BUDGET_S:
            if not self.over_budget:
                self.over_budget = True
                warn(f"the Scripts ran {self.spent:.1f} s at time {self.time:g}, past the "
                     f"budget of {FRAME_BUDGET_S:g} s for one frame; the frame's other script "
                     "calls are skipped", node.loc, node.label(), "url")
            raise _ScriptFailed
        context = state.context
        started = _monotonic()
        try:
            context.eval("__data = " + data)
            result = context.eval(text)
        except _Stopped as exc:
            self.spent += _monotonic() - started
            warn(f"script error in {what or 'a call run again'}: {exc}", node.loc,
                 node.label(), "url")
            raise _ScriptFailed from None
        except quickjs.JSException as exc:
            self.spent += _monotonic() - started
            _raise_missing(self._take_missing(context))
            if what is not None:
                self._report(node, what, exc)
                if what == "the script's code":
                    raise _ScriptFailed from None
            return None
        self.spent += _monotonic() - started
        if not isinstance(result, str):
            _raise_missing(self._take_missing(context))
            return None
        parsed = _read_json(result)
        if not _well_formed(parsed):
            if what is not None:
                warn(f"script error in {what}: its result cannot be read (the script changed "
                     "the objects x3dtrace reads its events from, or nested them too deeply); "
                     "its events are dropped", node.loc, node.label(), "url")
            return None
        _raise_missing(parsed["missing"])
        return parsed

    @staticmethod
    def _take_missing(context):
        import quickjs

        try:
            return _read_json(context.eval("__takeMissing()"))
        except (quickjs.JSException, _Stopped, _ContextLost):
            return None

    def _call(self, node: Node, what: str, text: str) -> list:
        state = self.states[node.serial]
        for _ in range(MAX_REFETCH):
            data = self._data(state.wanted)
            try:
                result = self._eval(node, state, data, text, what)
            except _ScriptFailed:
                del self.states[node.serial]
                return []
            except (_Miss, _ContextLost) as reason:
                if isinstance(reason, _Miss):
                    state.wanted.update(reason.fields)
                try:
                    self._rebuild(node, state)     # a lost context: built again elsewhere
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
        for text in result["printed"][:1000]:
            _LOG.info("%s: %s", node.label(), str(text)[:10_000])
        events = []
        for item in result["fields"]:
            if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str)):
                continue                       # not the prelude's: a tampered runtime
            name, data = item
            spec = node.type.field(name)
            if spec is None or name not in node.type.declared or spec.access is Access.INIT:
                continue
            try:
                events.append((node, name, _from_json(spec.type, data, self.nodes), False))
            except ScriptValueError as exc:
                warn(f"{what} sent {name}: {exc}; event dropped", node.loc, node.label(), name)
        for item in result["nodes"]:
            if not (isinstance(item, list) and len(item) == 4 and type(item[0]) is int
                    and isinstance(item[1], str)):
                continue                       # not the prelude's: a tampered runtime
            serial, name, _, data = item
            target = self.nodes.get(serial)
            if target is None:
                continue
            spec = target.type.field(name)
            if spec is None:
                continue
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
    try:
        context = _sandbox()
        # Parse without running: the code becomes the body of a function never called.
        context.eval("(function(){" + "\n" * CODE_OFFSET + source.code + "\n})")
    except (_Stopped, _ContextLost) as exc:
        warn(f"script cannot be compiled: {exc or 'process lost'}; the Script sends no events",
             loc, label, "url")
        return None
    except quickjs.JSException as exc:
        text = str(exc).strip()
        warn(f"script does not compile: {text.splitlines()[0]}; the Script sends no events",
             _code_loc(source, loc, text), label, "url")
        return None
    return source
