"""The packages' import rule, checked on the source: ``eegnets`` and ``oognet`` never import
each other or ``system``; ``system`` may import both; ``bcirun`` imports none of the three;
nothing under ``src/`` or ``tests/`` imports ``scripts/`` (neither by name nor by loading a
file from it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("eegnets", "oognet", "system", "bcirun", "scripts")
FORBIDDEN = {
    "eegnets": {"oognet", "system", "scripts"},
    "oognet": {"eegnets", "system", "scripts"},
    "system": {"scripts"},
    "bcirun": {"eegnets", "oognet", "system", "scripts"},
}


def imported_packages(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports (absolute imports; relative imports
    stay inside the package and name none)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def forbidden_imports(package_dir: Path, forbidden: set[str], root: Path = ROOT) -> list[str]:
    """``file: name`` for each forbidden package that a module under ``package_dir`` imports."""
    return [f"{path.relative_to(root)}: {name}"
            for path in sorted(package_dir.rglob("*.py"))
            for name in sorted(imported_packages(path) & forbidden)]


def loads_a_script(path: Path) -> bool:
    """True when ``path`` imports ``scripts`` or loads a module from a file by path
    (``importlib.util.spec_from_file_location``, ``runpy``); running a script as a command
    in a subprocess is not importing it."""
    text = path.read_text(encoding="utf-8")
    return ("scripts" in imported_packages(path) or "runpy" in imported_packages(path)
            or "spec_from_file_location(" in text)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_a_package_imports_only_what_the_layout_allows(package: str) -> None:
    assert (ROOT / "src" / package).is_dir()
    assert forbidden_imports(ROOT / "src" / package, FORBIDDEN[package]) == []


def test_tests_never_load_the_scripts() -> None:
    here = Path(__file__).resolve()
    offenders = [str(path.relative_to(ROOT)) for path in sorted((ROOT / "tests").rglob("*.py"))
                 if path.resolve() != here and loads_a_script(path)]
    assert offenders == []


def test_the_checks_find_what_they_look_for(tmp_path: Path) -> None:
    """The walkers are not blind: a forbidden absolute import is reported (at module level and
    inside a function), a relative import and an allowed package are not; a test that loads a
    script by its path is found."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("import numpy\nfrom . import b\nfrom oognet.model import x\n")
    (pkg / "b.py").write_text("def f():\n    import eegnets.io as io\n    return io\n")
    assert imported_packages(pkg / "a.py") == {"numpy", "oognet"}
    assert forbidden_imports(pkg, {"oognet", "eegnets"}, root=tmp_path) == [
        "pkg/a.py: oognet", "pkg/b.py: eegnets"]
    (pkg / "test_c.py").write_text(
        "import importlib.util\nspec = importlib.util.spec_from_file_location('t', 'x.py')\n")
    assert loads_a_script(pkg / "test_c.py") and not loads_a_script(pkg / "a.py")
