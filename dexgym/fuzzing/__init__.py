"""Fuzz cases for dexgym's environments, as a new user would try them (``tests/test_fuzz.py``, ``benchmarks/fuzz.py``).

Four kinds of case, each with its own oracle:

* **Constructor calls** (:func:`constructor_cases`, :func:`run_constructor_case`): one of the 8 ids
  (:data:`ENV_IDS`) and one to three keyword arguments drawn from the documented API (README, the envs'
  docstrings), each either valid or -- at most one per call -- invalid in a named way (NaN, inf, negative,
  out of the documented range, wrong type, unknown choice or key, degenerate vector, a combination the env
  cannot run: a value the id refuses, an argument it refuses whatever the value, or two valid values it
  cannot run together, :data:`COMBINATIONS`). The oracle is this module's own table of what the
  documentation allows (:data:`ARGUMENTS`), not the envs' validation code.
  An invalid value must raise a ``ValueError``/``TypeError`` whose message names the argument (and the
  nested key); a valid call must build, reset and step with finite observations, rewards and info.
* **Episodes** (:func:`run_episode_case`): a whole episode of extreme actions (bang-bang, saturating,
  far out of range, alternating, random) on a default env; finite everything, an episode that ends.
* **Malformed actions, odd seeds and reset options** (:func:`run_call_case`): a NaN, inf, wrong shape
  or wrong type action must raise ``ValueError`` naming it; odd seeds and ``options`` either work or
  raise ``ValueError``/``TypeError`` naming ``seed``/``options``.
* **Copies** (:func:`run_copy_case`): a pickled and a deep-copied env step bit-identically to the original.

Every runner returns an :class:`Outcome` (``ok``, ``refused``, ``crash``, ``hang``, ``non_finite``,
``silent_accept``, ``bad_message``, ``false_refusal``) with a detail string.

The package: :mod:`~dexgym.fuzzing.model` (the documented API, the oracle), :mod:`~dexgym.fuzzing.runner`
(cases, outcomes, the constructor calls), :mod:`~dexgym.fuzzing.episodes` (extreme actions; the experts under
sensor imperfections), :mod:`~dexgym.fuzzing.calls` (malformed calls; copies).
"""

from dexgym.fuzzing.calls import call_cases, run_call_cases, run_copy_case
from dexgym.fuzzing.episodes import EXPERT_ROWS, IMPERFECTIONS, episode_cases, run_episode_case, run_expert_episode
from dexgym.fuzzing.model import ARGUMENTS, COMBINATIONS, ENV_IDS, FIVE_FINGER, IN_HAND, REACH, TWO_FINGER
from dexgym.fuzzing.runner import FAILURES, Case, Outcome, constructor_cases, run_constructor_case

__all__ = [
    "ARGUMENTS",
    "COMBINATIONS",
    "ENV_IDS",
    "EXPERT_ROWS",
    "FAILURES",
    "FIVE_FINGER",
    "IMPERFECTIONS",
    "IN_HAND",
    "REACH",
    "TWO_FINGER",
    "Case",
    "Outcome",
    "call_cases",
    "constructor_cases",
    "episode_cases",
    "run_call_cases",
    "run_constructor_case",
    "run_copy_case",
    "run_episode_case",
    "run_expert_episode",
]
