"""The package's layers, checked on its source: no import cycles, no upward imports (issue 15).

Every ``import`` statement counts, at module level or inside a function: a lazy import is still a dependency.
The layers, lowest first (a package may import its own layer and those below):

1. ``transforms``, ``arguments`` -- maths and argument checking;
2. ``hands``, ``kinematics``, ``objects``, ``tactile``, ``scene``, ``grasp``, ``arms``, ``sdh2``, ``rendering``,
   ``pregrasp`` -- the physical world and the mechanics of grasps;
3. ``planner``, ``tendon`` -- optimisation and seed 001's statics;
4. ``experts`` -- the analytic solvers of the tasks (they act on an env they are given, never import one);
5. ``starts`` -- the settled starts the tasks are given (made by the planner or an expert);
6. ``envs``, ``vector``, ``data`` and the package ``__init__`` (which registers the envs) -- the tasks and their
   recordings (``envs`` imports neither ``experts`` nor ``planner``: a reset that needs a start asks ``starts``);
7. the entry points: ``cli`` (the ``dexgym`` command; its ``train`` is ``agents.cli``'s, looked up by name when
   asked for), ``collect``, ``evaluate``, ``evaluation``, ``fuzzing``, ``demo``;
8. ``agents`` (learning), above all of ``dexgym``.

``dexgym`` never imports ``agents`` except where a CLI loads a learned checkpoint (the learning extra is needed
only then): :data:`LAZY_LEARNING_IMPORTS`.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS: dict[str, int] = {
    **dict.fromkeys(["transforms", "arguments"], 1),
    **dict.fromkeys(
        ["hands", "kinematics", "objects", "tactile", "scene", "grasp", "arms", "sdh2", "rendering", "pregrasp"], 2
    ),
    **dict.fromkeys(["planner", "tendon"], 3),
    "experts": 4,
    "starts": 5,
    **dict.fromkeys(["envs", "vector", "data", "__init__"], 6),
    **dict.fromkeys(["cli", "collect", "evaluate", "evaluation", "fuzzing", "demo"], 7),
}
#: (importing module, imported module) pairs allowed across the layers, with the reason
ALLOWED_UPWARD: dict[tuple[str, str], str] = {
    # seed 001's force-prediction experiment runs the tendon hand in its env (the statics beside it do not)
    ("dexgym.tendon.experiment", "dexgym.envs.base"): "an experiment script on top of the statics",
}
#: dexgym -> agents imports that are allowed (inside functions only): loading a learned policy's checkpoint
LAZY_LEARNING_IMPORTS = {("dexgym.collect", "agents.loading"), ("dexgym.evaluate", "agents.loading")}
#: same-layer imports that are not allowed
FORBIDDEN = {("envs", "experts"), ("envs", "planner")}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in ("dexgym", "agents") for p in (ROOT / pkg).rglob("*.py")}


def _imports(path: Path, name: str, modules: dict[str, Path]) -> set[tuple[str, bool]]:
    """(imported module of this project, inside a function) for every import statement of ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    found: set[tuple[str, bool]] = set()

    def resolve(target: str) -> str | None:
        while target and target not in modules:
            target = target.rpartition(".")[0]
        return target or None

    def visit(node: ast.AST, nested: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    anchor = name.split(".") if is_package else name.split(".")[:-1]
                    anchor = anchor[: len(anchor) - (child.level - 1)]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in child.names]
            else:
                visit(child, inner)
                continue
            for t in targets:
                r = resolve(t)
                if r is not None and r != name:
                    found.add((r, inner))

    visit(tree, False)
    return found


def _graph() -> dict[str, set[tuple[str, bool]]]:
    modules = _modules()
    return {name: _imports(path, name, modules) for name, path in modules.items()}


def _layer(module: str) -> tuple[str, int]:
    parts = module.split(".")
    if parts[0] == "agents":
        return "agents", 8
    top = parts[1] if len(parts) > 1 else "__init__"
    assert top in LAYERS, f"dexgym.{top} has no layer in tests/test_layers.py: add it to LAYERS"
    return top, LAYERS[top]


def test_no_import_cycles():
    graph = {m: {t for t, _ in deps} for m, deps in _graph().items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    assert not cycles, f"import cycles: {cycles}"


def test_no_upward_imports():
    bad = []
    for module, deps in sorted(_graph().items()):
        src, src_layer = _layer(module)
        for target, nested in sorted(deps):
            dst, dst_layer = _layer(target)
            if src == "agents" or dst == src:
                continue
            if dst == "agents":
                if not (nested and (module, target) in LAZY_LEARNING_IMPORTS):
                    bad.append(f"{module} -> {target} (dexgym imports the learning package)")
            elif dst_layer > src_layer and (module, target) not in ALLOWED_UPWARD:
                bad.append(f"{module} -> {target} (layer {src_layer} imports layer {dst_layer})")
            elif (src, dst) in FORBIDDEN:
                bad.append(f"{module} -> {target} (dexgym.{src} must not import dexgym.{dst})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_the_checker_sees_lazy_and_relative_imports(tmp_path):
    """The checker itself: a function-level import and a relative import are both found."""
    modules = {"dexgym": Path(), "dexgym.envs": Path(), "dexgym.envs.a": Path(), "dexgym.experts.b": Path()}
    src = tmp_path / "a.py"
    src.write_text("from . import a\n\ndef f():\n    from dexgym.experts.b import X\n")
    found = _imports(src, "dexgym.envs.x", modules)
    assert ("dexgym.experts.b", True) in found and ("dexgym.envs.a", False) in found
