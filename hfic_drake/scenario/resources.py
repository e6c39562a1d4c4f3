"""Where the package's model files live, and how a Drake parser finds them.

The models (and the scenario files of `diagrams/`) are shipped as package data
(`hfic_drake.models`, mapped onto the top-level `models/` folder by pyproject.toml), so
`package://hfic_drake/...` resolves in an installed wheel, an editable install and a bare
source checkout alike, with nothing fetched at run time.
"""

from importlib import resources
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

PACKAGE_NAME = "hfic_drake"


def _data_dir(name: str) -> Path:
    try:
        return Path(str(resources.files(f"hfic_drake.{name}")))
    except ModuleNotFoundError:  # A source checkout imported from its own folder.
        return Path(__file__).resolve().parents[2] / name


def models_dir() -> Path:
    """Returns the folder that holds `package.xml` and the model files."""
    root = _data_dir("models")
    if not (root / "package.xml").exists():
        raise FileNotFoundError(f"hfic_drake model files are missing: no package.xml in {root}")
    return root


def diagrams_dir() -> Path:
    """Returns the folder of the shipped scenario files."""
    return _data_dir("diagrams")


def register_package(package_map: PackageMap) -> None:
    """Adds `package://hfic_drake` to a Drake package map (idempotent)."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(models_dir()))


def make_parser(plant, scene_graph=None) -> Parser:
    """A Parser for `plant` that resolves `package://hfic_drake/...`."""
    parser = Parser(plant, scene_graph) if scene_graph is not None else Parser(plant)
    register_package(parser.package_map())
    return parser
