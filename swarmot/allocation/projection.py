"""Exact Euclidean projection onto a node's feasible set: 0 <= p <= 1, lo <= sum(p) <= hi.

This is the whole of one node's ADMM step with linear utilities (paper eq. 5-6 in closed
form). Edge flows are capped at 1 because a drone visits a waypoint at most once; with the
paper's one-to-one bounds the cap is implied anyway. The projection is clip(v - tau, 0, 1)
for the shift tau that meets the violated bound; tau is found exactly, never by an inner
iterative solver:

- target sum <= 1 (every one-to-one node, the everyday case): the cap cannot bind, because
  at tau = max(v) - 1 the largest entry alone already gives 1 >= target. So the answer is
  the classic simplex projection max(v - tau, 0): one sort of the row, one running sum.
- larger targets (general bounds): walk the sorted breakpoints of the piecewise-linear sum.

Rows whose clipped sum already meets the bounds skip the sort altogether.

One batched function serves both forms of the algorithm: the vectorised solver passes all rows
at once, a single drone (or waypoint) passes its own row as a (1, L) array. Every operation
is row-wise (sorts along a row, running sums, which numpy computes sequentially), so both
forms give bit-identical numbers.
"""

from __future__ import annotations

import numpy as np

from swarmot.allocation.problem import BoolArray, FloatArray


def project_capped_simplex(
    values: FloatArray, mask: BoolArray, lower: FloatArray, upper: FloatArray,
    totals: FloatArray | None = None,
) -> FloatArray:
    """Project each row of `values` onto {p : 0 <= p <= 1, p = 0 off `mask`, lo <= sum p <= hi}.

    `values`, `mask`: (k, L); `lower`, `upper`: (k,). `totals`, if given, are the rows'
    clipped sums computed by the caller (see `segment_sums`), so both forms of a solver can
    share one summation order.
    """
    clipped = np.where(mask, np.clip(values, 0.0, 1.0), 0.0)
    total = row_sums(clipped) if totals is None else totals
    over = total > upper
    under = total < lower
    todo = np.flatnonzero(over | under)
    if todo.size == 0:
        return clipped
    target = np.where(over[todo], upper[todo], lower[todo])
    small = target <= 1.0
    if todo.size == len(values) and small.all():
        # Every row is a simplex projection (one-to-one bounds, most rounds): no row picking.
        tau = _simplex_shift(values, mask, target)
        return np.where(mask, np.clip(values - tau[:, None], 0.0, 1.0), 0.0)
    result = clipped.copy()
    for rows, shift in ((todo[small], _simplex_shift), (todo[~small], _shift)):
        if rows.size:
            tau = shift(values[rows], mask[rows], target[small] if shift is _simplex_shift
                        else target[~small])
            result[rows] = np.where(mask[rows], np.clip(values[rows] - tau[:, None], 0.0, 1.0), 0.0)
    return result


def row_sums(values: FloatArray) -> FloatArray:
    """Left-to-right sums of each row: the same bits for a row alone or inside a batch.

    A running sum (`cumsum`, an accumulate) is sequential by definition, unlike `sum`, whose
    pairwise order depends on the array's layout. Accumulating down the columns of the
    transpose does the same additions in the same order, vectorised across rows.
    """
    if values.shape[1] == 0:
        return np.zeros(values.shape[0])
    sums: FloatArray = np.cumsum(np.ascontiguousarray(values.T), axis=0)[-1]
    return sums


def segment_sums(values: FloatArray, starts: np.ndarray) -> FloatArray:
    """Sums of consecutive segments of a flat array (`np.add.reduceat`).

    Each segment is reduced on its own, by the same code whether it is one of many or alone,
    so a waypoint summing its own edges gets the bits the vectorised solver gets.
    """
    if values.size == 0:
        return np.zeros(len(starts))
    return np.add.reduceat(values, starts)


