"""``dexgym``: the one console entry point.

    dexgym collect --env dexgym/Grasp-v0 --expert grasp_qp --episodes 100 --out datasets/grasp_qp
    dexgym evaluate --expert grasp_qp --env dexgym/Grasp-v0 --episodes 20
    dexgym train configs/bc/grasp.yaml                 # the same as `python train.py configs/bc/grasp.yaml`
    dexgym bench                                       # the benchmark scripts, one per question
    dexgym bench experts --episodes 20                 # runs benchmarks/experts.py with those arguments
    dexgym demo | render-episode | to-minari

Each command is the module's own CLI (``python -m dexgym.collect`` and ``dexgym collect`` take the same
arguments; ``dexgym <command> --help`` lists them). ``train`` needs the learning extra
(``pip install -e ".[learn]"``); ``bench`` runs the scripts of a source checkout (``benchmarks/`` beside the
package: the benchmarks are not part of an installed wheel).
"""

from __future__ import annotations

import importlib
import runpy
import sys
from collections.abc import Callable
from pathlib import Path

#: command -> (module, function, one line of help)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "collect": ("dexgym.collect", "main", "collect expert demonstrations into a LeRobot dataset"),
    "evaluate": ("dexgym.evaluate", "main", "success rate of an expert or a trained policy"),
    "train": ("agents.cli", "train_main", "train a policy from a YAML config (BC, SB3, force net)"),
    "bench": ("dexgym.cli", "bench_main", "run a benchmark script of benchmarks/ (none: list them)"),
    "demo": ("dexgym.demo", "main", "the quick demo: one expert episode on a small default"),
    "render-episode": ("dexgym.data.render_episode", "main", "an MP4 of a recorded episode"),
    "to-minari": ("dexgym.data.minari_export", "main", "export a collected dataset to Minari"),
}

BENCHMARKS_DIR = Path(__file__).resolve().parents[1] / "benchmarks"


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: dexgym <command> [arguments]", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, _, help_) in COMMANDS.items()]
    lines += ["", "`dexgym <command> --help` gives a command's arguments."]
    return "\n".join(lines)


def _help(text: str, asked: bool) -> int:
    """Print ``text``; asked for (``--help``) it exits 0 as argparse does, else the command returns 0."""
    print(text)
    if asked:
        raise SystemExit(0)
    return 0


def _first_doc_line(path: Path) -> str:
    text = path.read_text()
    return text.split('"""')[1].strip().splitlines()[0] if '"""' in text else ""


def _benchmarks() -> dict[str, Path]:
    if not BENCHMARKS_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(BENCHMARKS_DIR.glob("*.py")) if not p.stem.startswith("_")}


def bench_main(argv: list[str] | None = None) -> int:
    """``dexgym bench [NAME [ARGS...]]``: run ``benchmarks/NAME.py`` with ARGS, or list the scripts."""
    argv = list(sys.argv[1:] if argv is None else argv)
    scripts = _benchmarks()
    if not scripts:
        print(f"error: no benchmarks/ folder at {BENCHMARKS_DIR} (they ship with a source checkout)", file=sys.stderr)
        return 2
    if not argv or argv[0] in ("-h", "--help"):
        lines = ["usage: dexgym bench NAME [ARGS...]   (ARGS go to benchmarks/NAME.py; NAME --help lists them)", ""]
        lines += [f"  {name:<20} {_first_doc_line(path)}" for name, path in scripts.items()]
        return _help("\n".join(lines), asked=bool(argv))
    name, rest = argv[0], argv[1:]
    if name not in scripts:
        print(f"error: no benchmark {name!r}; expected one of {sorted(scripts)}", file=sys.stderr)
        return 2
    saved = sys.argv, list(sys.path)
    sys.argv = [str(scripts[name]), *rest]
    sys.path.insert(0, str(BENCHMARKS_DIR))  # the scripts import their _common helpers as a sibling module
    try:
        runpy.run_path(str(scripts[name]), run_name="__main__")
    except SystemExit as done:
        return int(done.code or 0) if not isinstance(done.code, str) else 1
    finally:
        sys.argv, sys.path[:] = saved[0], saved[1]
    return 0


def _command(name: str) -> Callable[[list[str]], int]:
    module, func, _ = COMMANDS[name]
    try:
        return getattr(importlib.import_module(module), func)
    except ImportError as err:
        if module.startswith("agents"):
            raise SystemExit(
                f'error: `dexgym {name}` needs the learning extra ({err.name} is missing): pip install -e ".[learn]"'
            ) from err
        raise


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        return _help(_usage(), asked=bool(argv))
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"error: unknown command {name!r}; expected one of {sorted(COMMANDS)}\n\n{_usage()}", file=sys.stderr)
        return 2
    return _command(name)(rest) or 0


if __name__ == "__main__":
    sys.exit(main())
