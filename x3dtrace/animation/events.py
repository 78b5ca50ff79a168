"""The event cascade at one timestamp (X3D-NOTES section 5).

At time t every TimeSensor reports what it last emitted at or before t
(:mod:`x3dtrace.animation.timesensor`, closed form), and those events flow along the
ROUTEs: interpolators turn fractions into values (:mod:`x3dtrace.animation.interpolate`),
inputOutput fields take the value and pass it on as ``x_changed``.  Loops are
broken by allowing at most one event per field per timestamp.  Nothing is
written into the scene graph; the result is a ``{(serial, field): value}``
overlay.

Because sensors are evaluated in closed form, a frame depends on t alone.
Nodes whose output depends on the order of past events (BooleanToggle)
see only the events of this timestamp, and events into a TimeSensor are not
followed (it is evaluated from its file values; :func:`check` warns at load);
docs/limits.md lists these limits.
"""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np

from x3dtrace.animation import interpolate as ip
from x3dtrace.animation import script
from x3dtrace.animation.timesensor import check_timesensor, timesensor_state
from x3dtrace.model.errors import GeometryError, X3DError, warn
from x3dtrace.model.nodes import Access, Node, SceneGraph
from x3dtrace.model.scripts import is_script

_LINEAR = {
    "ScalarInterpolator": (ip.scalar_interpolator, 1),
    "PositionInterpolator": (ip.position_interpolator, 1),
    "PositionInterpolator2D": (ip.position2d_interpolator, 1),
    "ColorInterpolator": (ip.color_interpolator, 1),
    "OrientationInterpolator": (ip.orientation_interpolator, 1),
    "CoordinateInterpolator": (ip.coordinate_interpolator, None),
    "CoordinateInterpolator2D": (ip.coordinate2d_interpolator, None),
    "NormalInterpolator": (ip.normal_interpolator, None),
    "BooleanSequencer": (ip.boolean_sequencer, 1),
    "IntegerSequencer": (ip.integer_sequencer, 1),
    "SquadOrientationInterpolator": (ip.squad_orientation_interpolator, 1),
}
_SPLINES = {
    "SplinePositionInterpolator": ip.spline_position_interpolator,
    "SplinePositionInterpolator2D": ip.spline_position2d_interpolator,
    "SplineScalarInterpolator": ip.spline_scalar_interpolator,
}


def check(graph: SceneGraph) -> None:
    """Load-time checks of animation data: TimeSensor intervals, interpolator keys.

    Raises :class:`X3DError` (file:line, node, field); warns for surplus values.
    """
    for node in graph.walk():
        name = node.type_name
        try:
            if "timesensor" in node.type.roles:
                check_timesensor(node["cycleInterval"])
            elif name in _LINEAR or name in _SPLINES:
                per_key = _LINEAR[name][1] if name in _LINEAR else 1
                for message in ip.check_keys(node["key"], node["keyValue"], per_key):
                    warn(message, node.loc, node.label(), "keyValue")
            elif name == "EaseInEaseOut":
                for message in ip.check_keys(node["key"], node["easeInEaseOut"], 1):
                    warn(message, node.loc, node.label(), "easeInEaseOut")
        except GeometryError as exc:
            raise X3DError(exc.reason, node.loc, node.label(), exc.field) from None
    _check_skinning(graph)
    for route in graph.routes:
        if "timesensor" in route.to_node.type.roles:
            # Sensors are evaluated in closed form from their file values (a frame
            # depends on t alone), so an event into one would change nothing: say so.
            warn(f"events into TimeSensor fields are not followed: "
                 f"{route.to_node.label()}.{route.to_field} keeps its value from the file",
                 route.loc, "ROUTE", "toField")


