"""The house's plan, read from the code: layers, the import graph's circles, lean imports.

Every import statement of the three packages is read with :mod:`ast` (imports inside
functions too: a lazy import still ties two modules together), except those under
``if TYPE_CHECKING:``, which never run. ``docs/architecture.md`` draws the same layers.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("chekhov_run", "chekhov_compile", "chekhov_campaign")

# The runtime's layers, lowest first: a module may import its own layer and the ones below.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("chekhov_run.exceptions",),
    ("chekhov_run.core",),
    ("chekhov_run.io",),
    ("chekhov_run.plants.base", "chekhov_run.plants"),
    ("chekhov_run.dispatch",),
    ("chekhov_run.io.runlog",),  # a run's records written out
    ("chekhov_run.plants.ideal", "chekhov_run.plants.world", "chekhov_run.plants.biped"),
    ("chekhov_run.plants.registry",),
    ("chekhov_run.runplot",),  # qcp-run plot (matplotlib): a run log drawn over its plan
    ("chekhov_run.wiring", "chekhov_run.cli", "chekhov_run.__main__", "chekhov_run"),
    ("chekhov_run.testing",),
)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {
    module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))
}


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(node: ast.AST, here: str, is_package: bool) -> Iterator[str]:
    """Yield the modules that ``node``'s import statements load, type-only ones left out."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and _type_checking(child.test):
            for other in child.orelse:
                yield from _imports(other, here, is_package)
            continue
        if isinstance(child, ast.Import):
            for alias in child.names:
                yield alias.name
        elif isinstance(child, ast.ImportFrom):
            base = child.module or ""
            if child.level:
                package = here.split(".")
                package = package if is_package else package[:-1]
                package = package[: len(package) - (child.level - 1)]
                base = ".".join(package + ([base] if base else []))
            for alias in child.names:
                # ``from pkg import module`` loads the module; ``from mod import name`` mod.
                full = f"{base}.{alias.name}"
                yield full if full in MODULES else base
        yield from _imports(child, here, is_package)


def import_graph() -> dict[str, set[str]]:
    """Return module → the project modules it imports at run time."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        found = set(_imports(tree, name, path.name == "__init__.py"))
        graph[name] = {m for m in found if m in MODULES and m != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layer_of(module: str) -> int:
    """Return the index in :data:`LAYERS` of the longest prefix that names ``module``."""
    best, rank = -1, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), i
    if rank < 0:
        raise AssertionError(f"{module} is in no layer of LAYERS: add it")
    return rank


GRAPH = import_graph()


def test_the_graph_reader_sees_the_imports_it_must() -> None:
    # A reader that saw nothing would find no circle: check it sees known edges.
    assert "chekhov_run.core.geometry" in GRAPH["chekhov_run.dispatch.running"] or any(
        m.startswith("chekhov_run.core") for m in GRAPH["chekhov_run.dispatch.dispatcher"]
    )
    assert "chekhov_run.io.artifact" in GRAPH["chekhov_compile.check"] or any(
        m.startswith("chekhov_run") for m in GRAPH["chekhov_compile.check"]
    )
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circles_but_type_only_ones() -> None:
    assert circles(GRAPH) == []


def test_the_runtime_imports_neither_the_compiler_nor_campaigns_nor_its_test_helpers() -> None:
    bad = sorted(
        (module, other)
        for module, imported in GRAPH.items()
        if module.startswith("chekhov_run") and not module.startswith("chekhov_run.testing")
        for other in imported
        if other.startswith(("chekhov_compile", "chekhov_campaign", "chekhov_run.testing"))
    )
    assert bad == []


def test_nothing_outside_tests_imports_the_testing_module() -> None:
    bad = sorted(
        (module, other)
        for module, imported in GRAPH.items()
        if not module.startswith("chekhov_run.testing")
        for other in imported
        if other.startswith("chekhov_run.testing")
    )
    assert bad == []


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("chekhov_run")))
def test_a_runtime_module_imports_only_its_layer_and_below(module: str) -> None:
    above = sorted(
        other
        for other in GRAPH[module]
        if other.startswith("chekhov_run") and layer_of(other) > layer_of(module)
    )
    assert above == [], f"{module} (layer {layer_of(module)}) reaches up to {above}"


def test_the_core_is_numpy_maths() -> None:
    allowed = {"numpy", "math", "dataclasses", "collections", "typing", "functools", "__future__"}
    allowed |= {"qpsolvers", "time", "itertools", "enum", "warnings", "heapq", "chekhov_run"}
    for name, path in MODULES.items():
        if not name.startswith("chekhov_run.core"):
            continue
        tree = ast.parse(path.read_text(), str(path))
        top = {m.split(".")[0] for m in _imports(tree, name, path.name == "__init__.py")}
        assert top <= allowed, f"{name} imports {sorted(top - allowed)}"


def test_importing_the_runtime_loads_no_campaign_plotting_or_cluster_code() -> None:
    # The dispatcher, the artifact and the ideal plant: what a robot's computer runs.
    runtime = (
        "import sys, chekhov_run, chekhov_run.dispatch.dispatcher, chekhov_run.plants.ideal; "
        "bad = [m for m in sys.modules if m.startswith(('chekhov_campaign', 'chekhov_compile', "
        "'chekhov_run.testing', 'matplotlib', 'dask', 'distributed', 'mujoco'))]; "
        "assert not bad, bad"
    )
    # The CLI adds the commands registered under the ``chekhov_run.commands`` entry point
    # (``qcp-run campaign``), so it loads their module, but none of what they run on.
    cli = (
        "import sys, chekhov_run.cli; "
        "assert 'campaign' in [c.name for c in chekhov_run.cli.app.registered_commands]; "
        "bad = [m for m in sys.modules if m.startswith(('chekhov_compile', 'chekhov_run.testing', "
        "'matplotlib', 'dask', 'distributed', 'mujoco', 'chekhov_campaign.store'))]; "
        "assert not bad, bad"
    )
    for code in (runtime, cli):
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=False
        )
        assert done.returncode == 0, done.stderr
