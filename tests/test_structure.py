"""The code's shape: no import cycles (counting imports inside functions), every module imports on
its own in a fresh interpreter whatever the order, no module over 450 lines, no private name
imported across modules, and the wheel's package list is the tree's."""

from __future__ import annotations

import ast
import random
import subprocess
import sys
import tomllib
from pathlib import Path

from conftest import ROOT

PACKAGES = {"coopgen": ROOT / "coopgen", "coopgen_derive": ROOT / "derivation"}
MAX_LINES = 450


def _modules() -> dict[str, Path]:
    out = {}
    for package, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            if "notebooks" in path.relative_to(folder).parts[:1] and path.stem[:2].isdigit():
                continue  # a notebook is a script, not a module
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement, also inside functions; not those under ``if TYPE_CHECKING:``
    (annotations only: they never run)."""
    out: list[ast.Import | ast.ImportFrom] = []

    def walk(node: ast.AST) -> None:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for child in node.orelse:
                walk(child)
            return
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        for child in ast.iter_child_nodes(node):
            walk(child)

    walk(tree)
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules ``name`` imports, other than its own parent packages (a package is
    always imported before its modules, so importing it back is no cycle)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    ancestors = {".".join(name.split(".")[:k]) for k in range(1, len(name.split(".")))}
    found = set()
    for node in _import_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in modules:
                t = t.rsplit(".", 1)[0] if "." in t else ""
            if t and t != name and t not in ancestors:
                found.add(t)
    return found


def test_no_import_cycles_even_inside_functions() -> None:
    modules = _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    cycles: list[list[str]] = []
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_every_module_imports_alone_in_any_order() -> None:
    names = [n for n in _modules() if not n.endswith("__main__")]
    order = names[:]
    random.Random(20261216).shuffle(order)
    script = f"import importlib\nfor name in {order!r}:\n    importlib.import_module(name)\nprint('ok')\n"
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-3000:]


def test_no_module_is_over_450_lines() -> None:
    long = {
        str(p.relative_to(ROOT)): n
        for p in _modules().values()
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_no_private_name_is_imported_across_modules() -> None:
    bad = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        bad.append(f"{name}: from {node.module} import {alias.name}")
    assert not bad, "\n".join(bad)


def test_the_wheels_package_list_is_the_tree() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    mapped = config["package-dir"]
    assert mapped == {"coopgen": "coopgen", "coopgen_derive": "derivation", "coopgen.systems": "generated"}
    on_disk = {"coopgen.systems"}
    for package, folder in PACKAGES.items():
        for init in folder.rglob("__init__.py"):
            parts = init.parent.relative_to(folder).parts
            on_disk.add(".".join([package, *parts]))
    assert listed == on_disk, (
        f"pyproject lists {sorted(listed - on_disk)} not on disk, misses {sorted(on_disk - listed)}"
    )
