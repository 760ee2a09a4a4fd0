"""Release hygiene: the build configuration says what the build does, without deprecated forms."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_license_is_an_spdx_expression_not_a_table():
    assert CONFIG["project"]["license"] == "MIT"
    [requirement] = [r for r in CONFIG["build-system"]["requires"] if r.startswith("setuptools")]
    assert requirement == "setuptools>=77"          # the first setuptools that reads PEP 639 strings


def test_every_folder_python_can_import_under_aop_is_a_listed_package():
    tool = CONFIG["tool"]["setuptools"]
    listed = set(tool["packages"])
    for package, folder in tool["package-dir"].items():
        for path in [ROOT / folder, *(ROOT / folder).rglob("*")]:
            if path.is_dir() and path.name != "__pycache__" and not path.name.endswith(".egg-info"):
                assert ".".join([package, *path.relative_to(ROOT / folder).parts]) in listed, path
    assert tool["package-data"]["aop.scenario.bundled"] == ["*.toml"]


def test_the_source_distribution_carries_docs_examples_and_benchmarks():
    lines = (ROOT / "MANIFEST.in").read_text(encoding="utf-8").splitlines()
    for folder in ("docs", "examples", "benchmarks"):
        assert f"graft {folder}" in lines and (ROOT / folder).is_dir()
