"""The public API is typed: ``mypy --strict`` passes on a typed example script that uses it
(``tests/typed_example.py``, which also runs), every public signature is annotated, the
extension's stubs (``tinfit/_core.pyi``) name what the bindings bind, with the parameters the
built extension has, and the type information ships in the wheel (``py.typed`` and the stubs
are package files git does not ignore)."""

from __future__ import annotations

import ast
import inspect
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import tinfit
from tinfit import _core

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "tests" / "typed_example.py"
# Third-party packages tinfit imports (lazily) whose own types are not under test here.
UNCHECKED = ("matplotlib", "distributed", "dask", "trimesh", "scipy", "PIL", "OpenImageIO", "tifffile", "OpenEXR")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    return env


def test_the_example_runs(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLE), str(tmp_path)], capture_output=True, text=True, env=_env(), timeout=300)
    assert r.returncode == 0, r.stderr
    assert "<Tin " in r.stdout and "<Raster 65×65" in r.stdout
    assert (tmp_path / "tin.obj").is_file() and (tmp_path / "tin.ply").is_file()


def test_mypy_strict_passes_on_the_example(tmp_path):
    import mypy  # noqa: F401 — in the test extra: pip install -e ".[test]"

    config = tmp_path / "mypy.ini"
    config.write_text(
        "[mypy]\nstrict = True\n# tinfit's own modules give their types; their insides are not this test's.\nfollow_imports = silent\n"
        f"cache_dir = {tmp_path / 'cache'}\n[mypy-{',' .join(m + '.*' for m in UNCHECKED)}]\nfollow_imports = skip\nignore_missing_imports = True\n"
    )
    env = _env()
    env["MYPYPATH"] = str(REPO)  # this checkout's tinfit, and its _core.pyi beside the extension
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(config), str(EXAMPLE)], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success" in r.stdout


def _public_callables():
    for name in tinfit.__all__:
        obj = getattr(tinfit, name)
        if inspect.isclass(obj) and obj.__module__.startswith("tinfit.") and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if inspect.isfunction(member) and member.__module__.startswith("tinfit."):
                    yield f"{name}.{attr}", member
                elif isinstance(member, property):
                    yield f"{name}.{attr}", member.fget
        elif inspect.isfunction(obj):
            yield name, obj


def test_every_public_signature_is_annotated():
    missing = []
    for name, fn in _public_callables():
        sig = inspect.signature(fn)
        params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")]
        bare = [p.name for p in params if p.annotation is inspect.Parameter.empty and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
        if bare or (sig.return_annotation is inspect.Signature.empty and fn.__name__ != "__init__"):
            missing.append(f"{name}({', '.join(bare)}){'' if sig.return_annotation is not inspect.Signature.empty else ' -> ?'}")
    assert not missing, "public signatures without type hints: " + "; ".join(missing)
    assert {"fit", "read", "write", "features", "delaunay", "Tin.write", "Tin.sample"} <= {n for n, _ in _public_callables()}


def _stub():
    tree = ast.parse((REPO / "tinfit" / "_core.pyi").read_text())
    names, params = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
            if isinstance(node, ast.FunctionDef):
                a = node.args
                params[node.name] = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names, params


def _bindings() -> set[str]:
    """The names the extension's module function adds (``crates/tinfit-py/src/lib.rs``), and
    the ``register`` functions of the other binding files it calls: the source the extension
    is built from, so a stale build does not hide a new binding."""
    src = REPO / "crates" / "tinfit-py" / "src"
    lib = (src / "lib.rs").read_text()
    bodies = [lib[lib.index("#[pymodule]") :]]
    for module in re.findall(r"(\w+)::register\(m\)", bodies[0]):
        text = (src / f"{module}.rs").read_text()
        bodies.append(text[text.index("pub fn register") :])
    body = "\n".join(bodies)
    return set(re.findall(r"wrap_pyfunction!\((\w+)", body)) | set(re.findall(r"add_class::<(\w+)>", body)) | set(re.findall(r'\.add\("(\w+)"', body))


def test_the_stubs_name_what_the_extension_has():
    names, params = _stub()
    bound = _bindings()
    assert names == bound, f"bound in lib.rs, not in tinfit/_core.pyi: {sorted(bound - names)}; in the stubs only: {sorted(names - bound)}"
    built = {n for n in dir(_core) if not n.startswith("__") or n == "__version__"}
    for name, stub_params in params.items():
        if name not in built:  # (an extension built before this binding: nothing to compare)
            continue
        try:
            real = list(inspect.signature(getattr(_core, name)).parameters)
        except (TypeError, ValueError):  # no text signature exposed: nothing to compare
            continue
        assert stub_params == real, f"_core.{name}: the stub's parameters {stub_params}, the extension's {real}"


def test_the_type_information_ships_in_the_wheel():
    for name in ("py.typed", "_core.pyi"):
        assert (REPO / "tinfit" / name).is_file(), name
    # maturin puts every file of the python-packages that git does not ignore into the wheel.
    maturin = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["maturin"]
    assert "tinfit" in maturin["python-packages"] and maturin["module-name"] == "tinfit._core"
    if (REPO / ".git").exists():
        r = subprocess.run(["git", "check-ignore", "tinfit/py.typed", "tinfit/_core.pyi"], cwd=REPO, capture_output=True, text=True)
        assert r.returncode == 1 and not r.stdout, f"git ignores {r.stdout.split()}: maturin would leave them out"
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"file": "LICENSE"} and "MIT License" in (REPO / "LICENSE").read_text()
