"""Integral flows with lower and upper bounds, for feasibility checks and assignment repair.

Feasibility of eq. (1)'s bounds over a sparse edge set is a circulation problem; scipy's
`maximum_flow` solves it exactly after the classic lower-bound reduction. scipy.sparse is
imported on first use (half a second), since most networks never need a flow.
"""

from __future__ import annotations

import numpy as np

from swarmot.allocation.problem import BoolArray, FloatArray

_INF = 1 << 28


def feasible_flow(
    rows: FloatArray, cols: FloatArray, edges: BoolArray
) -> BoolArray | None:
    """A 0/1 matrix meeting every row and column bound over `edges`, or None if none exists."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_flow

    n, m = edges.shape
    source, sink = n + m, n + m + 1
    super_source, super_sink = n + m + 2, n + m + 3
    size = n + m + 4
    lo_r, hi_r = rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64)
    lo_c, hi_c = cols[:, 0].astype(np.int64), cols[:, 1].astype(np.int64)

    tails, heads, caps = [], [], []

    def arc(u: np.ndarray | int, v: np.ndarray | int, cap: np.ndarray | int) -> None:
        u, v, cap = np.broadcast_arrays(np.asarray(u), np.asarray(v), np.asarray(cap))
        tails.append(u.ravel())
        heads.append(v.ravel())
        caps.append(cap.ravel())

    ii, jj = np.nonzero(edges)
    arc(ii, n + jj, 1)
    arc(source, np.arange(n), hi_r - lo_r)
    arc(n + np.arange(m), sink, hi_c - lo_c)
    arc(sink, source, _INF)
    # Lower bounds become demands: node v gains lo from the super source, u loses it to the sink.
    excess = np.zeros(size, dtype=np.int64)
    excess[np.arange(n)] += lo_r
    excess[source] -= lo_r.sum()
    excess[sink] += lo_c.sum()
    excess[n + np.arange(m)] -= lo_c
    pos, neg = np.flatnonzero(excess > 0), np.flatnonzero(excess < 0)
    arc(super_source, pos, excess[pos])
    arc(neg, super_sink, -excess[neg])

    t, h, c = np.concatenate(tails), np.concatenate(heads), np.concatenate(caps)
    keep = c > 0
    graph = csr_matrix((c[keep].astype(np.int32), (t[keep], h[keep])), shape=(size, size))
    graph.sum_duplicates()
    result = maximum_flow(graph, super_source, super_sink)
    if result.flow_value < excess[pos].sum():
        return None
    flow = result.flow.tocsr()
    matrix = np.zeros((n, m), dtype=bool)
    sub = flow[:n, n : n + m].toarray()
    matrix[sub > 0] = True
    return matrix
