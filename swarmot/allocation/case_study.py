"""The paper's §IV preliminary case study: 3 UAVs x 10 waypoints, utilities printed in the text.

The printed delta + gamma matrix is *not* the sum of the printed delta and gamma (compare row 1:
5+5=10, printed 6). The reported allocation (UAV 1 -> waypoint 8, UAV 2 -> 5, UAV 3 -> 10,
one-based) is the optimum of the printed sum. With the printed delta and gamma, rows 1 and 3
each have two equal maxima, so that problem has several optimal assignments; we keep both
readings and test both.
"""

from __future__ import annotations

import numpy as np

DELTA = np.array(
    [
        [5, 4, 2, 6, 3, 7, 2, 10, 9, 1],
        [8, 2, 4, 5, 9, 5, 2, 4, 9, 2],
        [1, 1, 4, 7, 1, 6, 9, 7, 1, 9],
    ],
    dtype=float,
)

GAMMA = np.array(
    [
        [5, 9, 5, 2, 4, 9, 2, 5, 7, 9],
        [7, 1, 6, 9, 7, 1, 9, 10, 4, 1],
        [3, 7, 2, 10, 9, 1, 1, 6, 7, 8],
    ],
    dtype=float,
)

PRINTED_SUM = np.array(
    [
        [6, 10, 9, 14, 6, 12, 5, 17, 14, 3],
        [13, 9, 13, 15, 17, 15, 4, 7, 10, 8],
        [11, 5, 5, 15, 3, 9, 10, 10, 7, 16],
    ],
    dtype=float,
)

PAPER_ETA = 10.0
# The paper's result, zero-based: UAV 1 -> waypoint 8, UAV 2 -> 5, UAV 3 -> 10.
PAPER_ASSIGNMENT = (7, 4, 9)
