"""The package's layout is kept true: no import cycle between modules (imports inside functions,
and relative imports, included), no module importing the package facade, the layers in the
order ``tinfit/__init__.py`` writes down, and no library message naming a command-line flag.

Everything is read with ``ast``; nothing is imported (self-contained: no shared tool needed).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "tinfit"
PACKAGE = "tinfit"


def _modules() -> dict[str, Path]:
    """Dotted name -> path of every Python module of the package (packages by __init__.py)."""
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()
# Submodules that are not Python source (the extension and its stubs).
EXTRA = {f"{PACKAGE}.{p.name.split('.')[0]}" for p in ROOT.iterdir() if p.suffix in (".so", ".pyd", ".pyi")}


def _package_of(name: str) -> str:
    """The package a module's relative imports start from."""
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def _imports(name: str) -> list[tuple[int, str, str]]:
    """(line, kind, target) for every import in the module, wherever it is: kind "module" for
    an imported module (``import a.b``, ``from a import b`` when a.b is a module, ``from a.b
    import c``), "facade" for ``import tinfit`` or ``from tinfit import X`` where X is not a
    submodule. Relative imports are resolved against the module's package."""
    tree = ast.parse(MODULES[name].read_text(), filename=str(MODULES[name]))
    known = set(MODULES) | EXTRA
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == PACKAGE:
                    found.append((node.lineno, "facade", PACKAGE))
                elif alias.name.startswith(PACKAGE + "."):
                    found.append((node.lineno, "module", alias.name))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package_of(name).split(".")
                base = base[: len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source != PACKAGE and not source.startswith(PACKAGE + "."):
                continue
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                if sub in known:
                    found.append((node.lineno, "module", sub))
                elif source == PACKAGE:
                    found.append((node.lineno, "facade", f"{PACKAGE}.{alias.name}"))
                else:
                    found.append((node.lineno, "module", source))
    return found


def _graph() -> dict[str, set[str]]:
    """Module -> the modules importing it runs: the imported module and the packages above it
    (their ``__init__`` runs first), less the importer's own packages and the facade."""
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for m in MODULES:
        own = set(_ancestors(m)) | {m}
        for _, kind, target in _imports(m):
            if kind != "module" or target not in MODULES:
                continue
            for t in [*_ancestors(target), target]:
                if t not in own and t != PACKAGE:
                    edges[m].add(t)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def _layers() -> list[str]:
    """The layers in the order the facade's docstring lists them, lowest first: each line of
    its table, ``    name  …`` or ``    name/  …``."""
    doc = ast.get_docstring(ast.parse((ROOT / "__init__.py").read_text())) or ""
    return [m.group(1) for m in re.finditer(r"^    (\w+)/?\s{2,}\S", doc, re.MULTILINE)]


def _layer_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else PACKAGE


def test_every_module_parses_and_the_graph_sees_the_whole_package():
    assert f"{PACKAGE}.cli" in MODULES and f"{PACKAGE}.fitting.fit" in MODULES
    edges = _graph()
    assert sum(map(len, edges.values())) > len(MODULES)  # the scan finds the imports at all


def test_no_import_cycle():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles (imports inside functions count): " + "; ".join(" <-> ".join(c) for c in cycles)


def test_no_module_imports_the_facade():
    bad = [f"{MODULES[m].relative_to(ROOT.parent)}:{line}: {target}" for m in MODULES if m != PACKAGE for line, kind, target in _imports(m) if kind == "facade"]
    assert not bad, "modules importing the package facade (import from the module instead): " + ", ".join(bad)


def test_the_layers_written_down_are_the_layers_of_the_code():
    layers = _layers()
    assert layers[:3] == ["_core", "errors", "validate"] and layers[-1] == "cli", layers
    top = {_layer_of(m) for m in MODULES if m != PACKAGE}
    assert top <= set(layers), f"modules of no layer in tinfit/__init__.py: {sorted(top - set(layers))}"
    rank = {name: k for k, name in enumerate(layers)}
    upward = [
        f"{m} ({_layer_of(m)}) imports {t} ({_layer_of(t)})"
        for m, targets in _graph().items()
        if m != PACKAGE
        for t in targets
        if _layer_of(t) != _layer_of(m) and rank[_layer_of(t)] > rank[_layer_of(m)]
    ]
    assert not upward, "imports against the layers of tinfit/__init__.py: " + "; ".join(sorted(upward))


FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9]*(?:-[a-z0-9]+)*")


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def test_the_library_names_keywords_not_flags():
    """Only the command line speaks in flags (``--tile-size``); the library's messages name the
    keyword (``tile_size``), which the CLI translates."""
    bad = []
    for m, path in MODULES.items():
        if m == f"{PACKAGE}.cli" or m.startswith(f"{PACKAGE}.cli."):
            continue
        tree = ast.parse(path.read_text())
        skip = _docstrings(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip and FLAG.search(node.value):
                bad.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}: {node.value!r}")
    assert not bad, "library strings naming a CLI flag: " + "; ".join(bad)


@pytest.mark.parametrize(
    "source, expect",
    [
        ("import tinfit\n", [("facade", "tinfit")]),
        ("from tinfit import fit\n", [("facade", "tinfit.fit")]),
        ("from tinfit import _core\n", [("module", "tinfit._core")]),
        ("def f():\n    from ..io import raster\n", [("module", "tinfit.io.raster")]),
        ("def f():\n    from .transform import Transform\n", [("module", "tinfit.io.transform")]),
    ],
)
def test_the_scan_resolves_imports(tmp_path, monkeypatch, source, expect):
    # The scanner itself, on a module placed in tinfit.io (relative imports resolve there).
    probe = "tinfit.io._layout_probe"
    fake = tmp_path / "_layout_probe.py"
    fake.write_text(source)
    monkeypatch.setitem(MODULES, probe, fake)
    assert [(kind, target) for _, kind, target in _imports(probe)] == expect


def test_the_cycle_finder_finds_cycles():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
