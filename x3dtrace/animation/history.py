"""The event history of a scene from load (t = 0) to t: events into TimeSensors followed.

A browser changes a TimeSensor when an event arrives at its ``startTime``,
``stopTime``, ``pauseTime``, ``resumeTime``, ``enabled``, ``loop`` or
``cycleInterval`` (ISO/IEC 19775-1 8.4.1; X3D-NOTES section 5).  The events come
from sensors that need no user (ProximitySensor and VisibilitySensor, from the
bound camera; LoadSensor at load; :mod:`x3dtrace.animation.sensors`), from other
TimeSensors (``isActive``, ``cycleTime``, ``isPaused``) and through the event
utilities and Scripts between them.  A frame must not depend on the frames before
it, so the history is derived from the scene alone: :func:`history` simulates
forward from 0, through the *event times only* (never per frame), and returns an
immutable :class:`History`: each TimeSensor's runs (its parameters as a function of
time) and each region sensor's readings.  It is built once per scene (and horizon)
and shared by every frame and thread; a longer horizon rebuilds it from 0, and the
result up to t is the same whatever the horizon.

The rules (8.4.1), applied at the event's timestamp τ:

* ``startTime``: ignored while the sensor is active; otherwise the sensor starts at
  max(startTime, τ) (a startTime in the past starts it at τ with the fraction
  counted from startTime, unless that one cycle is already over).
* ``stopTime``: ignored while active when ≤ startTime; otherwise it stops the run at
  max(stopTime, τ).
* ``cycleInterval``: ignored while active.
* ``loop``: FALSE while active ends the run at the end of the current cycle; TRUE
  keeps it running.
* ``pauseTime``/``resumeTime``: the pause schedule of the running sensor (a second
  pause in one run counts the first one's length in the run's start).
* ``enabled`` FALSE stops a running sensor at τ (isActive FALSE); TRUE again starts
  it if its startTime has come and its cycle is not over.
* Events into a sensor that is not running change the field; a run that has not
  started yet is rescheduled from the new values.

What is followed: the *discrete* outputs (``isActive``, ``isPaused``, ``cycleTime``
of TimeSensors; ``isActive``, ``enterTime``, ``exitTime`` of region sensors;
LoadSensor's outputs and Scripts' ``initialize()`` at load) along any chain of
event utilities and Scripts (each run as at its timestamp: Scripts keep no state
between timestamps).  A chain into a time field that starts from a continuous
output (``fraction_changed``, ``time``, ``elapsedTime``, ``position_changed``, …)
is not followed; loading warns about it (:func:`unfollowed_routes`).

Camera-dependent crossings (a moving viewpoint, a moving sensor) are found by
sampling the readings every :data:`SAMPLE_STEP` seconds after each event time and
refining a change by bisection to :data:`PRECISION` seconds; a reading that changes
and changes back within one step is missed.  At most :data:`MAX_EVENT_TIMES` event
times are simulated; after that a warning says the history stops there.
"""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np

from x3dtrace.animation import sensors as sn
from x3dtrace.animation.propagate import Network, propagate
from x3dtrace.animation.timesensor import TimeSensorState, timesensor_state
from x3dtrace.model.errors import warn
from x3dtrace.model.nodes import Node, SceneGraph
from x3dtrace.model.scripts import is_script

#: Seconds between samples of the camera-dependent sensors between event times.
SAMPLE_STEP = 1.0 / 60.0
#: Bisection refines a crossing found between two samples to this many seconds.
PRECISION = 1e-7
#: Event times simulated at most (each is one cascade); then a warning.
MAX_EVENT_TIMES = 10_000

#: The fields of a TimeSensor whose events the history follows.
TIME_FIELDS = ("startTime", "stopTime", "pauseTime", "resumeTime", "enabled", "loop",
               "cycleInterval")
