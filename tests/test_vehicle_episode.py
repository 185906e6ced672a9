"""Episodes: ground truth per physics step, the flipper-row momentum balance, labels, files."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from carote.errors import InputError
from carote.terrain.course import parse_course
from carote.vehicles import episode as episode_module
from carote.vehicles.commands import VehicleCommand, track_speeds_from_twist
from carote.vehicles.contact_truth import (
    ContactDebouncer,
    debounce_labels,
    flipper_contact_sample,
)
from carote.vehicles.episode import DEBOUNCE_S, run_episode
from carote.vehicles.episode_file import load_episode, save_episode
from carote.vehicles.mjcf import PHYSICS_DT_S
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model
from carote.vehicles.simulation import VehicleSimulation, build_vehicle_scene

STEP = parse_course(
    '[[segment]]\ntype = "flat"\nlength_m = 0.7\n'
    '[[segment]]\ntype = "step"\nheight_m = 0.15\nlength_m = 1.0\n'
    '[drive]\nspeed_mps = [0.3, 0.35]\nflipper_profile = "adaptive"\nduration_s = 3.0\n',
    "step",
)


@pytest.fixture(scope="module")
def record():
    return run_episode(STEP, seed=5)


def test_every_column_has_one_row_per_physics_step(record) -> None:
    n = round(3.0 / PHYSICS_DT_S)
    assert record.samples == n
    assert record.status == "ok"
    np.testing.assert_allclose(record.time_s, np.arange(n) * PHYSICS_DT_S, atol=1e-9)
    for name in (
        "flipper_angle_rad",
        "flipper_torque_nm",
        "external_torque_nm",
        "contact",
        "residual_nm",
    ):
        assert getattr(record, name).shape == (n, 4), name
    assert record.contact_force_n.shape == (n, 4, 3)
    assert np.all(np.isnan(record.residual_nm))  # the slot, empty without an observer
    np.testing.assert_allclose(np.linalg.norm(record.base_quaternion_wxyz, axis=1), 1.0, atol=1e-9)


def test_the_front_flippers_meet_the_step_and_the_labels_agree_with_the_forces(record) -> None:
    front = [0, 2]
    assert record.contact[:, front].any(axis=0).all()  # both front flippers touch the step
    touching = record.contact_raw
    assert np.all(record.contact_normal_force_n[touching] > 3.0)
    free = record.contact_normal_force_n == 0.0
    assert np.all(record.external_torque_nm[free] == 0.0)  # no contact, no external torque
    assert not touching[free].any()
    # the debounced label has no more onsets than the raw one
    onsets = lambda labels: int((np.diff(labels.astype(int), axis=0) == 1).sum())  # noqa: E731
    assert onsets(record.contact) <= onsets(record.contact_raw)


def test_the_true_external_torque_closes_the_flipper_rows_of_the_step_dynamics() -> None:
    """M_k (v_{k+1} - v_k) / h + b_k = tau_k + tau_ext,k on the flipper rows (implicitfast)."""
    scene = build_vehicle_scene(STEP, start_x_m=0.0)
    sim = VehicleSimulation(scene)
    model, data = scene.model, sim.data
    owner = np.full(model.ngeom, -1, dtype=np.intp)
    for index, geoms in enumerate(scene.flipper_geoms):
        owner[list(geoms)] = index
    rows = list(scene.flipper_dof)
    M = np.zeros((model.nv, model.nv))
    worst, loaded = 0.0, 0
    for k in range(2500):
        v_before = data.qvel.copy()
        targets = (0.35, -0.25, 0.35, -0.25) if k > 200 else (0.0,) * 4
        sim.step(VehicleCommand(track_speeds_from_twist(0.3, 0.0), targets))
        mujoco.mj_fullM(model, data, M)  # still the step's start state
        truth = flipper_contact_sample(model, data, owner, scene.flipper_dof)
        lhs = (M @ (data.qvel - v_before))[rows] / PHYSICS_DT_S + data.qfrc_bias[rows]
        rhs = sim.flipper_torque_nm + truth.external_torque_nm
        worst = max(worst, float(np.abs(lhs - rhs).max()))
        loaded += int(np.any(np.abs(truth.external_torque_nm) > 1.0))
    assert loaded > 300  # the balance was checked under real contact loads
    assert worst < 1e-6


@pytest.mark.parametrize("cone", ["elliptic", "pyramidal"])
def test_the_flipper_forces_are_mujocos_contact_forces(cone: str) -> None:
    """The elliptic fast path (efc rows) and the general one (mj_contactForce) agree with MuJoCo."""
    scene = build_vehicle_scene(
        parse_course('[[segment]]\ntype = "flat"\nlength_m = 3.0\n', "flat")
    )
    model = scene.model
    model.opt.cone = getattr(mujoco.mjtCone, f"mjCONE_{cone.upper()}")
    sim = VehicleSimulation(scene)
    press = VehicleCommand(track_speeds_from_twist(0.1, 0.0), (-0.3,) * 4)  # onto the flippers
    for _ in range(1200):
        sim.step(press)
    owner = np.full(model.ngeom, -1, dtype=np.intp)
    for index, geoms in enumerate(scene.flipper_geoms):
        owner[list(geoms)] = index
    truth = flipper_contact_sample(model, sim.data, owner, scene.flipper_dof)
    expected = np.zeros((4, 3))
    local = np.zeros(6)
    for i, contact in enumerate(sim.data.contact[: sim.data.ncon]):
        flipper = max(owner[contact.geom1], owner[contact.geom2])
        if flipper >= 0:
            mujoco.mj_contactForce(model, sim.data, i, local)
            sign = -1.0 if owner[contact.geom1] >= 0 else 1.0
            expected[flipper] += sign * contact.frame.reshape(3, 3).T @ local[:3]
    assert np.all(truth.normal_force_n > 10.0)  # every flipper carries load
    np.testing.assert_allclose(truth.force_world_n, expected, rtol=1e-12, atol=1e-9)


@given(st.lists(st.lists(st.booleans(), min_size=4, max_size=4), min_size=1, max_size=60))
def test_the_debouncer_changes_only_after_the_hold_time(raw: list[list[bool]]) -> None:
    needed = 3
    debouncer = ContactDebouncer(hold_s=needed * 1e-3, dt_s=1e-3)
    samples = np.asarray(raw, dtype=bool)
    previous = np.zeros(4, dtype=bool)
    for k, sample in enumerate(samples):
        state = debouncer.update(sample)
        window = samples[max(0, k - needed + 1) : k + 1]
        steady = (len(window) == needed) & np.all(window == sample, axis=0)
        np.testing.assert_array_equal(state[steady], sample[steady])
        np.testing.assert_array_equal(state[~steady], previous[~steady])
        previous = state


@given(
    st.lists(st.lists(st.booleans(), min_size=4, max_size=4), min_size=0, max_size=80),
    st.integers(1, 12),
)
def test_the_whole_sequence_debouncer_equals_the_step_by_step_one(
    raw: list[list[bool]], needed: int
) -> None:
    samples = np.asarray(raw, dtype=bool).reshape(-1, 4)
    stepper = ContactDebouncer(hold_s=needed * 1e-3, dt_s=1e-3)
    expected = np.array([stepper.update(sample) for sample in samples]).reshape(-1, 4)
    np.testing.assert_array_equal(debounce_labels(samples, needed * 1e-3, 1e-3), expected)


def test_the_residual_slot_feeds_an_observer_pinocchios_state_and_the_flipper_torques() -> None:
    class Recorder:
        def __init__(self) -> None:
            self.calls: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

        def reset(self, q, dq) -> None:
            self.start = (np.asarray(q), np.asarray(dq))

        def update(self, q, dq, tau) -> np.ndarray:
            self.calls.append((np.asarray(q).copy(), np.asarray(dq).copy(), np.asarray(tau).copy()))
            return np.asarray(tau) * 2.0

    observer = Recorder()
    result = run_episode(STEP, seed=5, duration_s=0.2, residual=observer)
    assert len(observer.calls) == result.samples
    q, dq, _ = observer.calls[-1]
    model = vehicle_pinocchio_model()
    assert q.shape == (model.nq,)
    assert dq.shape == (model.nv,)
    np.testing.assert_allclose(np.linalg.norm(q[3:7]), 1.0)
    np.testing.assert_array_equal(result.residual_nm, 2.0 * result.flipper_torque_nm)
    # Pinocchio's state of sample k + 1 is the one recorded at k + 1 (x y z w quaternion)
    np.testing.assert_allclose(
        observer.calls[0][0][3:7], result.base_quaternion_wxyz[1, [1, 2, 3, 0]]
    )
    np.testing.assert_allclose(observer.calls[0][1][:3], result.base_linear_velocity_mps[1])


def test_same_seed_same_episode_and_the_file_round_trips(record, tmp_path: Path) -> None:
    again = run_episode(STEP, seed=5, duration_s=1.0)
    np.testing.assert_array_equal(again.base_position_m, record.base_position_m[:1000])
    np.testing.assert_array_equal(again.external_torque_nm, record.external_torque_nm[:1000])
    other = run_episode(STEP, seed=6, duration_s=1.0)
    assert other.plan != again.plan
    path = save_episode(tmp_path / "episode.parquet", record)
    loaded = load_episode(path)
    for name in ("time_s", "contact", "contact_force_n", "residual_nm", "flipper_torque_nm"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(record, name))
    assert (loaded.plan, loaded.course, loaded.seed, loaded.status) == (
        record.plan,
        "step",
        5,
        "ok",
    )
    assert path.read_bytes() == save_episode(tmp_path / "again.parquet", loaded).read_bytes()
    assert not list(tmp_path.glob(".*.tmp"))


def test_the_file_is_plain_parquet_with_named_columns_and_format_1_still_reads(
    record, tmp_path: Path
) -> None:
    import json

    import pyarrow.parquet as pq

    path = save_episode(tmp_path / "episode.parquet", record)
    table = pq.read_table(path)
    assert table.num_rows == record.samples
    np.testing.assert_array_equal(
        table.column("flipper_angle_rad.flipper_front_left").to_numpy(),
        record.flipper_angle_rad[:, 0],
    )
    np.testing.assert_array_equal(
        table.column("contact_force_n.flipper_rear_right.z").to_numpy(),
        record.contact_force_n[:, 3, 2],
    )
    assert table.column("contact.flipper_front_right").type == "bool"
    # a format-1 file (.npz, arrays under their field names, JSON metadata)
    metadata = json.loads(table.schema.metadata[b"carote.episode"])
    metadata["format_version"] = 1
    arrays = {name: getattr(record, name) for name in ("time_s", "contact", "residual_nm")}
    others = {
        f: getattr(record, f)
        for f in record.__dataclass_fields__
        if isinstance(getattr(record, f), np.ndarray) and f not in arrays
    }
    old = tmp_path / "old.npz"
    np.savez(old, metadata=np.array(json.dumps(metadata)), **arrays, **others)
    loaded = load_episode(old)
    np.testing.assert_array_equal(loaded.contact_force_n, record.contact_force_n)
    assert loaded.plan == record.plan
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04 not a zip archive")
    with pytest.raises(InputError, match="not a readable episode file"):
        load_episode(broken)


def test_a_bad_file_and_a_flipped_vehicle_are_reported(tmp_path: Path, monkeypatch) -> None:
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not an archive")
    with pytest.raises(InputError, match="not a readable episode file"):
        load_episode(bad)
    monkeypatch.setattr(episode_module, "FLIP_TILT_RAD", -1.0)
    result = run_episode(STEP, seed=5, duration_s=0.5)
    assert result.status == "flipped"
    assert result.samples == 1
    assert "tilted past 80 deg at t = 0.001 s" in result.reason


def test_the_debounce_hold_is_ten_samples() -> None:
    assert round(DEBOUNCE_S / PHYSICS_DT_S) == 10