def _creates_cycle(target: Node, value, overlay: dict) -> bool:
    """Would giving ``target`` the node(s) ``value`` make it reachable from them (a
    scene graph with a cycle, which X3D forbids and traversal cannot end)?"""
    stack = [n for n in (value if isinstance(value, tuple) else (value,)) if n is not None]
    seen = set()
    while stack:
        node = stack.pop()
        if node is target:
            return True
        if id(node) in seen:
            continue
        seen.add(id(node))
        for spec in node.type.fields.values():
            if spec.type.is_node and spec.access is not Access.IN:
                child = overlay.get((node.serial, spec.name), node.values.get(spec.name))
                stack.extend(c for c in (child if isinstance(child, tuple) else (child,))
                             if c is not None)
    return False


def _check_skinning(graph: SceneGraph) -> None:
    """Warn when an H-Anim humanoid with a skin has animated joints: the skin is drawn
    in its bind pose (skinCoordIndex/skinCoordWeight skinning is not applied)."""
    targets = {id(route.to_node) for route in graph.routes}
    for node in graph.walk():
        if node.type_name != "HAnimHumanoid" or not node["skin"]:
            continue
        stack, seen = list(node["skeleton"]), set()
        while stack:
            joint = stack.pop()
            if id(joint) in seen:
                continue
            seen.add(id(joint))
            if joint.type_name == "HAnimJoint" and id(joint) in targets:
                warn("its skin is drawn in the bind pose: H-Anim skinning is not applied, "
                     f"so the skin does not follow animated joints ({joint.label()})",
                     node.loc, node.label(), "skin")
                break
            stack.extend(joint.children_nodes())


def _frozen(value, like):
    """Make an event value immutable in the representation fields.py uses."""
    if isinstance(like, (bool, np.bool_)) or isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(like, float):
        return float(np.asarray(value).reshape(-1)[0])
    if isinstance(like, int):
        return int(np.asarray(value).reshape(-1)[0])
    if isinstance(value, np.ndarray):
        array = np.array(value, dtype=np.float64 if value.dtype.kind == "f" else value.dtype)
        if isinstance(like, np.ndarray) and like.ndim == 2:
            array = array.reshape(-1, like.shape[1])
        array.flags.writeable = False
        return array
    return value


def _sensor_events(node: Node, t: float):
    get = node.values.__getitem__
    state = timesensor_state(t, cycle_interval=get("cycleInterval"), loop=get("loop"),
                             start_time=get("startTime"), stop_time=get("stopTime"),
                             pause_time=get("pauseTime"), resume_time=get("resumeTime"),
                             enabled=get("enabled"))
    if not state.emitted:
        return []
    events = [("fraction_changed", state.fraction), ("isActive", state.is_active),
              ("isPaused", state.is_paused), ("elapsedTime", state.elapsed_time)]
    if state.time is not None:
        events.append(("time", state.time))
    if state.cycle_time is not None:
        events.append(("cycleTime", state.cycle_time))
    return events