#: Outputs whose events are discrete (a few instants), so chains from them are followed.
DISCRETE_OUTPUTS = {
    "TimeSensor": ("isActive", "isPaused", "cycleTime"),
    "ProximitySensor": ("isActive", "enterTime", "exitTime"),
    "VisibilitySensor": ("isActive", "enterTime", "exitTime"),
    "LoadSensor": ("isActive", "isLoaded", "loadTime", "progress"),
}
#: Sensors that need a user: their events never come, so chains from them are silent.
USER_SENSORS = ("TouchSensor", "PlaneSensor", "SphereSensor", "CylinderSensor", "KeySensor",
                "StringSensor", "TransformSensor")

_INF = math.inf


def time_field(node: Node, field: str) -> str | None:
    """The TimeSensor field an input event named ``field`` sets, or None."""
    if "timesensor" not in node.type.roles:
        return None
    base = field.removeprefix("set_")
    return base if base in TIME_FIELDS else None


# -- one TimeSensor's runs ----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Run:
    """One stretch of a TimeSensor's life with fixed parameters, from ``begin`` on.

    The state at t ≥ begin is :func:`timesensor_state` of these parameters, frozen at
    ``cut`` (isActive FALSE from then: ``enabled`` set FALSE).  ``fresh``: the run
    starts the sensor (its start is an event), rather than continuing a running one."""

    begin: float
    start: float
    cycle_interval: float
    loop: bool
    stop: float
    pause: float
    resume: float
    cut: float = _INF
    fresh: bool = True

    def state(self, t: float) -> TimeSensorState:
        at = min(t, self.cut)
        state = timesensor_state(at, cycle_interval=self.cycle_interval, loop=self.loop,
                                 start_time=self.start, stop_time=self.stop,
                                 pause_time=self.pause, resume_time=self.resume)
        if t >= self.cut and state.emitted:
            state = dataclasses.replace(state, is_active=False, is_paused=False)
        return state

    def end(self) -> float:
        """When the run stops (inf for a loop without stop), pauses included."""
        stop = self.stop if self.stop > self.start else _INF
        pause_len = 0.0
        natural = self.start + self.cycle_interval if not self.loop else _INF
        if self.resume != self.pause and self.start <= self.pause < min(natural, stop):
            pause_len = (self.resume - self.pause) if self.resume > self.pause else _INF
        return min(natural + pause_len, stop, self.cut)

    def to_real(self, e: float) -> float:
        """Scene time at which the run's elapsed time (pauses excluded) reaches ``e``."""
        t = self.start + e
        if self.resume != self.pause and self.start <= self.pause < t:
            if self.resume <= self.pause:
                return _INF
            t += self.resume - self.pause
        return t


def _runs_state(runs, t: float) -> TimeSensorState | None:
    """The state of the latest run (begun by t) that has emitted by t, or None."""
    for run in reversed(runs):
        if run.begin <= t:
            state = run.state(t)
            if state.emitted:
                return state
    return None


