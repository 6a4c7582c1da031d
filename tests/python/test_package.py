"""The package itself: one version, written in pyproject.toml; type information shipped."""

import importlib
import importlib.metadata
import subprocess
import sys
import tomllib
from pathlib import Path

import breather

PYPROJECT = Path(__file__).parents[2] / "python" / "pyproject.toml"


def test_the_version_is_the_one_in_pyproject():
    written = tomllib.loads(PYPROJECT.read_text())["project"]["version"]
    assert breather.__version__ == written
    result = subprocess.run([sys.executable, "-m", "breather", "--version"], capture_output=True, text=True, timeout=60)
    assert result.stdout == f"breather {written}\n"


def test_a_source_tree_never_installed_has_an_unknown_version(monkeypatch):
    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", not_installed)
    try:
        assert importlib.reload(breather).__version__ == "0+unknown"
    finally:
        monkeypatch.undo()
        importlib.reload(breather)
    assert breather.__version__ != "0+unknown"


def test_type_information_is_shipped():
    assert (Path(breather.__file__).parent / "py.typed").is_file()
    config = tomllib.loads(PYPROJECT.read_text())
    assert "py.typed" in config["tool"]["setuptools"]["package-data"]["breather"]


def test_the_viewers_page_is_shipped():
    from fnmatch import fnmatch

    from breather.clients import viewer

    shipped = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]["package-data"]["breather.clients"]
    for file, _ in viewer.ASSETS.values():
        assert (Path(viewer.__file__).parent / "web" / file).is_file()
        assert any(fnmatch(f"web/{file}", pattern) for pattern in shipped), f"web/{file} is not package data"
    assert set(viewer.load_assets()) == {file for file, _ in viewer.ASSETS.values()}


def test_the_offline_start_up_is_shipped():
    from fnmatch import fnmatch

    from breather.offline import takes

    shipped = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]["package-data"]["breather.offline"]
    files = sorted(takes.OFFLINE_START_UP.rglob("*.sc"))
    assert files, f"{takes.OFFLINE_START_UP} holds no class file"
    for file in files:
        name = file.relative_to(Path(takes.__file__).parent).as_posix()
        assert any(fnmatch(name, pattern) for pattern in shipped), f"{name} is not package data"
