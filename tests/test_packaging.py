"""pyproject.toml ships every package of the repository under the one namespace ``grainmech``.

The packages are listed explicitly (the folders are mapped with ``package-dir``), so a new
subpackage that is not listed would be silently missing from a wheel; this test lists the
folders that hold Python modules and compares them with pyproject.toml.
"""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _config():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _folder(package: str, package_dir: dict) -> Path:
    # the longest mapped prefix decides the folder (grainmech.runtime.scenes -> runtime/scenes)
    parts = package.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        if prefix in package_dir:
            return ROOT / package_dir[prefix] / Path(*parts[n:])
    raise AssertionError(f"{package} is not under a mapped folder")


def test_every_folder_with_python_modules_is_a_listed_package():
    cfg = _config()
    listed = {_folder(p, cfg["package-dir"]).resolve() for p in cfg["packages"]}
    roots = [ROOT / d for d in cfg["package-dir"].values()]
    found = set()
    for root in roots:
        for py in root.rglob("*.py"):
            if "__pycache__" not in py.parts and not py.name.endswith(".tmpl.py"):
                found.add(py.parent.resolve())
    missing = sorted(str(f.relative_to(ROOT)) for f in found - listed)
    assert not missing, f"folders with modules that pyproject.toml does not ship: {missing}"


def test_every_listed_package_exists_and_data_folders_are_declared():
    cfg = _config()
    for p in cfg["packages"]:
        assert _folder(p, cfg["package-dir"]).is_dir(), p
    for p, patterns in cfg["package-data"].items():
        assert p in cfg["packages"], f"package-data for {p}, which is not a listed package"
        folder = _folder(p, cfg["package-dir"])
        assert any(any(folder.glob(pat)) for pat in patterns), f"{p}: no file matches {patterns}"


def test_nothing_generic_is_installed_at_the_top_level():
    cfg = _config()
    assert {p.split(".")[0] for p in cfg["packages"]} == {"grainmech"}


def test_the_distribution_names_its_license_file_urls_and_classifiers():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
    assert project["urls"]["Paper"] == "https://doi.org/10.2140/memocs.2015.3.285"   # the paper's DOI as printed
    assert "Topic :: Scientific/Engineering :: Physics" in project["classifiers"]
