"""The core imports nothing outside the standard library, and ships its type information."""

from __future__ import annotations

from pathlib import Path

import pytest

import robustpid
from helpers import modules_loaded_by, third_party


def test_import_robustpid_loads_no_third_party_module() -> None:
    loaded = modules_loaded_by("import robustpid")
    assert third_party(loaded) == []
    assert "robustpid" in loaded


def test_the_cli_parser_loads_no_third_party_module() -> None:
    # every command builds the whole parser: `robustpid loop-check` must not pay for numpy
    loaded = modules_loaded_by("from robustpid.cli import build_parser; build_parser()")
    assert third_party(loaded) == []


def test_every_tuning_name_resolves_from_the_package() -> None:
    pytest.importorskip("numpy")
    import robustpid.tuning as tuning

    for name in tuning.__all__:
        assert getattr(tuning, name) is getattr(
            __import__(f"robustpid.tuning.{tuning._EXPORTS[name]}", fromlist=[name]), name
        )
    assert set(tuning.__all__) == set(tuning._EXPORTS) <= set(dir(tuning))
    with pytest.raises(AttributeError):
        tuning.no_such_name  # noqa: B018


def test_py_typed_marker_is_shipped() -> None:
    assert (Path(robustpid.__file__).parent / "py.typed").exists()


def test_public_names_are_documented() -> None:
    for name in robustpid.__all__:
        obj = getattr(robustpid, name)
        if callable(obj):
            assert obj.__doc__, name


@pytest.mark.parametrize(
    "module",
    [
        "robustpid.cascade",
        "robustpid.controllers",
        "robustpid.plants",
        "robustpid.realtime",
        "robustpid.demo",
    ],
)
def test_standard_library_layers_load_no_third_party_module(module: str) -> None:
    assert third_party(modules_loaded_by(f"import {module}")) == []


def test_the_version_is_written_in_one_place() -> None:
    # pyproject.toml takes it from robustpid.__version__ (tomllib is not in Python 3.10)
    text = (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    project = text.split("[project]", 1)[1].split("\n[", 1)[0]
    assert 'dynamic = ["version"]' in project
    assert not any(line.startswith("version") for line in project.splitlines())
    assert 'version = { attr = "robustpid.__version__" }' in text
    assert robustpid.__version__.count(".") == 2
