"""The state of a scene at time t: field values after the event cascade.

``evaluate(graph, t)`` returns :class:`FieldValues`, an overlay on the loaded
scene that holds only the fields events changed.  The scene graph itself is
never written, so any frame can be computed alone, in any order or process.
"""

from __future__ import annotations

from x3dtrace.animation.events import cascade, has_events
from x3dtrace.model.nodes import Node, SceneGraph


class FieldValues:
    """Field values at one instant: the loaded value unless an event changed it.

    ``changed`` maps ``(node.serial, field_name)`` to the new typed value.
    """

    __slots__ = ("_changed", "time")

    def __init__(self, changed: dict | None = None, time: float = 0.0):
        self._changed = dict(changed or {})
        self.time = float(time)

    def get(self, node: Node, field: str):
        return self._changed.get((node.serial, field), node.values[field])

    def is_changed(self, node: Node, field: str) -> bool:
        return (node.serial, field) in self._changed

    def changed_items(self):
        return self._changed.items()


def evaluate(graph: SceneGraph, time: float, seed_splines: bool = False) -> FieldValues:
    """Field values of ``graph`` at ``time`` seconds after load.

    seed_splines : evaluate spline interpolators in the course seed's simplified
        form (no F± key-spacing factors) instead of the standard's.
    """
    if not has_events(graph):
        return FieldValues({}, time)
    return FieldValues(cascade(graph, time, seed_splines), time)
