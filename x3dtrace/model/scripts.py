"""Script nodes as data: the node type of one Script (its declared fields and its
source) and the limits a script runs under.  The loader makes them
(:mod:`x3dtrace.loader.script_decl`); the runtime runs them (:mod:`x3dtrace.animation.script`)."""

from __future__ import annotations

import dataclasses

from x3dtrace.model.nodes import Node, NodeType

#: Longest one call into a script may run (initialize, an event function).
TIME_LIMIT_S = 2.0


#: Memory one script's JavaScript context may hold.
MEMORY_LIMIT_BYTES = 256 << 20


#: Blank lines put before a script's code: QuickJS names every evaluated text
#: "<input>", so a line number above this one is the script's, not the prelude's.
CODE_OFFSET = 1000


@dataclasses.dataclass(frozen=True)
class Source:
    """A script's code and where its line 1 lies (for messages)."""

    code: str
    path: str
    first_line: int


@dataclasses.dataclass(frozen=True)
class ScriptType(NodeType):
    """The node type of one Script: standard fields, declared fields and the source."""

    source: Source | None = None
    declared: tuple[str, ...] = ()


def is_script(node: Node) -> bool:
    return isinstance(node.type, ScriptType)
