"""Claim-by-claim verdicts of the chapter-3 report."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import pytest

from carote.errors import ResultFileError
from carote.experiments._io import write_json
from carote.experiments.orbit_scenarios import CLAIMS, SCENARIOS
from carote.experiments.report_orbit import (
    STATISTICS,
    orbit_checks,
    orbit_verdicts,
    render_orbit_report,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "orbit_controller.md"

GOOD: dict[str, Any] = {
    "scenario": "fig3.3",
    "thesis_claim": "transverse orbit",
    "rcm_error_max_m": 0.0012,
    "rcm_error_rms_m": 0.0006,
    "tip_error_final_m": 0.003,
    "convergence_time_s": 2.2,
    "joint_limit_violations": 0,
    "velocity_limit_violations": 0,
    "min_clearance_m": None,
    "manipulability_start": 0.686,
    "manipulability_end": 0.806,
}


def _holds(summary: dict[str, Any]) -> dict[str, bool]:
    return {
        check.split(":")[0].split(" (")[0]: holds for check, _, holds in orbit_verdicts(summary)
    }


def test_a_good_run_holds_everywhere() -> None:
    verdicts = orbit_verdicts(GOOD)
    assert len(verdicts) == 5
    assert all(holds for _, _, holds in verdicts)


def test_each_check_can_fail_on_its_own() -> None:
    failures = {
        "convergence_time_s": (None, "converges"),
        "joint_limit_violations": (3, "joint and velocity limits respected"),
        "rcm_error_max_m": (0.02, "camera on target"),
        "tip_error_final_m": (0.0166, "final tip error <= 5 mm"),
        "manipulability_end": (0.5, "manipulability kept high"),
    }
    for key, (value, check) in failures.items():
        verdicts = _holds({**GOOD, key: value})
        assert not verdicts[check], key
        assert sum(not holds for holds in verdicts.values()) == 1, key


def test_obstacle_and_noise_scenarios_get_their_own_checks() -> None:
    assert {"obstacle", "noise"} <= set(SCENARIOS)  # the report's special cases are real scenarios
    obstacle = _holds({**GOOD, "scenario": "obstacle", "min_clearance_m": -0.01})
    assert not obstacle["collision avoidance"]
    assert _holds({**GOOD, "scenario": "obstacle", "min_clearance_m": 0.12})["collision avoidance"]
    # Under noise a single 12 mm spike is tolerated when the RMS stays below 1 cm.
    noisy = {**GOOD, "scenario": "noise", "rcm_error_max_m": 0.0127, "rcm_error_rms_m": 0.0029}
    assert all(_holds(noisy).values())
    assert not all(_holds({**noisy, "rcm_error_rms_m": 0.02}).values())


def test_report_page_shows_the_verdicts(tmp_path) -> None:  # type: ignore[no-untyped-def]
    write_json(tmp_path / "orbit_fig3.3" / "summary.json", GOOD)
    write_json(
        tmp_path / "orbit_delay" / "summary.json",
        {**GOOD, "scenario": "delay", "joint_limit_violations": 6},
    )
    page = render_orbit_report(tmp_path).read_text()
    assert page.count("<b>does not hold</b>") == 1
    assert page.count("<td>holds</td>") == 9


def test_report_page_has_a_section_for_every_builtin_scenario(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Good numbers for every registered scenario: each gets its heading and thesis claim, and
    its five common checks plus the clearance check (a clearance is reported) all hold."""
    names = sorted(SCENARIOS)
    for name in names:
        summary = {**GOOD, "scenario": name, "thesis_claim": CLAIMS[name], "min_clearance_m": 0.1}
        write_json(tmp_path / f"orbit_{name}" / "summary.json", summary)
    page = render_orbit_report(tmp_path).read_text()
    for name in names:
        claim = html.escape(CLAIMS[name])
        assert page.count(f"<h2>{html.escape(name)}</h2><p><b>Thesis:</b> {claim}</p>") == 1, name
    assert "does not hold" not in page
    assert page.count("<td>holds</td>") == 6 * len(names)


