"""Analytic experts: they solve dexgym's tasks from the mechanics (see :mod:`dexgym.experts.base`)."""

from dexgym.experts.base import Expert, ExpertBase, expert_names, expert_table, make_expert, register_expert

__all__ = ["Expert", "ExpertBase", "expert_names", "expert_table", "make_expert", "register_expert"]
