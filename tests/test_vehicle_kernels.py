"""The vehicle's compiled step loops against the numpy / Python code they replace, bit for bit.

Contact truth (:class:`FlipperContactWriter` against :func:`write_flipper_contact`), the step's
control (:meth:`VehicleSimulation.step` on float targets against its Python path, taken for list
targets) and the MuJoCo-to-Pinocchio state (arrays against lists), on states MuJoCo recorded
while the vehicle drove onto rubble and a step with its flippers loaded.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from carote.errors import CaroteError
from carote.terrain.course import load_course, parse_course
from carote.vehicles import contact_truth
from carote.vehicles.commands import FlipperRateLimiter, VehicleCommand, track_speeds_from_twist
from carote.vehicles.contact_truth import (
    MAX_FLIPPER_CONTACTS,
    FlipperContactWriter,
    contact_kernel_is_exact,
    write_flipper_contact,
)
from carote.vehicles.kernels import compile_vehicle_kernels
from carote.vehicles.operator import Operator
from carote.vehicles.pinocchio_model import mujoco_to_pinocchio_state
from carote.vehicles.simulation import VehicleSimulation, build_vehicle_scene

STEP = parse_course(
    '[[segment]]\ntype = "flat"\nlength_m = 0.7\n'
    '[[segment]]\ntype = "step"\nheight_m = 0.15\nlength_m = 1.0\n'
    '[drive]\nspeed_mps = [0.3, 0.35]\nflipper_profile = "adaptive"\nduration_s = 3.0\n',
    "step",
)


def _owners(scene) -> np.ndarray:
    owner = np.full(scene.model.ngeom, -1, dtype=np.intp)
    for index, geoms in enumerate(scene.flipper_geoms):
        owner[list(geoms)] = index
    return owner


def _outputs() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((4, 3)), np.zeros(4), np.zeros(4), np.zeros(4, dtype=bool)


def test_the_kernels_compile_and_reproduce_numpys_sums_here() -> None:
    # the contact loop sums in the order of the BLAS behind numpy (OpenBLAS); the check of that
    # order passing is what lets episodes take the compiled path on this machine
    exact = compile_vehicle_kernels()  # True where the contact loop reproduces numpy's sums
    assert exact == contact_kernel_is_exact()
    if not exact:  # results stay exact there: the numpy path is taken
        pytest.skip(
            "this machine's BLAS sums the contact forces in another order; episodes take the "
            "numpy contact path here (same results, without the compiled loop's speed)"
        )


@pytest.mark.parametrize(("course", "start_x_m"), [("rubble", 1.1), ("step", 1.1)])
def test_the_compiled_contact_truth_is_the_numpy_one_on_recorded_states(
    course: str, start_x_m: float
) -> None:
    scene = build_vehicle_scene(load_course(course), seed=1, start_x_m=start_x_m)
    model = scene.model
    sim = VehicleSimulation(scene)
    operator = Operator(scene.grid, 1)
    owner = _owners(scene)
    writer = FlipperContactWriter(model, owner, scene.flipper_dof)
    most, steps_with_contact = 0, 0
    for _ in range(1500):
        x, y = float(sim.data.qpos[0]), float(sim.data.qpos[1])
        sim.step(operator.command(float(sim.data.time), x, y, 0.0, 0.0, sim.dt_s))
        got, expected = _outputs(), _outputs()
        depth = writer.write(sim.data, *got)
        reference = write_flipper_contact(
            model, sim.data, owner, scene.flipper_dof, contact_truth.NORMAL_FORCE_FLOOR_N, *expected
        )
        assert depth == reference
        for mine, theirs in zip(got, expected, strict=True):
            assert np.array_equal(mine, theirs)
        count = sim.data.ncon
        flippers = np.maximum(
            owner[sim.data.contact.geom1[:count]], owner[sim.data.contact.geom2[:count]]
        )
        most = max(most, int((flippers >= 0).sum()))
        steps_with_contact += int(got[1].any())
    # the flippers carried load, several contacts at once (the four-lane sums of the loop)
    assert steps_with_contact > 300
    assert most >= 4


def test_many_flipper_contacts_and_pyramidal_cones_take_the_numpy_path() -> None:
    """Past MAX_FLIPPER_CONTACTS the loop hands back; pyramidal cones never enter it."""
    scene = build_vehicle_scene(
        parse_course('[[segment]]\ntype = "flat"\nlength_m = 3.0\n', "flat")
    )
    model = scene.model
    sim = VehicleSimulation(scene)
    # every rim of the vehicle counted as a flipper's: more contacts than the loop sums
    owner = np.full(model.ngeom, -1, dtype=np.intp)
    owner[list(scene.rim_geoms)] = np.arange(len(scene.rim_geoms)) % 4
    writer = FlipperContactWriter(model, owner, scene.flipper_dof)
    drive = VehicleCommand(track_speeds_from_twist(0.1, 0.0), (0.0,) * 4)
    checked = 0
    for _ in range(400):
        sim.step(drive)
        count = sim.data.ncon
        mine = np.maximum(
            owner[sim.data.contact.geom1[:count]], owner[sim.data.contact.geom2[:count]]
        )
        if int((mine >= 0).sum()) <= MAX_FLIPPER_CONTACTS:
            continue
        got, expected = _outputs(), _outputs()
        depth = writer.write(sim.data, *got)
        reference = write_flipper_contact(model, sim.data, owner, scene.flipper_dof, 3.0, *expected)
        assert depth == reference
        assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
        checked += 1
    assert checked > 50
    model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    mujoco.mj_step(model, sim.data)
    got, expected = _outputs(), _outputs()
    FlipperContactWriter(model, _owners(scene), scene.flipper_dof).write(sim.data, *got)
    write_flipper_contact(model, sim.data, _owners(scene), scene.flipper_dof, 3.0, *expected)
    assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))


def test_the_compiled_step_control_is_the_python_one() -> None:
    """Float targets take the compiled loop, list targets the Python path: the same states."""
    compiled, python = (VehicleSimulation(build_vehicle_scene(STEP, seed=2)) for _ in range(2))
    rng = np.random.default_rng(7)
    targets = (0.0, 0.0, 0.0, 0.0)
    saturated = 0
    for k in range(1500):
        if k % 100 == 0:  # jumps beyond the rate limit, some beyond the flipper range
            targets = tuple(float(t) for t in rng.uniform(-2.0, 2.0, 4))
        if k >= 1000:  # all four pressed into the ground, which they cannot lift the vehicle off
            targets = (-1.5, -1.5, -1.5, -1.5)
        tracks = track_speeds_from_twist(float(rng.uniform(-0.2, 0.6)), float(rng.uniform(-1, 1)))
        compiled.step(VehicleCommand(tracks, targets))
        python.step(VehicleCommand(tracks, list(targets)))  # type: ignore[arg-type]
        assert np.array_equal(compiled.data.ctrl, python.data.ctrl)
        assert np.array_equal(compiled.data.qpos, python.data.qpos)
        assert np.array_equal(compiled.data.qvel, python.data.qvel)
        assert np.array_equal(compiled.flipper_torque_nm, python.flipper_torque_nm)
        assert np.array_equal(compiled.flipper_saturated, python.flipper_saturated)
        assert np.array_equal(compiled.limiter.reference_rad, python.limiter.reference_rad)
        assert np.array_equal(compiled.limiter.rate_radps, python.limiter.rate_radps)
        saturated += int(compiled.flipper_saturated.any())
    assert saturated > 10  # the effort limit was exercised
    with pytest.raises(CaroteError, match="targets_rad"):
        compiled.step(VehicleCommand(tracks, (0.0, float("nan"), 0.0, 0.0)))


def test_the_compiled_pinocchio_state_is_the_python_one_on_recorded_states() -> None:
    sim = VehicleSimulation(build_vehicle_scene(load_course("rubble"), seed=1, start_x_m=1.1))
    command = VehicleCommand(track_speeds_from_twist(0.3, 0.2), (0.3, -0.2, 0.3, -0.2))
    for _ in range(400):
        sim.step(command)
        q, v = mujoco_to_pinocchio_state(sim.data.qpos, sim.data.qvel)  # compiled
        q_list, v_list = mujoco_to_pinocchio_state(sim.data.qpos.tolist(), sim.data.qvel.tolist())
        assert np.array_equal(q, q_list)
        assert np.array_equal(v, v_list)
    qvel = sim.data.qvel.copy()
    qvel[10] = np.inf
    with pytest.raises(CaroteError, match="qvel"):
        mujoco_to_pinocchio_state(sim.data.qpos, qvel)


def test_the_plain_float_paths_of_the_limiter_and_the_track_speeds_are_the_array_ones() -> None:
    rng = np.random.default_rng(3)
    as_tuple, as_array = (
        FlipperRateLimiter((0.1, 0.2, -0.3, 0.0)),
        FlipperRateLimiter(np.array([0.1, 0.2, -0.3, 0.0])),
    )
    for _ in range(300):
        targets = rng.uniform(-2.5, 2.5, 4)
        references, rates = as_tuple.advance(tuple(float(t) for t in targets), 1e-3)
        expected = as_array.update(targets, 1e-3)
        assert np.array_equal(np.array(references), expected)
        assert np.array_equal(np.array(rates), as_array.rate_radps)
        assert np.array_equal(as_tuple.reference_rad, expected)
        v, omega = rng.uniform(-1.0, 1.0, 2)
        fast = track_speeds_from_twist(float(v), float(omega))
        checked = track_speeds_from_twist(np.float64(v), np.float64(omega))  # type: ignore[arg-type]
        assert (fast.left_mps, fast.right_mps, fast.scale) == (
            checked.left_mps,
            checked.right_mps,
            checked.scale,
        )
    with pytest.raises(CaroteError, match="targets_rad"):
        as_tuple.advance((0.0, 0.0, float("inf"), 0.0), 1e-3)
    with pytest.raises(CaroteError, match="forward_mps"):
        track_speeds_from_twist(float("nan"), 0.0)


def test_a_replaced_servo_is_what_the_step_uses() -> None:
    # the compiled step copies the scene's servo constants: a servo put in its place must win
    from dataclasses import replace

    from carote.vehicles.flipper_servo import FlipperServo

    scene = build_vehicle_scene(load_course("flat"), seed=1)
    sim = VehicleSimulation(scene)
    sim.servo = FlipperServo(replace(scene.params, flipper_effort_limit_nm=1e-3))
    sim.step(VehicleCommand(track_speeds_from_twist(0.0, 0.0), (1.0, 1.0, 1.0, 1.0)))
    assert np.all(np.abs(sim.flipper_torque_nm) <= 1e-3)
    assert sim.flipper_saturated.all()
