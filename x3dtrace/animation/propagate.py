"""The event engine of one timestamp: events flow along the ROUTEs (X3D-NOTES section 5).

:func:`propagate` takes the events that start a timestamp (sensor outputs), sends
them along the ROUTEs through interpolators, event utilities and Scripts, and
writes what they change into an overlay ``{(serial, field): value}``; loops are
broken by allowing at most one event per field per timestamp.  Which events start
the timestamp is the caller's: :mod:`x3dtrace.animation.events` (a frame) and
:mod:`x3dtrace.animation.history` (the event times before it).  Nothing is written
into the scene graph.
"""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np

from x3dtrace.animation import interpolate as ip
from x3dtrace.model.errors import warn
from x3dtrace.model.nodes import Access, Node, SceneGraph
from x3dtrace.model.scripts import is_script

LINEAR = {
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
SPLINES = {
    "SplinePositionInterpolator": ip.spline_position_interpolator,
    "SplinePositionInterpolator2D": ip.spline_position2d_interpolator,
    "SplineScalarInterpolator": ip.spline_scalar_interpolator,
}


class Network:
    """What every cascade of one graph reads: its nodes (one traversal), its Scripts and
    its ROUTEs indexed by source ``(serial, field)``.  Built once per graph."""

    __slots__ = ("graph", "nodes", "routes", "scripts")

    def __init__(self, graph: SceneGraph):
        self.graph = graph
        self.nodes = tuple(graph.walk())
        self.scripts = tuple(n for n in self.nodes if is_script(n))
        routes = defaultdict(list)
        for route in graph.routes:
            routes[(route.from_node.serial, route.from_field)].append(route)
        self.routes = {k: tuple(v) for k, v in routes.items()}


def creates_cycle(target: Node, value, overlay: dict) -> bool:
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


def frozen(value, like):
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


def receive(node: Node, field: str, value, overlay: dict, t: float, seed_splines: bool):
    """Deliver an event; return the output events it causes as (field, value)."""
    name = node.type_name
    get = lambda f: overlay.get((node.serial, f), node.values[f])
    if field == "set_fraction":
        fraction = float(value)
        if name in LINEAR:
            out = LINEAR[name][0](get("key"), get("keyValue"), fraction)
        elif name in SPLINES:
            out = SPLINES[name](get("key"), get("keyValue"), fraction,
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
    if spec.type.is_node and creates_cycle(node, value, overlay):
        warn(f"an event would make {node.label()} its own descendant (through {field}); "
             "ignored", node.loc, node.label(), field)
        return []
    if spec.access is Access.IN and field.startswith("set_"):
        base = node.type.field(field[4:])
        if base is not None and base.type is spec.type:
            overlay[(node.serial, base.name)] = frozen(value, node.values.get(base.name))
        return []
    if spec.access is Access.INOUT:
        value = frozen(value, node.values.get(field))
        overlay[(node.serial, field)] = value
        return [(field, value)]
    return []


def propagate(net: Network, t: float, batches, seed_splines: bool = False,
              log: dict | None = None, capture=None, overlay: dict | None = None) -> dict:
    """The overlay ``{(serial, field): value}`` after the events of timestamp ``t``.

    batches : a sequence of event lists, each ``[(node, output_field, value), ...]``,
        sent one after the other, each with its own one-event-per-field budget; the
        string ``"load"`` in place of a list runs every Script's ``initialize()``
        (the load-time events, the same at every timestamp); ``"init"`` runs it
        without sending its events (a Script's state at a later event time).
    capture : ``capture(node, field, value) -> bool`` is asked about every event that
        arrives at an input; True means it is taken (not delivered to the node).
    log : if given, receives every event sent or received at ``t`` as
        ``{(serial, field): value}``, outputs such as ``value_changed`` included.
    """
    overlay = {} if overlay is None else overlay
    runtime = None
    if net.scripts:                                # the runtime: for Scripts only
        from x3dtrace.animation import script

        runtime = script.Runtime(net.graph, list(net.nodes), t, overlay)
    queue = deque()

    def deliver(node, field, value):
        if capture is not None and capture(node, field, value):
            return
        for out_field, out_value in receive(node, field, value, overlay, t, seed_splines):
            queue.append((node, out_field, out_value))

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
            deliver(node, field, value)

    def drain(sent):
        pending = {}
        while queue:
            node, field, value = queue.popleft()
            if log is not None:
                log[(node.serial, field)] = value
            for route in net.routes.get((node.serial, field), ()):
                target = route.to_node
                key = (target.serial, route.to_field)
                if key in sent:
                    continue            # one event per field per timestamp breaks loops
                sent.add(key)
                if log is not None:
                    log[key] = value
                if is_script(target):
                    if capture is not None and capture(target, route.to_field, value):
                        continue
                    pending[target.serial] = target
                    run(runtime.receive(target, route.to_field, value), sent)
                    continue
                deliver(target, route.to_field, value)
            if not queue and pending:
                for target in pending.values():
                    run(runtime.events_processed(target), sent)
                pending = {}

    for batch in batches:
        sent: set = set()
        if batch == "init":                # initialize() run, its events not sent
            for node in net.scripts:
                runtime.start(node)
            continue
        if isinstance(batch, str):
            for node in net.scripts:
                run(runtime.start(node), sent)
        else:
            queue.extend(batch)
        drain(sent)
    return overlay
