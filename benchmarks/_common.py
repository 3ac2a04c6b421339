"""Shared helpers of the benchmark scripts: a plain-text table and a JSON record."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def machine_info() -> dict[str, Any]:
    import mujoco
    import numpy

    import dexgym

    info = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.uname().machine,
        "mujoco": mujoco.__version__,
        "numpy": numpy.__version__,
        "dexgym": dexgym.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    try:
        import os

        info["cpus"] = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        pass
    info.update(_cpu_model())
    return info


def _cpu_model() -> dict[str, Any]:
    """The CPU's model and widest vector extension (Linux): MuJoCo's and numpy's floating-point results can differ in
    the last bits between hosts with other SIMD paths, so a rerun on another host is compared within intervals, not
    bit for bit (seen on 2026-12-24: the same commit's seed-003 rows moved by ~1e-3 N between a run at 03:48 and one
    at 08:48, the venv rebuilt in between and the VM's host unrecorded)."""
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
    except OSError:  # pragma: no cover - not Linux
        return {}
    model = next((line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("model name")), "")
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    simd = next((f for f in ("avx512f", "avx2", "avx", "sse4_2") if f in flags), "")
    return {"cpu_model": model, "cpu_simd": simd}


def format_table(rows: list[dict[str, Any]], columns: list[str], floatfmt: str = "{:.3g}") -> str:
    """A Markdown table of ``rows`` restricted to ``columns``."""

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return floatfmt.format(v)
        if isinstance(v, list | tuple) and v and all(isinstance(x, float) for x in v):
            return "[" + ", ".join(floatfmt.format(x) for x in v) + "]"
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(cell(r.get(c, "")) for c in columns) + " |")
    return "\n".join(lines)


def write_json(name: str, payload: dict[str, Any]) -> Path:
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f"{name}.json"
    path.write_text(json.dumps({"machine": machine_info(), **payload}, indent=2, default=float))
    return path
