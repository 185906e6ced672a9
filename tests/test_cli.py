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
    "carote.teleop",
    "carote.sim",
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
    """Every command path of the parser tree (``[]``, ``["info"]``, ``["vo", "triplet"]``, ...)."""
    import argparse

    def walk(parser: argparse.ArgumentParser, prefix: list[str]) -> list[list[str]]:
        paths = [prefix]
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    paths.extend(walk(child, [*prefix, name]))
        return paths

    return walk(build_parser(), [])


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


def test_vo_triplet_on_rendered_images(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    """The image pipeline: rendered chessboard views, corner detection, hard-constrained triplet."""
    import cv2
    import numpy as np

    from carote.vision import rotation_error_deg
    from carote.vision.synthetic import chessboard_sequence, relative_pose, render_chessboard

    views = chessboard_sequence(pixel_noise=0.0, seed=3)
    chosen = (4, 12, 21)
    paths = []
    for index in chosen:
        path = tmp_path / f"view{index:02d}.png"
        cv2.imwrite(str(path), render_chessboard(views, index, seed=index))
        paths.append(str(path))
    camera = tmp_path / "camera.yml"
    storage = cv2.FileStorage(str(camera), cv2.FILE_STORAGE_WRITE)
    storage.write("camera_matrix", views.camera.K)
    storage.write("distortion_coefficients", np.zeros((1, 5)))
    storage.release()
    assert main(["vo", "triplet", *paths, "--camera", str(camera), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    R12, _ = relative_pose(views.views[chosen[0]], views.views[chosen[1]])
    assert rotation_error_deg(np.array(data["pairs"]["12"]["R"]), R12) < 1.0
    assert data["e_c"] < 1e-20
    assert main(["vo", "sequence", str(tmp_path), "--camera", str(camera), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 1
    missing = str(tmp_path / "missing.png")
    assert main(["vo", "triplet", *paths[:2], missing, "--camera", str(camera)]) == 2
    assert "missing.png" in capsys.readouterr().err
    assert main(["vo", "triplet", *paths, "--camera", str(tmp_path / "nope.yml")]) == 2
    assert "nope.yml" in capsys.readouterr().err


def test_experiment_vo_and_report(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    assert main(["experiment", "vo", "--figure", "5.4", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["e_c_reduction_orders_min"] > 2.0
    assert (tmp_path / "fig5.4" / "fig5.4.png").stat().st_size > 10_000
    assert (tmp_path / "fig5.4" / "raw" / "errors.npz").exists()
    cached = sorted((tmp_path / "fig5.4" / "raw").glob("*.json"))
    assert len(cached) == 16  # 8 triplets x (unconstrained, hard): a rerun resumes from these
    assert main(["report", "vo", "--out", str(tmp_path)]) == 0
    page = (tmp_path / "report_vo.html").read_text()
    assert "Figure 5.4" in page
    assert "holds" in page