class _Sensor:
    """A TimeSensor during the simulation: its current field values and its runs."""

    def __init__(self, node: Node):
        self.node = node
        self.fields = {f: node[f] for f in TIME_FIELDS}
        self.runs: list[Run] = []
        self.changes: list[tuple[float, str, object]] = []      # (τ, field, value) applied
        if self.fields["enabled"]:
            self.runs.append(self._from_fields(-_INF, fresh=True))
        self.emitted_start = False
        self.after = -_INF               # events up to and including this time were sent

    def _from_fields(self, begin, fresh=True) -> Run:
        f = self.fields
        return Run(begin, float(f["startTime"]), float(f["cycleInterval"]), bool(f["loop"]),
                   float(f["stopTime"]), float(f["pauseTime"]), float(f["resumeTime"]),
                   fresh=fresh)

    def state(self, t: float) -> TimeSensorState | None:
        return _runs_state(self.runs, t)

    def _append(self, run: Run):
        self.runs.append(run)
        if run.fresh:
            self.emitted_start = False

    def _drop_pending(self, tau: float) -> bool:
        dropped = False
        while self.runs and not self.runs[-1].state(tau).emitted:
            self.runs.pop()
            dropped = True
        return dropped

    def _schedule(self, tau: float, force: bool) -> None:
        """After a change while not running: start or reschedule from the fields."""
        pending = self._drop_pending(tau)
        if not self.fields["enabled"] or not (force or pending):
            return
        run = self._from_fields(tau)
        state = run.state(tau)
        if state.emitted and not state.is_active:
            return                                  # its one cycle is already over
        self._append(run)

    def apply(self, tau: float, field: str, value) -> None:
        state = self.state(tau)
        active = state is not None and state.is_active
        run = self.runs[-1] if self.runs else None
        if field in ("startTime", "cycleInterval"):
            if active:
                return
            if field == "cycleInterval" and not float(value) > 0:
                return
            self.fields[field] = float(value)
            self._schedule(tau, force=field == "startTime")
        elif field == "stopTime":
            value = float(value)
            if active and value <= run.start:
                return
            self.fields[field] = value
            if active:
                self._append(dataclasses.replace(run, begin=tau, stop=max(value, tau),
                                                 fresh=False))
            else:
                self._schedule(tau, force=False)
        elif field == "enabled":
            value = bool(value)
            self.fields[field] = value
            if not value:
                if active:
                    self._append(dataclasses.replace(run, begin=tau, cut=tau, fresh=False))
                else:
                    self._drop_pending(tau)
            elif not active:
                self._schedule(tau, force=True)
        elif field == "loop":
            value = bool(value)
            self.fields[field] = value
            if not active:
                self._schedule(tau, force=False)
            elif value and not run.loop:
                self._append(dataclasses.replace(run, begin=tau, loop=True, fresh=False))
            elif not value and run.loop:
                ci = run.cycle_interval
                cycles = math.floor(state.elapsed_time / ci) + 1
                end = run.to_real(cycles * ci)
                if end > tau:
                    stop = min(end, run.stop) if run.stop > run.start else end
                    self._append(dataclasses.replace(run, begin=tau, stop=stop, fresh=False))
        else:                                        # pauseTime, resumeTime
            value = float(value)
            self.fields[field] = value
            if not active:
                self._schedule(tau, force=False)
                return
            start = run.start
            if field == "pauseTime" and run.pause < run.resume <= tau:
                start += run.resume - run.pause      # the finished pause, folded in
            self._append(dataclasses.replace(run, begin=tau, start=start,
                                             pause=self.fields["pauseTime"],
                                             resume=self.fields["resumeTime"], fresh=False))
        self.changes.append((tau, field, self.fields[field]))

    def upcoming(self):
        """(time, [(field, value), ...]) of this sensor's next discrete events after
        :attr:`after` (a fresh run's start may be at :attr:`after` itself), or None."""
        if not self.runs:
            return None
        run = self.runs[-1]
        found = []                                   # (time, order, field, value)
        after = self.after
        if run.fresh and not self.emitted_start:
            begin = max(run.start, run.begin)
            if begin < run.end():
                found.append((begin, 0, "start", None))
        lo = max(after, run.begin)
        end = run.end()
        if end < _INF and end > lo:
            found.append((end, 3, "isActive", False))
        stop = run.stop if run.stop > run.start else _INF
        natural = run.start + run.cycle_interval if not run.loop else _INF
        if run.resume != run.pause and run.start <= run.pause < min(natural, stop, run.cut):
            if run.pause > lo and run.pause < end:
                found.append((run.pause, 1, "isPaused", True))
            if run.pause < run.resume < end and run.resume > lo:
                found.append((run.resume, 1, "isPaused", False))
        if run.loop:
            ci = run.cycle_interval
            state = run.state(max(lo, run.start))
            n = math.floor(state.elapsed_time / ci) + 1
            t_cycle = run.to_real(n * ci)
            while t_cycle <= lo:
                n += 1
                t_cycle = run.to_real(n * ci)
            if t_cycle < end:
                found.append((t_cycle, 2, "cycleTime", t_cycle))
        if not found:
            return None
        first = min(t for t, *_ in found)
        return first, [(fld, val) for t, _, fld, val in sorted(found) if t == first]

    def sent(self, tau: float, events) -> list:
        """Mark the events at ``tau`` as sent; the node's output events."""
        out = []
        for field, value in events:
            if field == "start":
                self.emitted_start = True
                state = self.runs[-1].state(tau)
                out += [("isActive", True), ("cycleTime", float(state.cycle_time))]
            else:
                out.append((field, value))
        self.after = tau
        return out


