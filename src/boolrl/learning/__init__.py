"""Learners: goal-oriented Q-learning, Q-learning and MaxQInit (paper §4.1–4.2).

* :func:`goql` — goal-oriented Q-learning (Nangue Tasse et al. 2020; paper §4.1): learns a
  task's extended ``Q̄(s, g, a)`` (an :class:`~boolrl.EVF`) from sampled transitions.
* :func:`q_learning` — Watkins' Q-learning of a task's standard ``Q(s, a)``; with
  ``init=maxq_init(library)`` it is the paper's MaxQInit baseline (Abel et al. 2018).
* :func:`goql_reference`, :func:`q_learning_reference` — the same algorithms for one run,
  written to be read (one screen each). ``tests/learning/test_reference.py`` proves the
  fast learners produce the same tables as these, bit for bit.

The fast learners run ``B`` independent learners in lockstep as one array program: each
step advances every unfinished run by one transition. Transitions are sampled from the
exact tabular model ``env.model`` (every ``(s, a)`` has at most four successors; see
:meth:`~boolrl.TabularModel.successors`), which ``tests/test_world.py`` checks against the
gymnasium simulator.

**Random numbers.** Run ``i`` owns a :class:`numpy.random.Generator` and, at every step,
draws exactly four uniforms from it, in this order: explore-or-not, the action (a random
action when exploring, the tie-break among greedy actions otherwise), the successor state,
and the start state (used only when an episode begins). Because a run never touches
another run's generator, run ``i`` of a batch equals the same run learned alone:
``goql(..., runs=B, seed=7)`` and ``goql(..., runs=1, seed=[run_seeds(7, B)[i]])`` give
identical tables.

**Samples** are environment transitions. Episodes start uniformly over the free cells and
are truncated after ``env.max_steps`` transitions.

The package, one job per module (each imports only those above it):

=============  ==========================================================================
``inputs``     argument checks and :class:`LearningError`
``randoms``    one generator per run (:func:`run_seeds`), blocks of uniforms
``stopping``   :class:`UntilClose`, :class:`Budget`, :class:`UntilGreedyOptimal`, :class:`UntilPolicyOptimal`, when each
               is due, and the checks against the exact planner
``layout``     the lockstep layout: every run's table and the model as arrays over rows
``engines``    the numpy engine and its numba twin, one signature, identical tables
``driver``     advances the runs a span of steps at a time until the rules stop them
``episodes``   episode counts and returns after a run
``results``    :class:`GOQLResult`, :class:`QResult`
``learners``   :func:`goql`, :func:`q_learning` (one shared body), :func:`maxq_init`
``reference``  :func:`goql_reference`, :func:`q_learning_reference`
=============  ==========================================================================
"""

from .inputs import LearningError
from .jit import choose_engine, numba_available
from .learners import goql, maxq_init, q_learning
from .randoms import run_seeds
from .reference import goql_reference, q_learning_reference
from .results import GOQLResult, QResult
from .stopping import Budget, StopRule, UntilClose, UntilGreedyOptimal, UntilPolicyOptimal

__all__ = [
    "goql",
    "q_learning",
    "maxq_init",
    "goql_reference",
    "q_learning_reference",
    "UntilClose",
    "Budget",
    "UntilGreedyOptimal",
    "UntilPolicyOptimal",
    "GOQLResult",
    "QResult",
    "LearningError",
    "run_seeds",
    "StopRule",
    "choose_engine",
    "numba_available",
]
