"""Lean dependencies (issue #15 item 6): x3dtrace requires only what its code imports,
every package the code imports is declared, matplotlib is an extra, and the version
is written once (x3dtrace/_version.py; pyproject.toml reads it).

What the code imports comes from the source (every ``import`` statement in x3dtrace/,
at the top of a module or inside a function), and import names are matched to
distributions by their installed metadata (``packages_distributions``), with a table
for the ones not installed here.
"""

import ast
import functools
import importlib.metadata
import re
import sys

import pytest

import x3dtrace
from tests.conftest import ROOT

tomllib = pytest.importorskip("tomllib")          # Python >= 3.11

PACKAGE = ROOT / "x3dtrace"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
#: Distribution → import names, for a distribution not installed here.
KNOWN_IMPORTS = {"pillow": {"PIL"}, "fonttools": {"fontTools"},
                 "mapbox-earcut": {"mapbox_earcut"}, "embreex": {"embreex"},
                 "imageio-ffmpeg": {"imageio_ffmpeg"}, "openexr": {"OpenEXR"}}


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def parse(requirement: str) -> tuple[str, set[str], str | None]:
    """(distribution, its extras asked for, the extra of ours it belongs to or None)."""
    match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:\[([^\]]*)\])?", requirement)
    extras = {e.strip() for e in (match.group(2) or "").split(",") if e.strip()}
    ours = re.search(r"""extra\s*==\s*["']([^"']+)["']""", requirement)
    return normalise(match.group(1)), extras, ours.group(1) if ours else None


@functools.cache
def imported_modules() -> frozenset[str]:
    """Top-level names of every absolute import in x3dtrace/, outside the standard library."""
    names = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return frozenset(n for n in names if n not in sys.stdlib_module_names and n != "x3dtrace")


@functools.cache
def installed_modules() -> dict[str, set[str]]:
    """Distribution (normalised) → the top-level modules it installed."""
    provides: dict[str, set[str]] = {}
    for module, dists in importlib.metadata.packages_distributions().items():
        for dist in dists:
            provides.setdefault(normalise(dist), set()).add(module)
    return provides


def import_names(distribution: str) -> set[str]:
    """The top-level modules a distribution provides (installed metadata, else the table)."""
    provided = installed_modules().get(distribution, set())
    # both: installed metadata can miss a compiled module (OpenEXR's wheel maps to Imath only)
    return provided | KNOWN_IMPORTS.get(distribution, {distribution.replace("-", "_")})


def extra_distributions(distribution: str, extras: set[str]) -> set[str]:
    """The distributions ``distribution[extras]`` adds (dask[distributed] → distributed)."""
    try:
        requires = importlib.metadata.requires(distribution) or []
    except importlib.metadata.PackageNotFoundError:
        return set()
    return {parse(r)[0] for r in requires if parse(r)[2] in extras}


def hard_requirements(requirements) -> list[str]:
    return [parse(r)[0] for r in requirements if parse(r)[2] is None]


def test_the_installed_version_is_the_packages():
    assert importlib.metadata.version("x3dtrace") == x3dtrace.__version__


def test_the_version_is_written_once():
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "x3dtrace._version.__version__"}
    # The only other place: no module of x3dtrace spells the version out.
    version = re.escape(x3dtrace.__version__)
    spelled = [p.relative_to(ROOT).as_posix() for p in PACKAGE.rglob("*.py")
               if re.search(rf"""["']{version}["']""", p.read_text())]
    assert spelled == ["x3dtrace/_version.py"]


@pytest.mark.parametrize("source", ["pyproject.toml", "installed metadata"])
def test_every_hard_dependency_is_imported_by_the_code(source):
    if source == "pyproject.toml":
        required = hard_requirements(PYPROJECT["project"]["dependencies"])
    else:
        required = hard_requirements(importlib.metadata.requires("x3dtrace") or [])
    imported = imported_modules()
    unused = sorted(d for d in required if not import_names(d) & imported)
    assert unused == [], (f"{source} requires {unused}, which nothing in x3dtrace/ imports: "
                          "move them to an extra (the tests' go in 'test')")
    assert "matplotlib" not in required and "trimesh" not in required


def test_every_package_the_code_imports_is_declared():
    """A hard dependency or one of the extras (an optional engine imported on first use)."""
    project = PYPROJECT["project"]
    declared = set()
    for requirement in project["dependencies"] + [
            r for extra in project["optional-dependencies"].values() for r in extra]:
        name, extras, _ = parse(requirement)
        declared |= {name} | extra_distributions(name, extras)
    provided = set().union(*(import_names(d) for d in declared))
    undeclared = sorted(imported_modules() - provided)
    assert undeclared == [], (f"x3dtrace/ imports {undeclared}, which pyproject.toml does "
                              "not declare: add each to [project] dependencies or to an "
                              "extra in [project.optional-dependencies]")


def test_the_extras():
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert [parse(r)[0] for r in extras["chart"]] == ["matplotlib"]
    assert "trimesh" in [parse(r)[0] for r in extras["test"]]          # tests/features use it
    assert "matplotlib" not in [parse(r)[0] for r in extras["test"]]   # no test needs it


def test_the_pytest_plugin_entry_point():
    project = PYPROJECT["project"]
    assert project["entry-points"]["pytest11"] == {"x3dtrace": "x3dtrace.pytest_plugin"}
    installed = {ep.name: ep.value for ep in importlib.metadata.entry_points(group="pytest11")}
    assert installed.get("x3dtrace") == "x3dtrace.pytest_plugin", (
        "the installed metadata predates the plugin: pip install -e . --no-deps")


def test_the_licence():
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the x3dtrace authors" in text
    assert "x3dtrace/fonts/LICENSE_DEJAVU" in text
