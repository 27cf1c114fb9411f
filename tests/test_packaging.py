"""The core imports nothing outside the standard library, and ships its type information."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import robustpid


def test_import_robustpid_loads_no_third_party_module() -> None:
    code = (
        "import sys, json; before = set(sys.modules); import robustpid; "
        "print(json.dumps(sorted(set(sys.modules) - before)))"
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", code], capture_output=True, text=True, check=True
    )
    loaded = json.loads(out.stdout)
    third_party = [
        m
        for m in loaded
        if m.split(".")[0] not in sys.stdlib_module_names and m.split(".")[0] != "robustpid"
    ]
    assert third_party == []
    assert "robustpid" in loaded


def test_the_cli_parser_loads_no_third_party_module() -> None:
    # every command builds the whole parser: `robustpid loop-check` must not pay for numpy
    code = (
        "import sys, json; before = set(sys.modules); from robustpid.cli import build_parser; "
        "build_parser(); print(json.dumps(sorted(set(sys.modules) - before)))"
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", code], capture_output=True, text=True, check=True
    )
    loaded = json.loads(out.stdout)
    third = [m for m in loaded if m.split(".")[0] not in sys.stdlib_module_names | {"robustpid"}]
    assert third == []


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
        "robustpid.vehicles",
        "robustpid.realtime",
        "robustpid.demo",
    ],
)
def test_standard_library_layers_load_no_third_party_module(module: str) -> None:
    code = (
        f"import sys, json; before = set(sys.modules); import {module}; "
        "print(json.dumps(sorted(set(sys.modules) - before)))"
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", code], capture_output=True, text=True, check=True
    )
    loaded = json.loads(out.stdout)
    third = [m for m in loaded if m.split(".")[0] not in sys.stdlib_module_names | {"robustpid"}]
    assert third == []
