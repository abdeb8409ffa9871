"""The solver names `solve` takes and the paper's penalty, importable without numpy.

`swarmot solve --help` lists them; importing numpy and scipy for that would cost a second
(`allocation/__init__.py` imports its modules only when one of its names is used).
"""

METHODS = ("admm-bellman-ford", "pruned-admm", "admm", "auction", "assignment", "highs")
ALIASES = {"fast": "admm-bellman-ford"}
PAPER_ETA = 10.0  # the paper's ADMM penalty (Alg. 1, absolute)
DEFAULT_ETA = 0.1  # the pruned ADMM's penalty, relative to the utilities' scale (`pruned_admm.py`)
PENALTY_FREE = ("auction", "assignment", "highs")  # the methods that take no ADMM penalty


def default_eta(method: str) -> float:
    """The ADMM penalty a method uses unless told otherwise: the paper's for its ADMM, the
    pruned ADMM's relative one for every other (the rule `solve`, the dynamic allocator and
    `swarmot solve` share)."""
    return PAPER_ETA if ALIASES.get(method, method) == "admm" else DEFAULT_ETA