def _receive(node: Node, field: str, value, overlay: dict, t: float, seed_splines: bool):
    """Deliver an event; return the output events it causes as (field, value)."""
    name = node.type_name
    get = lambda f: overlay.get((node.serial, f), node.values[f])  # noqa: E731
    if field == "set_fraction":
        fraction = float(value)
        if name in _LINEAR:
            out = _LINEAR[name][0](get("key"), get("keyValue"), fraction)
        elif name in _SPLINES:
            out = _SPLINES[name](get("key"), get("keyValue"), fraction,
                                 key_velocity=get("keyVelocity"),
                                 normalize_velocity=get("normalizeVelocity"),
                                 closed=get("closed"), simplified=seed_splines)
        elif name == "EaseInEaseOut":
            out = ip.ease_in_ease_out(get("key"), get("easeInEaseOut"), fraction)
            return [] if out is None else [("modifiedFraction_changed", out)]
        else:
            return []
        return [] if out is None else [("value_changed", out)]
    if name == "BooleanFilter" and field == "set_boolean":
        return [("inputTrue" if value else "inputFalse", True), ("inputNegate", not value)]
    if name == "TimeTrigger" and field == "set_boolean":
        return [("triggerTime", t)]
    if name == "BooleanTrigger" and field == "set_triggerTime":
        return [("triggerTrue", True)]
    if name == "IntegerTrigger" and field == "set_boolean":
        return [("triggerValue", int(get("integerKey")))]
    if name == "BooleanToggle" and field == "set_boolean":
        if value:
            toggled = not get("toggle")
            overlay[(node.serial, "toggle")] = toggled
            return [("toggle", toggled)]
        return []
    spec = node.type.field(field)
    if spec is None:
        return []
    if spec.type.is_node and _creates_cycle(node, value, overlay):
        warn(f"an event would make {node.label()} its own descendant (through {field}); "
             "ignored", node.loc, node.label(), field)
        return []
    if spec.access is Access.IN and field.startswith("set_"):
        base = node.type.field(field[4:])
        if base is not None and base.type is spec.type:
            overlay[(node.serial, base.name)] = _frozen(value, node.values.get(base.name))
        return []
    if spec.access is Access.INOUT:
        value = _frozen(value, node.values.get(field))
        overlay[(node.serial, field)] = value
        return [(field, value)]
    return []


def has_events(graph: SceneGraph) -> bool:
    """Can anything change after loading (a ROUTE, or a Script that may write)?"""
    return bool(graph.routes) or any(is_script(n) for n in graph.walk())


def cascade(graph: SceneGraph, t: float, seed_splines: bool = False,
            log: dict | None = None) -> dict:
    """``{(serial, field): value}`` after all events of timestamp ``t``.

    The cascade starts with the Scripts' ``initialize()`` events (load-time
    events, the same at every frame), then the TimeSensors' events; Scripts
    that received events run ``eventsProcessed()`` when the queue is empty.

    log : if given, receives every event sent or received at ``t`` as
        ``{(serial, field): value}``, outputs such as ``value_changed`` included
        (``probe --field`` reads it).
    """
    routes = defaultdict(list)
    for route in graph.routes:
        routes[(route.from_node.serial, route.from_field)].append(route)
    overlay: dict = {}
    nodes = list(graph.walk())                 # one traversal serves the whole cascade
    scripts = [n for n in nodes if is_script(n)]
    runtime = script.Runtime(graph, nodes, t, overlay) if scripts else None
    queue = deque()

    def run(events, sent):
        # Script output: events out of the script, or (directOutput) into a node.
        for node, field, value, direct in events:
            if not direct:
                queue.append((node, field, value))
                continue
            key = (node.serial, field)
            if key in sent:
                continue
            sent.add(key)
            if log is not None:
                log[key] = value
            for out_field, out_value in _receive(node, field, value, overlay, t, seed_splines):
                queue.append((node, out_field, out_value))

    def drain(sent):
        pending = {}
        while queue:
            node, field, value = queue.popleft()
            if log is not None:
                log[(node.serial, field)] = value
            for route in routes.get((node.serial, field), ()):
                target = route.to_node
                key = (target.serial, route.to_field)
                if key in sent:
                    continue            # one event per field per timestamp breaks loops
                sent.add(key)
                if log is not None:
                    log[key] = value
                if is_script(target):
                    pending[target.serial] = target
                    run(runtime.receive(target, route.to_field, value), sent)
                    continue
                for out_field, out_value in _receive(target, route.to_field, value, overlay, t,
                                                     seed_splines):
                    queue.append((target, out_field, out_value))
            if not queue and pending:
                for target in pending.values():
                    run(runtime.events_processed(target), sent)
                pending = {}

    # Load-time events: initialize() of every Script, each with its own field budget.
    load_sent: set = set()
    for node in scripts:
        run(runtime.start(node), load_sent)
    drain(load_sent)
    for node in nodes:
        if "timesensor" in node.type.roles:
            for field, value in _sensor_events(node, t):
                queue.append((node, field, value))
    drain(set())
    return overlay
