"""The solver names `solve` takes and the paper's penalty, importable without numpy.

`swarmot solve --help` lists them; importing numpy and scipy for that would cost a second
(`allocation/__init__.py` imports its modules only when one of its names is used).
"""

METHODS = ("admm-bellman-ford", "pruned-admm", "admm", "auction", "assignment", "highs")
ALIASES = {"fast": "admm-bellman-ford"}
PAPER_ETA = 10.0  # the paper's ADMM penalty (Alg. 1, absolute)