# -- the whole scene -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class History:
    """What the scene's events did from 0 to :attr:`horizon` (immutable).

    runs : ``{serial: (Run, ...)}`` for TimeSensors that received events (the others
        follow their file values); changes : ``{serial: ((τ, field, value), ...)}``
        their fields' values from each τ on; readings : ``{serial: ((τ, active,
        position, orientation), ...)}`` of the tracked region sensors, from each τ on;
    load : the LoadSensors' events at load; complete : False when :data:`MAX_EVENT_TIMES`
        cut the simulation short (at :attr:`horizon`).
    """

    horizon: float
    runs: dict
    changes: dict
    readings: dict
    load: tuple
    tracked: frozenset
    complete: bool = True

    def timesensor(self, node: Node, t: float) -> TimeSensorState | None:
        """The TimeSensor's state at ``t`` (None: it has emitted nothing yet)."""
        runs = self.runs.get(node.serial)
        if runs is None:
            get = node.values.__getitem__
            state = timesensor_state(t, cycle_interval=get("cycleInterval"), loop=get("loop"),
                                     start_time=get("startTime"), stop_time=get("stopTime"),
                                     pause_time=get("pauseTime"), resume_time=get("resumeTime"),
                                     enabled=get("enabled"))
            return state if state.emitted else None
        return _runs_state(runs, t)

    def fields_at(self, node: Node, t: float) -> dict:
        """The TimeSensor fields events changed by ``t``: ``{field: value}``."""
        out = {}
        for tau, field, value in self.changes.get(node.serial, ()):
            if tau <= t:
                out[field] = value
        return out

    def reading(self, node: Node, t: float):
        """Region-sensor events by ``t``: ``(active, enter, exit, position, orientation)``
        with enter/exit None when none happened, or None when nothing was sent."""
        log = self.readings.get(node.serial, ())
        last, enter, leave = None, None, None
        for tau, active, position, orientation in log:
            if tau > t:
                break
            if active and (last is None or not last[1]):
                enter = tau
            if not active and last is not None and last[1]:
                leave = tau
            last = (tau, active, position, orientation)
        if last is None or (not last[1] and enter is None):
            return None
        return last[1], enter, leave, last[2], last[3]


def _routes_into(net: Network):
    into = {}
    for route in net.graph.routes:
        into.setdefault((route.to_node.serial, route.to_field), []).append(route)
    return into


def _utility(node: Node) -> bool:
    return "interpolator" in node.type.roles or is_script(node)


def upstream(net: Network, targets):
    """The (node, output field) sources whose events reach any of ``targets`` (a set of
    (serial, input field)), through event utilities, Scripts and inputOutput fields."""
    into = _routes_into(net)
    inputs_of = {}
    for route in net.graph.routes:
        inputs_of.setdefault(route.to_node.serial, set()).add(route.to_field)
    stack, seen, sources = list(targets), set(), set()
    while stack:
        key = stack.pop()
        if key in seen:
            continue
        seen.add(key)
        for route in into.get(key, ()):
            src = route.from_node
            sources.add((src, route.from_field))
            if _utility(src):
                stack.extend((src.serial, f) for f in inputs_of.get(src.serial, ()))
            elif route.from_field.endswith("_changed") or src.type.field(route.from_field):
                base = route.from_field.removesuffix("_changed")
                stack.extend((src.serial, f) for f in (base, "set_" + base))
    return sources


