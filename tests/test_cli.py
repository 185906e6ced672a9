"""The console script: every command's --help, the main job, JSON output and clean errors."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

import carote
from carote.cli import build_parser, main

PUBLIC_MODULES = [
    "carote.vision",
    "carote",
    "carote.errors",
    "carote.robots",
    "carote.kinematics",
    "carote.redundancy",
    "carote.control",
    "carote.dynamics",
]


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_every_public_name_imports(module_name: str) -> None:
    module = importlib.import_module(module_name)
    assert module.__all__, module_name
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{module_name}.{name}"


def _commands() -> list[list[str]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return [[]] + [[name] for name in sub.choices]  # type: ignore[union-attr]


@pytest.mark.parametrize("command", _commands(), ids=lambda c: " ".join(c) or "carote")
def test_help(command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main([*command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: carote" in capsys.readouterr().out


def test_console_script_runs_the_main_job() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "carote.cli", "info", "youbot"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "arm_joint_5" in result.stdout
    assert "manipulability w (position rows)" in result.stdout


def test_info_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "youbot", "--json", "--base", "unicycle"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_u"] == 7
    assert summary["home"]["manipulability_position"] > 0.1
    assert len(summary["home"]["jacobian_singular_values"]) == 6


def test_info_from_urdf(capsys: pytest.CaptureFixture[str]) -> None:
    from carote.robots import youbot_urdf_path

    assert main(["info", "--urdf", youbot_urdf_path(), "--ee-frame", "ee", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 8


def test_info_bad_input_is_a_clean_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "r2d2"]) == 2
    assert "built-in robots are: youbot" in capsys.readouterr().err
    assert main(["info", "--urdf", "/missing.urdf"]) == 2
    assert "cannot read URDF" in capsys.readouterr().err


def test_version() -> None:
    assert carote.__version__
