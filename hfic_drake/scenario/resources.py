"""Where the package's model files live, and how a Drake parser finds them.

The models (and the scenario files of `diagrams/`) are shipped as package data
(`hfic_drake.models`, mapped onto the top-level `models/` folder by pyproject.toml), so
`package://hfic_drake/...` resolves in an installed wheel, an editable install and a bare
source checkout alike, with nothing fetched at run time.
"""

import re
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


# The shipped files by kind: (folder under diagrams/, its name in messages).
SHIPPED = {"scenario": ("", "scenario"), "sweep": ("sweeps", "sweep")}
_URL = f"package://{PACKAGE_NAME}/"


def shipped(kind: str = "scenario") -> dict[str, Path]:
    """Name -> path of every shipped file of `kind` ("scenario": diagrams/*.yaml and its
    arm folders, e.g. "panda/exp3_cylinder_fast"; "sweep": diagrams/sweeps/*.yaml)."""
    root = diagrams_dir() / SHIPPED[kind][0]
    found = {p.relative_to(root).with_suffix("").as_posix(): p for p in root.glob("*.yaml")}
    if kind == "scenario":  # (the arm folders hold whole scenarios, imperfections/ a preset)
        found.update({p.relative_to(root).with_suffix("").as_posix(): p
                      for p in root.glob("*/*.yaml")
                      if p.parent.name not in (SHIPPED["sweep"][0], "imperfections")})
    return dict(sorted(found.items()))


def resolve_file(name: str, kind: str = "scenario") -> Path:
    """The file that `name` on the command line means: a file of that name if there is one
    (it wins over a shipped file), else the shipped one it names, from any folder:
    `exp3_cylinder_fast`, `panda/exp3_cylinder_fast.yaml`, `diagrams/circle_flat.yaml` or
    `package://hfic_drake/circle_flat.yaml`. Otherwise `Path(name)` (the loader says that
    there is no such file)."""
    if Path(name).exists() or not name:
        return Path(name)
    rest = name[len(_URL):] if name.startswith(_URL) else name
    for prefix in ("diagrams/", f"{SHIPPED[kind][0]}/" if SHIPPED[kind][0] else None):
        if prefix and rest.startswith(prefix):
            rest = rest[len(prefix):]
    rest = rest[:-len(".yaml")] if rest.endswith(".yaml") else rest
    return shipped(kind).get(rest, Path(name))


def description(path: Path) -> str:
    """The first sentence of a shipped file's leading comment (for `hfic list`)."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# ").strip())
    text = " ".join(" ".join(lines).split())
    end = _SENTENCE_END.search(text)
    text = text if end is None else text[:end.start() + 1]
    return text if len(text) <= 110 else text[:text.rfind(" ", 0, 106)] + " ..."


# A full stop that ends a sentence (not the one of "eq. (5)" or "Fig. 3").
_SENTENCE_END = re.compile(r"(?<!\beq)(?<!\bFig)(?<!\bExp)(?<!\bSec)(?<!\bSim)\.(\s|$)")


def register_package(package_map: PackageMap) -> None:
    """Adds `package://hfic_drake` to a Drake package map (idempotent)."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(models_dir()))


def make_parser(plant, scene_graph=None) -> Parser:
    """A Parser for `plant` that resolves `package://hfic_drake/...`."""
    parser = Parser(plant, scene_graph) if scene_graph is not None else Parser(plant)
    register_package(parser.package_map())
    return parser