def time_targets(net: Network) -> set:
    """(serial, input field) of every ROUTE into a followed TimeSensor field."""
    return {(r.to_node.serial, r.to_field) for r in net.graph.routes
            if time_field(r.to_node, r.to_field)}


def unfollowed_routes(graph: SceneGraph) -> list:
    """ROUTEs into TimeSensor fields reached from a continuous output (whose events the
    history does not follow), with that output: ``[(route, (node, field)), ...]``."""
    net = Network(graph)
    out = []
    for route in graph.routes:
        if not time_field(route.to_node, route.to_field):
            continue
        for node, field in upstream(net, {(route.to_node.serial, route.to_field)}):
            if _utility(node) or node.type_name in USER_SENSORS:
                continue
            if node.type_name == "TimeSensor" and field in DISCRETE_OUTPUTS["TimeSensor"]:
                continue
            if field in DISCRETE_OUTPUTS.get(node.type_name, ()):
                continue
            if node.type_name not in DISCRETE_OUTPUTS and "sensor" not in node.type.roles:
                continue                   # a field's x_changed: an event from elsewhere
            out.append((route, (node, field)))
            break
    return out


def _ancestors(graph: SceneGraph, wanted) -> set:
    """Serials of the nodes in ``wanted`` and of every group above them (every path)."""
    found, memo = set(), {}

    def visit(node, path):
        if node.serial in wanted:
            found.update(path)
            found.add(node.serial)
        key = node.serial
        if memo.get(key, 0) > 64:                  # a node USEd very often: enough paths
            return
        memo[key] = memo.get(key, 0) + 1
        for child in node.children_nodes():
            visit(child, path + (node.serial,))

    for root in graph.roots:
        visit(root, ())
    return found


class OverlayValues:
    """A FieldValues look-alike over an overlay (sensors.py reads ``get``)."""

    __slots__ = ("overlay", "time")

    def __init__(self, overlay: dict, time: float):
        self.overlay, self.time = overlay, time

    def get(self, node: Node, field: str):
        return self.overlay.get((node.serial, field), node.values[field])


def timesensor_events(node: Node, state: TimeSensorState | None) -> list:
    if state is None:
        return []
    events = [(node, "fraction_changed", state.fraction), (node, "isActive", state.is_active),
              (node, "isPaused", state.is_paused), (node, "elapsedTime", state.elapsed_time)]
    if state.time is not None:
        events.append((node, "time", state.time))
    if state.cycle_time is not None:
        events.append((node, "cycleTime", state.cycle_time))
    return events


def region_events(node: Node, reading, with_pose: bool) -> list:
    """A region sensor's latest events from :meth:`History.reading`'s tuple."""
    if reading is None:
        return []
    active, enter, leave, position, orientation = reading
    events = [(node, "isActive", active)]
    if enter is not None:
        events.append((node, "enterTime", float(enter)))
    if leave is not None:
        events.append((node, "exitTime", float(leave)))
    if with_pose and position is not None and node.type_name == "ProximitySensor":
        events += [(node, "position_changed", np.asarray(position, float)),
                   (node, "orientation_changed", np.asarray(orientation, float)),
                   (node, "centerOfRotation_changed", np.zeros(3))]
    return events


