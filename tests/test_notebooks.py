"""The notebooks: each runs top to bottom in test mode with a real kernel, and each is
committed with its outputs cleared."""

import ast
import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest

import hfic_drake

try:
    import nbclient
    import nbformat
except ImportError as e:  # Only outside CI may the notebook runner be missing.
    if os.environ.get("CI"):
        raise
    pytest.skip(f"{e.name} is not installed: pip install -e '.[notebooks]'",
                allow_module_level=True)

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))
# The package modules a notebook may import besides the names of `hfic_drake` itself (its
# public API, `hfic_drake.__all__`).
PUBLIC_MODULES = {"hfic_drake", "hfic_drake.analysis.metrics", "hfic_drake.analysis.sweep_figures",
                  "hfic_drake.studies.catalog", "hfic_drake.studies.figures",
                  "hfic_drake.studies.robustness", "hfic_drake.systems.visualization"}
KERNEL = "hfic-test-python"


def test_notebooks_are_shipped():
    assert {p.stem for p in NOTEBOOKS} >= {
        "01_quickstart", "02_hybrid_vs_conventional", "03_tuning", "04_gain_sweep",
        "05_robustness"}


@pytest.fixture
def kernel_of_this_python(tmp_path, monkeypatch):
    """A kernelspec that runs this interpreter (the venv), whatever else is installed."""
    spec = tmp_path / "jupyter" / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "hfic test", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    return KERNEL


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_in_test_mode(path, tmp_path, monkeypatch, kernel_of_this_python):
    monkeypatch.setenv("HFIC_NOTEBOOK_TEST", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    work = tmp_path / "work"  # the notebook's working folder: what it writes stays here
    work.mkdir()
    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=120, kernel_name=kernel_of_this_python,
                                     resources={"metadata": {"path": str(work)}})
    client.execute()
    errors = [output for cell in notebook.cells for output in cell.get("outputs", [])
              if output.get("output_type") == "error"]
    assert errors == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_clean(path):
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert notebook.cells[0] is code[0]
    assert 'TEST_MODE = os.environ.get("HFIC_NOTEBOOK_TEST") == "1"' in code[0].source
    for i, cell in enumerate(code):
        assert cell.outputs == [], f"code cell {i} has outputs: clear them before committing"
        assert cell.execution_count is None, f"code cell {i} has an execution count"
    assert "widgets" not in notebook.metadata


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_uses_only_the_public_api(path):
    notebook = nbformat.read(path, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type != "code":
            continue
        for node in ast.walk(ast.parse(cell.source)):
            if isinstance(node, ast.ImportFrom) and node.module == "hfic_drake":
                names = {alias.name for alias in node.names}
                assert names <= set(hfic_drake.__all__), \
                    f"{path.name} imports {names - set(hfic_drake.__all__)} from hfic_drake"
                continue
            if isinstance(node, ast.ImportFrom) and node.module.startswith("hfic_drake"):
                # `from hfic_drake.studies import robustness` imports the module
                # hfic_drake.studies.robustness
                package = importlib.util.find_spec(node.module).submodule_search_locations
                modules = {f"{node.module}.{a.name}" if package and importlib.util.find_spec(
                    f"{node.module}.{a.name}") else node.module for a in node.names}
            elif isinstance(node, ast.Import):
                modules = {a.name for a in node.names if a.name.startswith("hfic_drake")}
            else:
                continue
            assert modules <= PUBLIC_MODULES, f"{path.name} imports {modules - PUBLIC_MODULES}"
