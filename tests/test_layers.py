"""The package's layers: one-way dependencies read from the source, and imports without side effects.

The import graph is read with `ast` from every module of `lerobot_fold` (imports inside functions
included), so a dependency hidden in a function body counts like any other.
"""

import ast
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "lerobot_fold"
PLUGIN_PREFIXES = ("lerobot_policy_", "lerobot_env_", "lerobot_robot_", "lerobot_teleoperator_")

# What each subpackage may import (besides itself). The floor is `geometry` and `utils`; the
# simulator and perception stand side by side on it; `renders` joins them, and the simulator's
# success judge (`sim.judge`) looks at its renders through perception and the classifier, as a person
# scoring a run would.
ALLOWED = {
    "utils": set(),
    "geometry": {"utils"},
    "perception": {"geometry", "utils"},
    "classify": {"perception", "geometry", "utils"},
    "descriptor": {"perception", "geometry", "utils"},
    "pilqr": {"utils"},
    "stg": {"perception", "geometry", "utils"},
    "sim": {"classify", "perception", "geometry", "utils", "lerobot_fold"},
    "learn": {"pilqr", "stg", "sim", "baselines", "classify", "perception", "geometry", "utils"},
    "renders": {"sim", "perception", "classify", "descriptor", "geometry", "utils"},
    "recording": {"sim", "geometry", "utils"},
    "evaluation": {
        "sim",
        "stg",
        "learn",
        "baselines",
        "recording",
        "classify",
        "perception",
        "geometry",
        "utils",
    },
    "baselines": {"perception", "geometry", "utils"},
    "cli": {
        "sim",
        "stg",
        "evaluation",
        "learn",
        "baselines",
        "perception",
        "classify",
        "descriptor",
        "renders",
        "recording",
        "geometry",
        "utils",
        "lerobot_fold",
    },
    "lerobot_fold": {"utils"},  # the package root: gym registration, and LeRobot's log filter (utils.logs)
}
# Never the simulator (the design card's rule for the graph, perception and the real robot).
SIMULATOR_FREE = ("geometry", "perception", "classify", "descriptor", "stg", "pilqr", "baselines", "utils")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at any depth of its code (absolute names)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = (
                    _module_name(path) if path.name == "__init__.py" else _module_name(path).rsplit(".", 1)[0]
                )
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            found.add(module)
            found |= {f"{module}.{a.name}" for a in node.names}
    return found


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def module_graph() -> dict[str, set[str]]:
    """Module -> the modules of `lerobot_fold` it imports."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {m: {i for i in _imports(p) if i in modules and i != m} for m, p in modules.items()}


def subpackage_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, deps in module_graph().items():
        graph.setdefault(_layer(module), set()).update(_layer(d) for d in deps if _layer(d) != _layer(module))
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path that ends where it starts, or None."""
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt, path)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node, [])):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle_and_accepts_a_tree():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_nested_imports_are_read(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from lerobot_fold.sim.world import FoldWorld\n")
    assert "lerobot_fold.sim.world" in _imports(source)


def test_modules_import_each_other_one_way():
    assert find_cycle(module_graph()) is None


def test_subpackages_depend_one_way_and_only_downwards():
    graph = subpackage_graph()
    assert find_cycle(graph) is None
    assert set(graph) <= set(ALLOWED), f"new subpackages {set(graph) - set(ALLOWED)}: place them in ALLOWED"
    wrong = {layer: sorted(deps - ALLOWED[layer]) for layer, deps in graph.items() if deps - ALLOWED[layer]}
    assert not wrong, f"imports across layers that the design does not allow: {wrong}"


def layer_tables(markdown: str) -> list[dict[str, set[str]]]:
    """Every table of ``markdown`` whose header is ``subpackage | ... | imports (within `lerobot_fold`)``,
    as subpackage -> the subpackages its imports column names (backticked; ``nothing`` for none, a
    parenthesised remark ignored). A row may name several subpackages in its first column."""
    tables, table = [], None
    for line in markdown.splitlines():
        cells = (
            [c.strip() for c in line.strip().strip("|").split("|")] if line.lstrip().startswith("|") else None
        )
        if cells is None:
            table = None
        elif cells[0] == "subpackage" and cells[-1].startswith("imports (within"):
            table = {}
            tables.append(table)
        elif table is not None and not set(cells[0]) <= set("-: "):
            names = re.findall(r"`([^`]+)`", cells[0])
            column = re.sub(r"\([^)]*\)", "", cells[-1])
            imports = set(re.findall(r"`([^`]+)`", column))
            assert names and (imports or column.strip() == "nothing"), (
                f"a layer row that says no subpackage: {line}"
            )
            for name in names:
                assert name not in table, f"{name} has two rows"
                table[name] = imports
    return tables


def test_layer_tables_read_rows_and_ignore_remarks():
    text = (
        "| subpackage | holds | imports (within `lerobot_fold`) |\n| --- | --- | --- |\n"
        "| `a` | the `x` | nothing |\n| `b`, `c` | y | `a` (its `z`), `d` |\n\n| other | table |\n"
    )
    assert layer_tables(text) == [{"a": set(), "b": {"a", "d"}, "c": {"a", "d"}}]
    with pytest.raises(AssertionError):
        layer_tables("| subpackage | imports (within `lerobot_fold`) |\n| --- | --- |\n| `a` | any |\n")


def test_the_architecture_docs_table_is_the_layer_rule():
    """docs/architecture.md's table of layers says what ``ALLOWED`` holds, row by row; README.md
    repeats no other version of it."""
    tables = layer_tables((ROOT / "docs" / "architecture.md").read_text())
    assert len(tables) == 1, f"docs/architecture.md holds {len(tables)} layer tables, not one"
    documented = tables[0]
    assert set(documented) == set(ALLOWED) - {"lerobot_fold"}, (
        f"rows missing: {sorted(set(ALLOWED) - {'lerobot_fold'} - set(documented))}, "
        f"rows not in ALLOWED: {sorted(set(documented) - set(ALLOWED))}"
    )
    wrong = {
        name: {"docs": sorted(documented[name]), "ALLOWED": sorted(ALLOWED[name])}
        for name in documented
        if documented[name] != ALLOWED[name]
    }
    assert not wrong, f"docs/architecture.md disagrees with ALLOWED: {wrong}"
    for readme_table in layer_tables((ROOT / "README.md").read_text()):
        assert readme_table == documented, "README.md's layer table differs from docs/architecture.md's"


def test_the_core_imports_no_plugin_and_only_the_simulator_imports_mujoco():
    offenders = {"plugin": [], "mujoco": [], "sim": []}
    for path in PACKAGE.rglob("*.py"):
        module, imported = _module_name(path), _imports(path)
        if any(i.startswith(PLUGIN_PREFIXES) for i in imported):
            offenders["plugin"].append(module)
        if any(i == "mujoco" or i.startswith("mujoco.") for i in imported) and _layer(module) != "sim":
            offenders["mujoco"].append(module)
        if _layer(module) in SIMULATOR_FREE and any(
            _layer(i) == "sim" for i in imported if i.startswith("lerobot_fold.")
        ):
            offenders["sim"].append(module)
    assert offenders == {"plugin": [], "mujoco": [], "sim": []}


def test_the_real_robot_plugin_never_imports_the_simulator():
    plugin = ROOT / "robots" / "lerobot_robot_ur5" / "lerobot_robot_ur5"
    for name in ("__init__.py", "config_ur5.py", "ur5.py"):
        sims = sorted(i for i in _imports(plugin / name) if i.startswith(("lerobot_fold.sim", "mujoco")))
        assert sims == [], (name, sims)


# A process in which no OpenGL library can be found and neither mujoco nor PyOpenGL can be imported.
_NO_GL = textwrap.dedent("""
    import ctypes.util, importlib.abc, os, sys
    ctypes.util.find_library = lambda name: None
    class _Blocked(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("mujoco", "OpenGL", "glfw"):
                raise ImportError(f"{name} is not available on this machine")
    sys.meta_path.insert(0, _Blocked())
    os.environ.pop("MUJOCO_GL", None); os.environ.pop("DISPLAY", None)
""")


def _run(code: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    return subprocess.run(
        [sys.executable, "-c", _NO_GL + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )


@pytest.mark.parametrize(
    "code",
    [
        # the gym id and nothing else: no simulator, no GL choice
        """
    import os, sys, gymnasium, lerobot_fold
    assert "lerobot_fold/Fold-v0" in gymnasium.registry
    assert "MUJOCO_GL" not in os.environ, os.environ.get("MUJOCO_GL")
    assert not [m for m in sys.modules if m.startswith(("lerobot_fold.sim", "mujoco", "torch"))]
    """,
        # the real arm's driver on a machine without any GL library
        """
    import os, sys, lerobot_robot_ur5
    from lerobot_robot_ur5 import UR5, UR5Config
    assert not [m for m in sys.modules if m.startswith(("lerobot_fold.sim", "mujoco"))]
    assert "MUJOCO_GL" not in os.environ
    """,
        # the simulator-free floor, perception, the classifier and the graph
        """
    import sys
    import lerobot_fold.geometry.kinematics, lerobot_fold.perception.tool_pose
    import lerobot_fold.classify.classifier, lerobot_fold.stg
    assert not [m for m in sys.modules if m.startswith(("lerobot_fold.sim", "mujoco"))]
    """,
    ],
)
def test_imports_need_no_gl_and_have_no_side_effects(code):
    result = _run(code)
    assert result.returncode == 0, result.stderr[-2000:]


def test_the_blocked_process_really_has_no_mujoco():
    result = _run("import mujoco")
    assert result.returncode != 0 and "not available on this machine" in result.stderr