class _Builder:
    def __init__(self, net: Network, horizon: float, seed_splines: bool):
        self.net, self.horizon, self.seed = net, horizon, seed_splines
        self.load = tuple(sn.load_events(net.graph, net.nodes))
        targets = time_targets(net)
        self.sources = upstream(net, targets) if targets else set()
        self.needs_scripts = any(is_script(n) for n, _ in self.sources)
        self.timesensors = {n.serial: _Sensor(n) for n in net.nodes
                            if "timesensor" in n.type.roles}
        self.targets = {s for s, _ in targets}
        relevant = {(n.serial, f) for n, f in self.sources}
        self.emitting = [s for s in self.timesensors.values()
                         if any((s.node.serial, f) in relevant
                                for f in DISCRETE_OUTPUTS["TimeSensor"])]
        routed = {(r.from_node.serial, r.from_field) for r in net.graph.routes}
        self.region = [n for n in net.nodes if n.type_name in sn.REGION_SENSORS
                       and any((n.serial, f) in routed for f in DISCRETE_OUTPUTS[n.type_name])]
        self.readings = {n.serial: [] for n in self.region}
        self.dynamic = False
        self.loaded = False
        if self.region:
            route_targets = {r.to_node.serial for r in net.graph.routes}
            watched = {n.serial for n in self.region} | {
                n.serial for n in net.nodes
                if "viewpoint" in n.type.roles or "navigation" in n.type.roles}
            self.dynamic = bool(route_targets & _ancestors(net.graph, watched))

    # values of the scene at τ under the history so far (no time events followed)
    def values(self, tau: float) -> OverlayValues:
        batch = list(self.load)
        for sensor in self.timesensors.values():
            batch += timesensor_events(sensor.node, sensor.state(tau))
        for node in self.region:
            batch += region_events(node, self._reading(node, tau), False)
        overlay = propagate(self.net, tau, ["load", batch], self.seed,
                            capture=lambda n, f, v: time_field(n, f) is not None)
        return OverlayValues(overlay, tau)

    def _reading(self, node: Node, tau: float):
        log = self.readings[node.serial]
        hist = History(0, {}, {}, {node.serial: tuple(log)}, (), frozenset())
        return hist.reading(node, tau)

    def sense(self, tau: float) -> dict:
        readings = sn.sense(self.net.graph, self.values(tau))
        return {n.serial: readings.get(n.serial, (n, False, None, None)) for n in self.region}

    def active_key(self, readings: dict) -> tuple:
        return tuple(readings[n.serial][1] for n in self.region)

    def cascade(self, tau: float, events: list) -> None:
        """One timestamp of discrete events; apply what arrives at time fields."""
        captured = []

        def capture(node, field, value):
            base = time_field(node, field)
            if base is None:
                return False
            captured.append((node, base, value))
            return True

        if tau == 0.0 and not self.loaded:
            batches = (["load"] if self.net.scripts else []) + [events]   # initialize() events
            self.loaded = True
        else:
            batches = (["init"] if self.needs_scripts else []) + [events]
        propagate(self.net, tau, batches, self.seed, capture=capture)
        for node, field, value in captured:
            self.timesensors[node.serial].apply(tau, field, value)

    def record(self, tau: float, readings: dict, before: dict | None) -> list:
        events = []
        for node in self.region:
            _, active, position, orientation = readings[node.serial]
            was = before[node.serial][1] if before is not None else False
            if active == was and before is not None:
                continue
            if before is None and not active:
                continue
            self.readings[node.serial].append((tau, active, position, orientation))
            events.append((node, "isActive", active))
            events.append((node, "enterTime" if active else "exitTime", tau))
        return events

    def crossing(self, a: float, b_limit: float, base: tuple):
        """The first time in (a, b_limit] the readings differ from ``base`` (sampled on
        a grid from ``a`` and bisected), with those readings; or None."""
        prev, i = a, 1
        while True:
            s = a + i * SAMPLE_STEP
            last = s >= b_limit
            s = min(s, b_limit) if b_limit < _INF else s
            readings = self.sense(s)
            if self.active_key(readings) != base:
                lo, hi, hit = prev, s, readings
                while hi - lo > PRECISION:
                    mid = 0.5 * (lo + hi)
                    r = self.sense(mid)
                    if self.active_key(r) != base:
                        hi, hit = mid, r
                    else:
                        lo = mid
                return hi, hit
            if last or s > self.horizon:
                return None
            prev, i = s, i + 1

    def build(self) -> History:
        complete = True
        tau = 0.0
        readings = self.sense(0.0) if self.region else {}
        events = list(self.load) + self.record(0.0, readings, None) if self.region else list(
            self.load)
        steps = 0
        if not (self.targets or self.region):
            return self.result(True)
        for sensor in self.emitting:
            up = sensor.upcoming()
            if up is not None and up[0] <= 0.0:
                events += [(sensor.node, f, v) for f, v in sensor.sent(up[0], up[1])]
        while True:
            if events or (tau == 0.0 and not self.loaded and self.net.scripts):
                steps += 1
                if steps > MAX_EVENT_TIMES:
                    warn(f"the event history stops at t = {tau:g} s: more than "
                         f"{MAX_EVENT_TIMES} event times; later events into TimeSensors are "
                         "not followed", None, self.net.graph.path)
                    complete = False
                    break
                self.cascade(tau, events)
            nxt = [(up[0], sensor, up[1]) for sensor in self.emitting
                   if (up := sensor.upcoming()) is not None]
            t_next = min((t for t, *_ in nxt), default=_INF)
            if self.dynamic:
                found = self.crossing(tau, t_next, self.active_key(readings))
                if found is not None and found[0] < t_next:
                    tau, new = found
                    if tau > self.horizon:
                        break
                    events = self.record(tau, new, readings)
                    readings = new
                    continue
            if t_next > self.horizon:
                break
            tau = t_next
            events = []
            for t, sensor, evs in nxt:
                if t == t_next:
                    events += [(sensor.node, f, v) for f, v in sensor.sent(t, evs)]
            if self.dynamic:
                new = self.sense(tau)
                events += self.record(tau, new, readings)
                readings = new
        return self.result(complete)

    def result(self, complete: bool) -> History:
        runs = {s: tuple(x.runs) for s, x in self.timesensors.items()
                if x.node.serial in self.targets}
        changes = {s: tuple(x.changes) for s, x in self.timesensors.items() if x.changes}
        return History(self.horizon, runs, changes,
                       {s: tuple(v) for s, v in self.readings.items()}, self.load,
                       frozenset(self.readings), complete)


