"""The package's layers import only downwards, and no module imports itself through a cycle.

The layers, lowest first, are listed in ``LAYERS`` (docs/architecture.md draws the same
diagram). A module may import from its own layer or any layer below; an import of a higher layer,
even one deferred inside a function, fails this test: it means the code is in the wrong room.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "swarmpc"

# Lowest first. ``errors`` (with ``interrupts``, the signal flag) is the shared vocabulary of every
# layer; the front end sits on top.
LAYERS = [
    "errors", "core", "cost", "optimizers", "control", "config", "plant", "sim", "env", "io",
    "viz", "report",
    "api", "cli",
]
TOP_LEVEL = {
    "__init__": "api", "__main__": "cli", "cli": "cli", "errors": "errors", "interrupts": "errors",
    "api": "api",
}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "api"
    head = parts[1]
    if len(parts) == 2 and head in TOP_LEVEL:
        return TOP_LEVEL[head]
    return head


def imports_of(path: Path) -> set[str]:
    """Every ``swarmpc`` module a file imports (relative imports resolved), deferred ones too."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "swarmpc")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            else:
                target = node.module or ""
            if target.split(".")[0] != "swarmpc":
                continue
            for alias in node.names:
                candidate = f"{target}.{alias.name}"
                sub = PACKAGE.parent / Path(*candidate.split("."))
                is_module = sub.with_suffix(".py").exists() or (sub / "__init__.py").exists()
                found.add(candidate if is_module else target)
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and str(node.args[0].value).startswith("swarmpc")
        ):
            found.add(str(node.args[0].value))
    found.discard(module_name(path))
    return found


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}

# Tolerated upward imports and cycles: none. An entry must still exist (when it is fixed,
# delete it here), and the lists are checked to be empty, so a new one is a visible decision.
KNOWN_UPWARD: set[tuple[str, str]] = set()
KNOWN_CYCLES: set[tuple[str, str]] = set()


def test_every_module_belongs_to_a_known_layer() -> None:
    unknown = sorted(m for m in MODULES if layer_of(m) not in LAYERS)
    assert not unknown, f"modules outside the layers {LAYERS}: {unknown}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_downwards(module: str) -> None:
    rank = LAYERS.index(layer_of(module))
    upward = sorted(
        target for target in imports_of(MODULES[module])
        if target != "swarmpc" and LAYERS.index(layer_of(target)) > rank
        and (module, target) not in KNOWN_UPWARD
    )
    assert not upward, f"{module} ({layer_of(module)}) imports a higher layer: {upward}"


def test_no_import_cycles() -> None:
    graph = {
        m: {t for t in imports_of(p) if t in MODULES and t != "swarmpc"
            and (m, t) not in KNOWN_CYCLES}
        for m, p in MODULES.items()
    }
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for module in sorted(graph):
        if module not in state and (cycle := visit(module)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_checker_sees_imports() -> None:
    # Guard against a checker that passes vacuously: a known downward import is found.
    assert "swarmpc.core.model" in imports_of(MODULES["swarmpc.cost.kernel"])


def test_no_exceptions_to_the_layering_are_tolerated() -> None:
    fixed = [
        (module, target)
        for module, target in sorted(KNOWN_UPWARD | KNOWN_CYCLES)
        if module not in MODULES or target not in imports_of(MODULES[module])
    ]
    assert not fixed, f"{fixed} are fixed: remove them from the lists"
    assert KNOWN_UPWARD == set(), f"upward imports tolerated: {sorted(KNOWN_UPWARD)}"
    assert KNOWN_CYCLES == set(), f"import cycles tolerated: {sorted(KNOWN_CYCLES)}"


def test_the_package_keeps_the_shape_of_issue_10() -> None:
    """At most 10 top-level modules, at least 5 subpackages, no source file over 500 lines:
    a module that outgrows that has more than one responsibility (docs/architecture.md)."""
    top = [p for p in PACKAGE.glob("*.py")]
    packages = [p for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()]
    assert len(top) <= 10, sorted(p.name for p in top)
    assert len(packages) >= 5, sorted(p.name for p in packages)
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500
    }
    assert not long, f"modules over 500 lines: {long}"
