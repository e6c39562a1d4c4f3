"""The package is a strict stack (docs/architecture.md): a module imports only from its own
package or the packages below it, lazy imports included, and no modules import each other in
a cycle; every package says its one responsibility."""

import ast
import importlib
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "hfic_drake"
# Lowest first; drivers and runs stand side by side (neither imports the other).
STACK = [["scenario"], ["model"], ["control"], ["systems"], ["station"], ["analysis"],
         ["drivers", "runs"], ["studies"], [""]]
LEVEL = {package: level for level, packages in enumerate(STACK) for package in packages}


def _modules() -> dict[str, Path]:
    modules = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LEVEL) else ""


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the package modules it imports (a `from package import module` names the
    module)."""
    edges = {}
    for name, path in modules.items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        edges[name] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[:len(here) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                elif node.module and node.module.startswith("hfic_drake"):
                    target = node.module
                else:
                    continue
                named = {f"{target}.{a.name}" for a in node.names} & modules.keys()
                edges[name] |= (named or {target}) & modules.keys() - {name}
            elif isinstance(node, ast.Import):
                edges[name] |= {a.name for a in node.names} & modules.keys() - {name}
    return edges


def test_no_import_runs_up_the_stack():
    modules = _modules()
    upward = sorted(f"{a} -> {b}" for a, targets in _imports(modules).items() for b in targets
                    if _package(a) and LEVEL[_package(b)] > LEVEL[_package(a)]
                    or (_package(a) and _package(b) and _package(a) != _package(b)
                        and LEVEL[_package(b)] == LEVEL[_package(a)]))
    assert not upward, upward


def test_no_modules_import_each_other_in_a_cycle():
    edges = _imports(_modules())
    state, cycles = {}, []

    def visit(module, path):
        state[module] = "open"
        for target in edges[module]:
            if state.get(target) == "open":
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target, path + [target])
        state[module] = "done"

    for module in edges:
        if module not in state:
            visit(module, [module])
    assert not cycles, cycles


@pytest.mark.parametrize("package", [p for level in STACK for p in level if p])
def test_every_package_says_its_responsibility(package):
    assert (ROOT / package / "__init__.py").exists()
    doc = importlib.import_module(f"hfic_drake.{package}").__doc__
    assert doc and len(doc.split()) >= 8, f"hfic_drake.{package} has no one-line responsibility"


def test_the_check_sees_an_upward_import(tmp_path, monkeypatch):
    """The walk is not blind: a scenario module that imports the builder is reported."""
    fake = tmp_path / "hfic_drake"
    for package in ("scenario", "station"):
        (fake / package).mkdir(parents=True)
        (fake / package / "__init__.py").write_text("")
    (fake / "scenario" / "schema.py").write_text("from ..station.builder import x\n")
    (fake / "station" / "builder.py").write_text("from ..scenario import schema\n")
    monkeypatch.setattr(__import__(__name__), "ROOT", fake)
    modules = _modules()
    edges = _imports(modules)
    assert edges["hfic_drake.scenario.schema"] == {"hfic_drake.station.builder"}
    assert edges["hfic_drake.station.builder"] == {"hfic_drake.scenario.schema"}


def test_every_package_is_installed():
    """pyproject lists every subpackage: an editable install finds them anyway, a wheel
    would ship without the unlisted ones."""
    pyproject = tomllib.loads((ROOT.parent / "pyproject.toml").read_text())
    listed = set(pyproject["tool"]["setuptools"]["packages"])
    packages = {".".join(p.parent.relative_to(ROOT.parent).parts)
                for p in ROOT.rglob("__init__.py")}
    assert packages <= listed, sorted(packages - listed)