def build(graph: SceneGraph, horizon: float, seed_splines: bool = False,
          net: Network | None = None) -> History:
    """The :class:`History` of ``graph`` from 0 to ``horizon`` seconds (pure)."""
    return _Builder(net or Network(graph), float(horizon), seed_splines).build()


#: Built histories, by scene: ``id(graph)`` → (graph, seed_splines, Network, History); the
#: graph is kept so its id cannot be reused while the entry lives.  Bounded (LRU).
_CACHE: dict = {}
_CACHE_SIZE = 8
_LOCK = threading.Lock()


def network(graph: SceneGraph) -> Network:
    """The graph's :class:`Network`, built once per graph."""
    with _LOCK:
        entry = _CACHE.get((id(graph), "net"))
        if entry is not None and entry[0] is graph:
            return entry[1]
    net = Network(graph)
    with _LOCK:
        _CACHE[(id(graph), "net")] = (graph, net)
        _trim()
    return net


def _trim():
    while len(_CACHE) > 2 * _CACHE_SIZE:
        del _CACHE[next(iter(_CACHE))]


def history(graph: SceneGraph, t: float, seed_splines: bool = False) -> History:
    """The scene's history up to at least ``t``: built once and reused by every frame;
    a later ``t`` rebuilds it (from 0) to twice the old horizon or ``t``."""
    key = (id(graph), bool(seed_splines))
    with _LOCK:
        entry = _CACHE.get(key)
        if entry is not None and entry[0] is graph and entry[1].horizon >= t:
            _CACHE[key] = _CACHE.pop(key)
            return entry[1]
    old = entry[1].horizon if entry is not None and entry[0] is graph else 0.0
    horizon = max(float(t), 2.0 * old, 1.0)
    built = build(graph, horizon, seed_splines, network(graph))
    with _LOCK:
        _CACHE[key] = (graph, built)
        _trim()
    return built
