"""The house's shape, checked from the imports: no import circle among sparsescan's modules, and
every module-level import goes down the layers of the README's Development section. Imports under
``if TYPE_CHECKING:`` count as module-level ones: an annotation that needs a module above is an
arrow up all the same, and a circle through one is a circle in the design.

Imports inside functions are left out on purpose: they are how a lower layer defers to an optional
or heavier one (the two-stage sampler's reconstruction, the Dask client). Within the report, where
the orchestrator defers to its renderers that way, no circle is allowed even so
(:func:`test_no_renderer_of_the_report_imports_its_orchestrator`)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "src" / "sparsescan"

#: Lowest first; a module may import from its own layer or any below it, never above.
LAYERS = (
    ("_version", "_validate", "deprecation", "options", "limits", "files", "_native", "engine", "extras"),
    ("scene", "metrics", "budget", "operators", "visibility"),
    ("sensor",),
    ("data",),
    ("acquisition",),
    ("reconstruct",),
    ("sampling",),
    ("timing", "container", "completion", "samples_file"),
    ("pipeline",),
    ("experiments",),
    ("commands", "cli", "__main__"),
)


def _modules() -> dict[str, Path]:
    modules = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _type_checking(node: ast.stmt) -> bool:
    """Whether ``node`` is ``if TYPE_CHECKING:`` (or ``if typing.TYPE_CHECKING:``)."""
    if not isinstance(node, ast.If):
        return False
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _module_level(tree: ast.Module) -> list[ast.stmt]:
    """The statements run when the module is imported or type-checked: the top level, the bodies
    of a top-level ``try`` and of ``if TYPE_CHECKING:``."""
    statements = []
    for node in tree.body:
        statements += node.body if isinstance(node, ast.Try) or _type_checking(node) else [node]
    return statements


def _deferred(tree: ast.Module) -> list[ast.stmt]:
    """Every import statement of the module, those inside functions included."""
    return [node for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))]


def _imports(modules: dict[str, Path], statements_of=_module_level) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        targets: set[str] = set()
        for statement in statements_of(ast.parse(path.read_text())):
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


def test_the_checker_reads_type_checking_imports(tmp_path):
    package = tmp_path / "sparsescan"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "low.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .high import X\n")
    (package / "high.py").write_text("import typing\nfrom .low import Y\nif typing.TYPE_CHECKING:\n    from . import low\n")
    (package / "lazy.py").write_text("def f():\n    from .high import X\n")
    modules = {name: package / f"{name.split('.')[-1]}.py" for name in ("sparsescan.low", "sparsescan.high",
                                                                        "sparsescan.lazy")}
    edges = _imports(modules)
    assert edges == {"sparsescan.low": {"sparsescan.high"}, "sparsescan.high": {"sparsescan.low"},
                     "sparsescan.lazy": set()}
    assert _cycles(edges) == [["sparsescan.high", "sparsescan.low"]]
    assert _imports(modules, _deferred)["sparsescan.lazy"] == {"sparsescan.high"}


def test_no_renderer_of_the_report_imports_its_orchestrator():
    # The orchestrator (experiments.report) imports its renderers inside functions; counting those
    # imports too, the experiments package has no circle: the renderers read the model only.
    modules = _modules()
    edges = _imports({k: v for k, v in modules.items() if k.startswith("sparsescan.experiments")}, _deferred)
    assert _cycles(edges) == []
    renderers = ("report_markdown", "report_csv", "figures", "html_report", "report_model", "pattern_panels")
    assert all("sparsescan.experiments.report" not in edges[f"sparsescan.experiments.{r}"] for r in renderers)
