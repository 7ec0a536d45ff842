"""The package's rooms: every import (top level or inside a function) goes down the layers,
none closes a cycle, and no module imports the package root."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "fricjam"
#: bottom to top; a module may import its own layer and those below it
LAYERS = ("_version", "_jit", "_progress", "core", "dem", "analysis", "io", "studies", "viz", "cli")
#: the package root and ``python -m fricjam`` sit above every layer
TOP = ("fricjam", "fricjam.__main__")


def modules(package=PACKAGE):
    """Dotted module name -> path for every module of the package."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = ("fricjam",) + path.relative_to(package).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name, path, known):
    """The fricjam modules that ``name`` imports anywhere in its source, as (target, line)."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "fricjam"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "fricjam":
                continue
            for a in node.names:  # "from pkg import mod" imports the module pkg.mod
                target = f"{module}.{a.name}"
                found.append((target if target in known else module, node.lineno))
    return found


def layer(name):
    if name in TOP:
        return len(LAYERS)
    return LAYERS.index(name.split(".")[1])


def graph(package=PACKAGE):
    known = modules(package)
    return {name: imports(name, path, known) for name, path in known.items()}, known


def violations(package=PACKAGE):
    """(upward imports, imports of the package root, cycles) of the package's import graph."""
    edges, known = graph(package)
    upward, root = [], []
    for name, targets in edges.items():
        for target, line in targets:
            if target == "fricjam" and name not in TOP:
                root.append(f"{name}:{line}")
            elif target in known and layer(target) > layer(name):
                upward.append(f"{name}:{line} -> {target}")
    cycles, state = [], {}

    def visit(node, stack):  # depth-first search; a grey node met again closes a cycle
        state[node] = "grey"
        for target, _ in edges.get(node, ()):
            if target == node or target not in known:
                continue
            if state.get(target) == "grey":
                cycles.append(" -> ".join(stack[stack.index(target):] + [target]))
            elif target not in state:
                visit(target, stack + [target])
        state[node] = "black"

    for name in sorted(edges):
        if name not in state:
            visit(name, [name])
    return upward, root, cycles


def test_every_module_has_a_layer():
    assert all(name in TOP or name.split(".")[1] in LAYERS for name in modules())


def test_imports_go_down_without_cycles():
    upward, root, cycles = violations()
    assert upward == [], "imports up the layers"
    assert root == [], "imports of the package root from inside"
    assert cycles == [], "import cycles"


@pytest.mark.parametrize("case", ["upward", "cycle", "root"])
def test_the_walk_finds_each_kind_of_violation(tmp_path, case):
    """The checker itself, on a small package built to break one rule."""
    pkg = tmp_path / "fricjam"
    for sub in ("core", "analysis"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    body = {"upward": ("def f():\n    from ..analysis import b\n", ""),
            "cycle": ("from .c import x\n", ""),
            "root": ("from .. import something\n", "")}[case]
    (pkg / "core" / "a.py").write_text(body[0])
    (pkg / "core" / "c.py").write_text("from . import a\n" if case == "cycle" else "")
    (pkg / "analysis" / "b.py").write_text("import numpy\n")
    upward, root, cycles = violations(pkg)
    assert (bool(upward), bool(cycles), bool(root)) == (case == "upward", case == "cycle", case == "root")
