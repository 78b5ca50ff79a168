"""The event cascade at one timestamp (X3D-NOTES section 5).

At time t every TimeSensor reports what it last emitted at or before t, the
sensors that need no user report their readings (ProximitySensor,
VisibilitySensor from the bound camera, LoadSensor at load:
:mod:`x3dtrace.animation.sensors`), and those events flow along the ROUTEs
(:mod:`x3dtrace.animation.propagate`): interpolators turn fractions into values,
inputOutput fields take the value and pass it on as ``x_changed``.  Loops are
broken by allowing at most one event per field per timestamp.  Nothing is
written into the scene graph; the result is a ``{(serial, field): value}``
overlay.

Events into a TimeSensor's time fields (startTime, stopTime, enabled, …) were
followed once, when the scene's event history was derived
(:mod:`x3dtrace.animation.history`, from 0 to t): a TimeSensor is evaluated in
closed form from its runs, so a frame still depends on t alone.  Nodes whose
output depends on the order of past events (BooleanToggle, Scripts' variables)
see only the events of this timestamp; docs/limits.md lists these limits.
"""

from __future__ import annotations

from x3dtrace.animation import history as hs
from x3dtrace.animation import interpolate as ip
from x3dtrace.animation import sensors as sn
from x3dtrace.animation.propagate import LINEAR as _LINEAR
from x3dtrace.animation.propagate import SPLINES as _SPLINES
from x3dtrace.animation.propagate import propagate
from x3dtrace.animation.timesensor import check_timesensor
from x3dtrace.model.errors import GeometryError, X3DError, warn
from x3dtrace.model.nodes import SceneGraph
from x3dtrace.model.scripts import is_script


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
    for route, (node, field) in hs.unfollowed_routes(graph):
        # The history follows discrete events only (isActive, cycleTime, enterTime…);
        # a chain from a continuous output would need every frame's events.
        warn(f"events into TimeSensor fields are not followed: "
             f"{route.to_node.label()}.{route.to_field} keeps its value from the file (its "
             f"events come from {node.label()}.{field}, a continuous output)",
             route.loc, "ROUTE", "toField")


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


def has_events(graph: SceneGraph) -> bool:
    """Can anything change after loading (a ROUTE, or a Script that may write)?"""
    return bool(graph.routes) or any(is_script(n) for n in graph.walk())


def cascade(graph: SceneGraph, t: float, seed_splines: bool = False,
            log: dict | None = None) -> dict:
    """``{(serial, field): value}`` after all events of timestamp ``t``.

    The cascade starts with the Scripts' ``initialize()`` events (load-time
    events, the same at every frame), then the sensors' events: TimeSensors from
    the event history (:func:`x3dtrace.animation.history.history`), LoadSensors,
    ProximitySensors and VisibilitySensors; Scripts that received events run
    ``eventsProcessed()`` when the queue is empty.  Events into TimeSensor time
    fields were followed by the history and are not delivered again; the fields'
    values at ``t`` are in the overlay.

    log : if given, receives every event sent or received at ``t`` as
        ``{(serial, field): value}``, outputs such as ``value_changed`` included
        (``probe --field`` reads it).
    """
    net = hs.network(graph)
    hist = hs.history(graph, t, seed_splines)
    batch = list(hist.load)
    for node in net.nodes:
        if "timesensor" in node.type.roles:
            batch += hs.timesensor_events(node, hist.timesensor(node, t))
    routed = {(r.from_node.serial, r.from_field) for r in graph.routes}
    posed = [n for n in net.nodes if n.type_name == "ProximitySensor" and any(
        (n.serial, f) in routed for f in ("position_changed", "orientation_changed",
                                          "centerOfRotation_changed"))]
    untracked = [n for n in net.nodes if n.type_name in sn.REGION_SENSORS
                 and n.serial not in hist.tracked
                 and any((n.serial, f) in routed for f in n.type.fields)]
    readings = {}
    if posed or untracked:
        # The camera at t: the scene's values without the camera's own sensors' poses.
        first = list(batch)
        for node in net.nodes:
            if node.serial in hist.tracked:
                first += hs.region_events(node, hist.reading(node, t), False)
        camera_values = hs.OverlayValues(propagate(net, t, ["load", first], seed_splines,
                                             capture=_time_input), t)
        readings = sn.sense(graph, camera_values)
    for node in net.nodes:
        if node.type_name not in sn.REGION_SENSORS:
            continue
        if node.serial in hist.tracked:
            reading = hist.reading(node, t)
            now = readings.get(node.serial)
            if reading is not None and now is not None and reading[0] and now[1]:
                reading = reading[:3] + now[2:]          # the pose at t while inside
            batch += hs.region_events(node, reading, True)
        elif node.serial in readings and readings[node.serial][1]:
            _, _, position, orientation = readings[node.serial]
            batch += hs.region_events(node, (True, None, None, position, orientation), True)
    overlay = propagate(net, t, ["load", batch], seed_splines, log, capture=_time_input)
    for node in net.nodes:
        if "timesensor" in node.type.roles:
            for field, value in hist.fields_at(node, t).items():
                overlay[(node.serial, field)] = value
    return overlay


def _time_input(node, field, value) -> bool:
    """Events into TimeSensor time fields were followed by the history: taken here."""
    return hs.time_field(node, field) is not None
