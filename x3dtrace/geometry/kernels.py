"""Compiled kernels of the geometry stage (:mod:`x3dtrace.kernel`): connected components."""

from __future__ import annotations

import numpy as np

from x3dtrace.kernel import kernel


@kernel("i8 i8[:] i8[:] -> i8[:]")
def _union_find(n, i, j):  # pragma: no cover (compiled)
    """Union-find over the links, each root the smallest index of its tree: a parent
    is never larger than its child (hooks go larger → smaller, path halving only
    shortcuts to ancestors), so one pass in index order resolves every label."""
    parent = np.arange(n)
    for k in range(i.shape[0]):
        a = i[k]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        b = j[k]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a < b:
            parent[b] = a
        elif b < a:
            parent[a] = b
    for c in range(n):
        parent[c] = parent[parent[c]]
    return parent
