"""Coalition formation: who prosecutes a target, and when (thesis Ch. 4).

Every entry of :data:`ALGORITHMS` has the signature
``algorithm(required, candidates, *, seed=None) -> (members, coalition_time) | None``
where ``candidates`` is a list of ``(uav_id, resources, eta)``.

* :func:`ptcfa` - Algorithms 4.1 + 4.2, polynomial time, time-optimal.
* :func:`ptcfa_printed` - the same with Algorithm 4.2 as its pseudo-code reads
  (a necessary member's resources stay subtracted), as the examples of 4.5 ran.
* :func:`ocfa` - Algorithm 4.3, time-optimal and smallest (integer programme).
* :func:`pso` - Algorithm 4.4 on one target; :func:`solve_global` is the
  global solution for all known targets at once.
"""

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from desim.agents.coalition.global_problem import (
    Assignment,
    Evaluation,
    GlobalProblem,
    evaluate,
    greedy_particle,
)
from desim.agents.coalition.ocfa import min_size_coalition, ocfa
from desim.agents.coalition.pso import GlobalSolution, pso, solve_global
from desim.agents.coalition.ptcfa import (
    min_time_coalition,
    prune,
    prune_as_printed,
    ptcfa,
    ptcfa_printed,
)
from desim.agents.coalition.resources import Candidate, Coalition, consumption

CoalitionAlgorithm = Callable[..., Coalition | None]

#: Coalition algorithms by the name scenario files use (``coalition.algorithm``).
ALGORITHMS: dict[str, CoalitionAlgorithm] = {"ptcfa": ptcfa, "ptcfa-printed": ptcfa_printed,
                                              "ocfa": ocfa, "pso": pso}


def form_coalition(
    name: str,
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    **kwargs: Any,
) -> Coalition | None:
    """Run the algorithm registered as ``name``; unknown names raise ``KeyError``."""
    try:
        algorithm = ALGORITHMS[name]
    except KeyError:
        raise KeyError(f"unknown coalition algorithm {name!r}; "
                       f"choose one of {sorted(ALGORITHMS)}") from None
    return algorithm(required, candidates, **kwargs)


__all__ = [
    "ALGORITHMS",
    "Assignment",
    "Candidate",
    "Coalition",
    "CoalitionAlgorithm",
    "Evaluation",
    "GlobalProblem",
    "GlobalSolution",
    "consumption",
    "evaluate",
    "form_coalition",
    "greedy_particle",
    "min_size_coalition",
    "min_time_coalition",
    "ocfa",
    "prune",
    "prune_as_printed",
    "pso",
    "ptcfa",
    "ptcfa_printed",
    "solve_global",
]