def test_every_check_names_one_statistic_and_the_docs_list_them() -> None:
    sweep = {
        "manipulability_sweep_start": 0.7,
        "manipulability_sweep_end": 0.6,
        "rcm_error_max_during_sweep_m": 0.001,
        "swept_parameter": "self_collision_threshold_m",
        "self_distance_sweep_start_m": 0.3,
        "self_distance_sweep_end_m": 0.5,
    }
    kinds = set()
    for name in ("fig3.3", "noise", "obstacle"):
        for verdict in orbit_checks({**GOOD, **sweep, "scenario": name, "min_clearance_m": 0.1}):
            assert verdict.kind in STATISTICS, verdict
            kinds.add(verdict.kind)
    assert kinds == set(STATISTICS)  # every rule is used
    # The camera-on-target claim is a bound everywhere but under noise, where it is stability.
    claims = ("camera on target", "stable under noise")
    bound = {v.kind for v in orbit_checks(GOOD) if v.check.startswith(claims)}
    noisy = {
        v.kind for v in orbit_checks({**GOOD, "scenario": "noise"}) if v.check.startswith(claims)
    }
    assert (bound, noisy) == ({"bound"}, {"stability"})
    page = DOC.read_text()
    for kind, rule in STATISTICS.items():
        assert f"| {kind} | {rule} |" in page


def test_report_orders_scenarios_naturally(tmp_path) -> None:  # type: ignore[no-untyped-def]
    for name in ("fig3.10", "fig3.3", "fig3.9b", "noise"):
        write_json(tmp_path / f"orbit_{name}" / "summary.json", {**GOOD, "scenario": name})
    page = render_orbit_report(tmp_path).read_text()
    positions = [
        page.index(f"<h2>{name}</h2>") for name in ("fig3.3", "fig3.9b", "fig3.10", "noise")
    ]
    assert positions == sorted(positions)


def test_report_marks_an_interrupted_run(tmp_path) -> None:  # type: ignore[no-untyped-def]
    summary = {**GOOD, "interrupted": True, "interrupted_by": "SIGINT", "sim_time_s": 3.5}
    write_json(tmp_path / "orbit_fig3.3" / "summary.json", summary)
    assert (
        "<b>Interrupted</b>: partial run, 3.5 s simulated."
        in render_orbit_report(tmp_path).read_text()
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not valid JSON"),
        ("[]", "must hold a JSON object, got list"),
        ('{"rcm_error_max_m": 1.0}', "missing key 'scenario'"),
        ('{"scenario": 3}', "scenario must be a string, got 3"),
        ('{"scenario": "fig3.3", "tip_error_final_m": "x"}', "tip_error_final_m must be a finite"),
        ('{"scenario": "fig3.3", "tip_error_final_m": NaN}', "tip_error_final_m must be a finite"),
    ],
)
def test_a_bad_summary_is_named(tmp_path, text: str, message: str) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "orbit_fig3.3" / "summary.json"
    path.parent.mkdir()
    path.write_text(text)
    with pytest.raises(ResultFileError, match=f"^{path}: {message}"):
        render_orbit_report(tmp_path)


def _record(name: str, reachable: bool, chatter: float) -> dict[str, Any]:
    return {
        "scenario": name,
        "file": f"scenarios/{name}.toml",
        "reachable": reachable,
        "converged": reachable,
        "rcm_error_rms_m": 0.001 if reachable else 0.2,
        "chatter_fraction": chatter,
        "joint_limit_violations": 0,
        "hold_rate_fraction": 0.01,
        "bar": {"chatter_fraction": chatter <= 0.02, "nan": True},
    }


def test_battery_folder_gets_the_battery_table(tmp_path: Path) -> None:
    from carote.experiments.orbit_battery import aggregate

    records = [_record("random-1-0000", True, 0.01), _record("random-1-0001", False, 0.3)]
    write_json(tmp_path / "aggregate.json", aggregate(records, 1, 5))
    page = render_orbit_report(tmp_path).read_text()
    assert "Random scenario battery" in page
    assert "<td>finished runs</td><td>2</td>" in page
    assert "<td>chatter_fraction</td><td>0.02</td><td>1 of 2</td>" in page
    assert "scenarios/random-1-0001.toml" in page  # the worst chatter, with its file


def test_a_bad_battery_aggregate_is_refused(tmp_path: Path) -> None:
    write_json(
        tmp_path / "aggregate.json", {"finished": 1, "failures": [], "medians": {}, "worst": {}}
    )
    with pytest.raises(ResultFileError, match="failures must be an object"):
        render_orbit_report(tmp_path)
