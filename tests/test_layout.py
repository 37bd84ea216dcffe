"""The house's import arrows: no module of ``auv_env`` imports one that imports it back, directly
or through others, counting the imports inside functions (they hide a circle, they do not
break it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "auv_env"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports anywhere in its body."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            # "from auv_env import fins" imports the module auv_env.fins (and the package)
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        out |= {name for name in names if name in modules}
    return out


def import_graph() -> dict[str, set[str]]:
    files = sorted((ROOT / PACKAGE).rglob("*.py"))
    modules = {_module_name(p) for p in files}
    return {_module_name(p): _imports(p, modules) - {_module_name(p)} for p in files}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (a list of modules, the first repeated last), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_a_cycle_and_only_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_auv_env_has_no_import_cycle():
    graph = import_graph()
    assert "auv_env.rl" in graph and "auv_env.rl.policy_file" in graph["auv_env.rl"]
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_old_step_module_name_still_resolves_with_a_warning():
    """``auv_env.kernel`` became ``auv_env.physics_step``; the old name forwards every name."""
    import importlib

    import auv_env.kernel as old
    from auv_env import physics_step

    importlib.reload(old)
    with pytest.warns(DeprecationWarning, match="auv_env.kernel is now auv_env.physics_step"):
        assert old.control_step is physics_step.control_step


@pytest.mark.parametrize(
    ("name", "attr"), [("evaluation", "run_episode"), ("parallel", "run_in_order")]
)
def test_the_benchmark_wings_former_env_paths_forward_with_a_warning(name, attr):
    """``auv_env.evaluation`` and ``auv_env.parallel`` moved to ``auv_bench``; the old modules
    forward every name with a DeprecationWarning, an unknown name is an AttributeError, and
    importing them imports nothing from ``auv_bench`` (only asking for a name does)."""
    import importlib
    import subprocess
    import sys

    old = importlib.import_module(f"auv_env.{name}")
    new = importlib.import_module(f"auv_bench.{name}")
    with pytest.warns(DeprecationWarning, match=f"auv_env.{name} is now auv_bench.{name}"):
        assert getattr(old, attr) is getattr(new, attr)
    with pytest.raises(AttributeError, match="no_such_name"):
        old.no_such_name  # noqa: B018
    code = f"import sys, auv_env.{name}; print(any(m.startswith('auv_bench') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["policy_file", "sb3_vec", "sb3_wrappers", "action_transform"])
def test_the_rl_wing_is_importable_at_its_former_paths(name):
    """The RL adapters live in ``auv_env/rl/``; ``auv_env.<module>`` is the same module object
    (the zoo files name ``auv_env.sb3_wrappers.VecIncrementalAction``; old imports and pickles
    keep working)."""
    import importlib

    assert importlib.import_module(f"auv_env.{name}") is importlib.import_module(
        f"auv_env.rl.{name}"
    )
