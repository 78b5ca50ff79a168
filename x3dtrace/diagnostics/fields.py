"""The value of any field at time t (``probe --field DEF.field``), after the event
cascade, and the events of one timestamp."""

from __future__ import annotations

import dataclasses

from x3dtrace.animation import events as _events
from x3dtrace.animation.values import evaluate
from x3dtrace.diagnostics.numbers import format_value, jsonable, num, value_json
from x3dtrace.model.errors import FileLoc, X3DError
from x3dtrace.model.nodes import Access, Node, SceneGraph


@dataclasses.dataclass(frozen=True)
class FieldProbe:
    """The value of ``node.field`` at ``time``.

    field : the stored field's name (``set_x``/``x_changed`` resolve to ``x``)
    changed : an event set it at this timestamp (else: the value as loaded)
    event : the field is an event (outputOnly/inputOnly), read from the
    cascade's record; value None then means no event at this timestamp.
    """

    scene: str
    def_name: str
    node_type: str
    field: str
    field_type: str
    access: str
    time: float
    value: object
    changed: bool
    event: bool

    def as_dict(self) -> dict:
        return jsonable({"scene": self.scene, "node": self.def_name, "node_type": self.node_type,
                         "field": self.field, "field_type": self.field_type,
                         "access": self.access, "time": self.time,
                         "value": value_json(self.value), "changed": self.changed,
                         "event": self.event})

    def text(self) -> str:
        name = f"{self.def_name}.{self.field}"
        if self.event and self.value is None:
            return f"{name}: no event at t = {num(self.time)} s ({self.access} {self.field_type})\n"
        return f"{name} = {format_value(self.value)}\n"


def probe_field(scene, spec: str, time: float = 0.0, seed_splines: bool = False) -> FieldProbe:
    """``DEF.field`` of ``scene`` after the event cascade at ``time`` seconds.

    Accepts a stored field (``esfera.translation``), its event names
    (``esfera.set_translation``, ``esfera.translation_changed``) and pure
    events (``move.value_changed``, ``relogio.fraction_changed``).  Raises
    :class:`X3DError` naming the available DEF names or fields.
    """
    graph = scene.graph
    node, field = resolve_field(graph, spec)
    fspec = node.type.field(field)
    common = dict(scene=str(graph.path), def_name=node.def_name, node_type=node.type_name,
                  field=field, field_type=fspec.type.name, access=fspec.access.value,
                  time=float(time))
    if fspec.access.readable_at_load:
        values = evaluate(graph, time, seed_splines)
        return FieldProbe(value=values.get(node, field), changed=values.is_changed(node, field),
                          event=False, **common)
    log = event_log(graph, time, seed_splines)
    key = (node.serial, field)
    return FieldProbe(value=log.get(key), changed=key in log, event=True, **common)


def resolve_field(graph: SceneGraph, spec: str) -> tuple[Node, str]:
    """(node, field name) of ``DEF.field``; event aliases of inputOutput fields resolve."""
    def_name, dot, field = spec.rpartition(".")
    where = FileLoc(graph.path)
    if not dot or not def_name or not field:
        raise X3DError(f"{spec!r} is not DEF.field (e.g. esfera.translation)", where)
    node = graph.defs.get(def_name)
    if node is None:
        raise X3DError(f"no node has DEF name {def_name!r}; DEF names: "
                       f"{_listing(sorted(graph.defs))}", where)
    if node.type.field(field) is None:
        base = field[4:] if field.startswith("set_") else (
            field[:-8] if field.endswith("_changed") else None)
        spec_base = node.type.field(base) if base else None
        if spec_base is None or spec_base.access is not Access.INOUT:
            raise X3DError(f"no such field; {node.type_name} fields: "
                           f"{_listing(sorted(node.type.fields))}", node.loc, node.label(), field)
        field = base
    return node, field


def _listing(names, limit: int = 40) -> str:
    names = list(names)
    if not names:
        return "none"
    shown = ", ".join(names[:limit])
    return shown + (f", … ({len(names) - limit} more)" if len(names) > limit else "")


def event_log(graph: SceneGraph, t: float, seed_splines: bool = False) -> dict:
    """``{(serial, field): value}`` of every event sent or received at timestamp ``t``
    (the event cascade's own record, outputs such as ``value_changed`` included)."""
    log: dict = {}
    _events.cascade(graph, t, seed_splines, log)
    return log
