"""The house's shape, checked from the imports: no import circle among sparsescan's modules, and
every module-level import goes down the layers of the README's Development section.

Imports inside functions are left out on purpose: they are how a lower layer defers to an optional
or heavier one (the two-stage sampler's reconstruction, the Dask client)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "src" / "sparsescan"

#: Lowest first; a module may import from its own layer or any below it, never above.
LAYERS = (
    ("_version", "_validate", "options", "limits", "files", "_native"),
    ("scene", "metrics", "budget", "operators"),
    ("sensor",),
    ("data",),
    ("acquisition",),
    ("reconstruct",),
    ("sampling",),
    ("timing", "container", "completion", "samples_file"),
    ("experiments",),
    ("commands", "cli"),
)


def _modules() -> dict[str, Path]:
    modules = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        targets: set[str] = set()
        for node in ast.parse(path.read_text()).body:
            statements = node.body if isinstance(node, ast.Try) else [node]
            for statement in statements:
                if isinstance(statement, ast.ImportFrom):
                    if statement.level:
                        base = package[:len(package) - (statement.level - 1)]
                        module = ".".join(base + ([statement.module] if statement.module else []))
                    else:
                        module = statement.module or ""
                    for alias in statement.names:
                        candidate = f"{module}.{alias.name}"
                        targets.add(candidate if candidate in modules else module)
                elif isinstance(statement, ast.Import):
                    targets.update(alias.name for alias in statement.names)
        edges[name] = {target for target in targets if target in modules and target != name}
    return edges


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return len(LAYERS)  # the package itself, on top
    for index, names in enumerate(LAYERS):
        if parts[1] in names:
            return index
    raise AssertionError(f"{module} is in no layer: add it to LAYERS (and to the README's layout)")


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in edges[node]:
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in edges:
        if node not in index:
            visit(node)
    return found


@pytest.fixture(scope="module")
def edges() -> dict[str, set[str]]:
    return _imports(_modules())


def test_no_import_circle(edges):
    assert _cycles(edges) == []


def test_every_import_goes_down_the_layers(edges):
    upward = sorted((module, target) for module, targets in edges.items() for target in targets
                    if _layer(target) > _layer(module))
    assert upward == []


def test_the_checker_sees_a_circle_and_an_upward_arrow():
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert _layer("sparsescan.sensor") < _layer("sparsescan.sampling.knn") < _layer("sparsescan.commands.run")