def simplex_shifts(*batches: tuple[FloatArray, BoolArray, FloatArray]) -> list[FloatArray]:
    """`_simplex_shift` for several (values, mask, target <= 1) batches of any widths, in one
    call: the rows are padded with masked-off entries, which never count, so every row gets
    the bits it would get alone."""
    width = max(values.shape[1] for values, _, _ in batches)
    if width == 0:
        return [np.zeros(len(values)) for values, _, _ in batches]

    total = sum(len(values) for values, _, _ in batches)
    values = np.zeros((total, width))
    mask = np.zeros((total, width), dtype=bool)
    at = 0
    for v, m, _ in batches:
        values[at: at + len(v), : v.shape[1]] = v
        mask[at: at + len(v), : v.shape[1]] = m
        at += len(v)
    tau = _simplex_shift(values, mask, np.concatenate([t for _, _, t in batches]))
    out, at = [], 0
    for v, _, _ in batches:
        out.append(tau[at: at + len(v)])
        at += len(v)
    return out


def _simplex_shift(values: FloatArray, mask: BoolArray, target: FloatArray) -> FloatArray:
    """tau per row with sum(max(v - tau, 0)) = target <= 1 over the masked entries.

    Sorted descending, u_1 >= u_2 >= ...; the k-th entry is positive after the shift exactly
    while u_k > (u_1 + ... + u_k - target) / k, a condition that holds for a prefix of k.
    Since tau >= max(v) - 1, only entries above that can be in the prefix: the rows are cut
    to the widest such count before sorting (usually a handful of a row's entries). The
    prefix and its running sum are the same whatever the cut, so a row alone and a row in a
    batch still give the same bits. Entries off the mask are filled below max(v) - 1, so
    they never count.
    """
    top = np.max(np.where(mask, values, -np.inf), axis=1)
    top = np.where(np.isfinite(top), top, 0.0)
    filled = np.where(mask, values, (top - 2.0)[:, None])
    width = int(np.max(np.sum(filled > (top - 1.0)[:, None], axis=1), initial=1))
    if width < filled.shape[1]:
        # The `width` largest per row (their order is set by the sort below).
        filled = -np.partition(-filled, width - 1, axis=1)[:, :width]
    ordered = -np.sort(-filled, axis=1)
    running = np.cumsum(ordered.T, axis=0).T
    ranks = np.arange(1, ordered.shape[1] + 1)
    count = np.sum(ordered * ranks > running - target[:, None], axis=1)
    count = np.maximum(count, 1)
    shift: FloatArray = (running[np.arange(len(count)), count - 1] - target) / count
    return shift


def _shift(values: FloatArray, mask: BoolArray, target: FloatArray) -> FloatArray:
    """tau per row with sum(clip(v - tau, 0, 1)) = target, over the masked entries.

    f(tau) = sum clip(v - tau, 0, 1) grows as tau falls, with slope changing by +1 at each v and
    by -1 at each v - 1. Walk the breakpoints from the top, accumulate f, and interpolate on the
    segment where f reaches the target.
    """
    k, width = values.shape
    masked_min = np.min(np.where(mask, values, np.inf), axis=1, initial=np.inf)
    masked_min = np.where(np.isfinite(masked_min), masked_min, 0.0)
    # Entries off the mask sit far enough below every in-mask breakpoint never to be reached.
    v = np.where(mask, values, (masked_min - 3.0)[:, None])
    points = np.concatenate([v, v - 1.0], axis=1)
    slopes = np.concatenate([np.ones((k, width)), -np.ones((k, width))], axis=1)
    order = np.argsort(-points, axis=1, kind="stable")
    points = np.take_along_axis(points, order, axis=1)
    slope_after = np.cumsum(np.take_along_axis(slopes, order, axis=1), axis=1)
    gains = slope_after[:, :-1] * (points[:, :-1] - points[:, 1:])
    f_at = np.concatenate([np.zeros((k, 1)), np.cumsum(gains, axis=1)], axis=1)
    # Targets are whole numbers; the slack absorbs rounding in the running sum.
    reached = f_at >= target[:, None] - 1e-9
    first = np.argmax(reached, axis=1)
    rows = np.arange(k)
    tau: FloatArray = points[rows, first].copy()
    inner = first > 0
    seg_slope = slope_after[rows[inner], first[inner] - 1]
    tau[inner] += (f_at[rows[inner], first[inner]] - target[inner]) / seg_slope
    return tau
