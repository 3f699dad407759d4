"""The package's import graph has no cycle, and no module outgrows one job.

Every ``import`` of a symsweep module counts, at module level or inside a function (a cycle
hidden in a function is still a cycle: it only fails later, and by surprise), except the
``if __name__ == "__main__":`` block of a module run as a script, which no importer executes.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "symsweep"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_main_guard(node: ast.AST) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__")


def _imports(tree: ast.Module, module: str, modules: set[str]) -> set[str]:
    """The symsweep modules ``module`` imports (``from pkg import name`` counts a submodule)."""
    found: set[str] = set()
    stack: list[ast.AST] = [n for n in tree.body if not _is_main_guard(n)]
    while stack:
        node = stack.pop()
        stack.extend(ast.iter_child_nodes(node))
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            base = node.module
            if node.level:  # relative: resolve against this module's package
                base = ".".join(module.split(".")[: -node.level] + [node.module])
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            # importing a.b.c imports a and a.b too
            parts = name.split(".")
            for i in range(1, len(parts) + 1):
                prefix = ".".join(parts[:i])
                if prefix in modules and prefix != module:
                    found.add(prefix)
    return found


def import_graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    modules = set(files)
    return {m: _imports(ast.parse(p.read_text()), m, modules) for m, p in files.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (as a path that ends where it starts), or None."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def _is_package_init(module: str) -> bool:
    return (PACKAGE.parent / module.replace(".", "/") / "__init__.py").is_file()


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    # A package's __init__ is imported by each of its submodules; it may import them back only
    # if they do not import it, which the graph already says. Drop the implicit parent edges.
    for module, deps in graph.items():
        graph[module] = {d for d in deps if not (_is_package_init(d) and module.startswith(d + "."))}
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


@pytest.mark.parametrize("path", sorted(p for p in PACKAGE.rglob("*.py") if "envs" not in p.parts),
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_over_400_lines(path):
    """Simulators (envs/) may be one long coherent file; every other module has one job."""
    assert len(path.read_text().splitlines()) <= 400


# The edge: where a job's config is resolved into typed inputs (docs/layout.md). Only it and
# the command-line entry points may import it; the stages take stages/spec.py's types instead.
EDGE = "symsweep.sweep"
ENTRY_POINTS = {f"symsweep.{m}" for m in ("__main__", "train", "evaluate", "export", "report", "compare")}
# `python -m symsweep.search` is a command too: its entry, the run and the certificate read the
# job's config and build cells as a sweep does, and the split resolves a recorded dataset's
# source from it. Its families, objective and optimiser do not.
ENTRY_POINTS |= {f"symsweep.search.{m}" for m in ("__main__", "run", "certify", "split")}


def _edge_imports(tree: ast.Module, source: list[str]) -> list[tuple[int, bool, bool]]:
    """(line, at module level, commented) of each import of the edge in a module."""
    top = {id(n) for n in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        else:
            continue
        if any(n == EDGE or n.startswith(EDGE + ".") for n in names):
            lines = source[max(0, node.lineno - 2): node.end_lineno]  # the line above, and the statement's
            found.append((node.lineno, id(node) in top, any("#" in line for line in lines)))
    return found


def test_only_the_edge_and_the_entry_points_import_the_edge():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        module = _module_name(path)
        if module == EDGE or module.startswith(EDGE + ".") or module in ENTRY_POINTS:
            continue
        text = path.read_text()
        for line, top_level, commented in _edge_imports(ast.parse(text), text.splitlines()):
            if top_level:
                bad.append(f"{path.relative_to(SRC)}:{line}: imports {EDGE} at module level")
            elif not commented:
                bad.append(f"{path.relative_to(SRC)}:{line}: a local import of {EDGE} without a comment saying why")
    assert not bad, "\n".join(bad)


def test_the_edge_rule_sees_module_level_and_uncommented_local_imports():
    src = "import os\nfrom symsweep.sweep.grid import expand\n\ndef f():\n    # lazy: a cycle\n" \
          "    from symsweep.sweep import systems\n\ndef g():\n    import symsweep.sweep.cell\n"
    assert _edge_imports(ast.parse(src), src.splitlines()) == [(2, True, False), (6, False, True), (9, False, False)]


def test_the_package_folder_reads_in_one_screen():
    """``ls src/symsweep`` is the pipeline's table of contents (docs/layout.md): at most 20 entries,
    counting the ``__pycache__`` that any run leaves there."""
    entries = sorted({p.name for p in PACKAGE.iterdir()} | {"__pycache__"})
    assert len(entries) <= 20, entries
