"""The benchmark scripts write their JSON under their own names, whatever parts run (smoke runs, seconds)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest


@pytest.mark.parametrize(("first_seed", "expected"), [(0, "tactile_two_finger"), (3, "tactile_two_finger_seeds3-3")])
def test_tactile_two_finger_writes_its_own_json(monkeypatch, load_benchmark, first_seed, expected):
    # the examples part loops over expert names; a run with it once wrote its results to results/paper.json
    bench = load_benchmark("tactile_two_finger")
    written: list[str] = []
    monkeypatch.setattr(bench, "write_json", lambda name, payload: written.append(name) or Path(f"{name}.json"))
    argv = ["tactile_two_finger.py", "--objects", "1", "--first-seed", str(first_seed), "--max-steps", "5"]
    monkeypatch.setattr(sys, "argv", argv + ["--parts", "examples", "population", "--experts", "expert"])
    bench.main()
    assert written and set(written) == {expected}
