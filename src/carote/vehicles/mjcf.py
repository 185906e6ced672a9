"""MJCF text of the tracked vehicle, generated from its parameter table.

Only rim-terrain and chassis-terrain pairs collide: rims and chassis have ``contype=1
conaffinity=0`` and the terrain ``contype=0 conaffinity=1`` (overlapping sibling rims would jam each
other otherwise; see the facts). Every pseudo-wheel has a velocity servo (``wheel_<body>``) and
every flipper a torque motor (``flipper_<end>_<side>``) driven by
:class:`carote.vehicles.flipper_servo.FlipperServo`, so the applied torque is known exactly.

Speed (issue 11's target: 5x real time per dataset worker with the observer running, i.e. 200 us
per 1 ms step for the whole episode loop). Profiled on the first 2 s of each shipped course with
MuJoCo's timers, the step was almost all constraint solver with the dense Jacobian (flat ground:
442 of 518 us, 5.7 Newton iterations, 24 contacts), then collision (55-100 us); the episode loop
added about 50 us of Python, the contact truth and recording 55 us and the observer 50 us (load
0.6). The settings below (sparse Jacobian, impratio 1, 10 cm heightfield cells) and a leaner
episode loop (preallocated columns, state columns and debounced labels computed after the loop,
contact truth written in place, the flipper servo and rate limiter on plain floats) took the
CPU time per step of 10 s episodes with the observer, old and new code interleaved in one run
under a load of 8-9 on two cores, from 689-727 to 193-204 us on flat, 537-658 to 186-190 on
mixed, 348-431 to 160-175 on rubble, 338-377 to 170-198 on stairs and 330-374 to 170-184 on
step (wall time, which that load inflates two- to fourfold: 396-516 against 674-1997 us). The
observer takes about a third of a step (rubble, load 10: 117 us CPU without it, 182 with it),
``mj_step`` about half. ``benchmarks/bench_vehicle.py`` measures the wall time against the target.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from xml.sax.saxutils import quoteattr

from carote.vehicles.body_tree import Body, Geom, vehicle_body_tree
from carote.vehicles.parameters import ABSOLEM, VehicleParameters

__all__ = [
    "CONTACT_TIMECONST_S",
    "FRICTION_CONE",
    "IMPRATIO",
    "PHYSICS_DT_S",
    "TERRAIN_CONAFFINITY",
    "TERRAIN_CONTYPE",
    "shipped_vehicle_mjcf_path",
    "vehicle_mjcf",
]

#: Physics step [s]: 1 kHz, the recording rate of the episodes and the observer's sample time.
#: Why this step: (1) at the top speed of 0.4 m/s a rim advances 0.4 mm per step, far below the
#: smallest rim radius (29 mm) and the 10 cm heightfield cells, so no step can carry a rim through
#: a face; the deepest penetration measured on the shipped courses is 1.0-5.8 mm with spherical
#: rims (whole episodes, seeds 1 and 2: contact softness, not tunnelling) and the tests bound it
#: by 1 cm on a 0.15 m step and a flight of stairs; (2) the
#: wheel velocity servos are stiff (kv / I of about 10^4 1/s), which an explicit step would need
#: below 0.2 ms to stay stable: MuJoCo's ``implicitfast`` integrator treats them implicitly, and its
#: implicit term only touches the wheel rows, so the flipper rows of the momentum balance stay
#: exact for the observer; (3) the contact time constant must stay at least two steps.
PHYSICS_DT_S = 1e-3
#: Collision bits the terrain's geoms must carry so that they touch the vehicle's rims and chassis.
TERRAIN_CONTYPE = 0
TERRAIN_CONAFFINITY = 1
#: Time constant [s] of the contacts (MuJoCo solref; default 0.02 s). Halving it took the deepest
#: penetration on the shipped stairs from 9.9 to 0.9 mm; it stays above two physics steps.
CONTACT_TIMECONST_S = 0.01
#: Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``, elliptic cones).
#: MuJoCo's default, 1. At 10 (an earlier choice, "firmer friction") the Newton solver needed
#: 5.7 iterations per step on the first 5 s of the flat course against 3.3 at 1 (3.8 against 2.0
#: on rubble, 2.5 against 1.7 on stairs), about a fifth of a step's cost on flat ground, for the
#: same drive: every behaviour test passes at 1 and the shipped courses end where they did at 10
#: (seeds 1 and 2, 30 s: stairs at x = 6.39 and 6.46 m, step 3.52 and 3.68 m, mixed 5.1 and 4.3 m).
IMPRATIO = 1.0
#: Friction cone of the contacts (MuJoCo ``cone``). Elliptic: with pyramidal cones the rims creep
#: on the stair nosings and the vehicle stalls, on the stairs test's flight (short of x = 2 m) at
#: impratio 10 and with 10 no-slip iterations at impratio 1 and 10, on the shipped flight (1.84 m
#: instead of past 2 m) at impratio 10 and 50 (an earlier measurement). Pyramidal cones cost a third
#: less per step once the Jacobian is sparse (117 against 163 us of ``mj_step`` on flat ground,
#: CPU time under a load of 9), a smaller gain than the sparse Jacobian's.
FRICTION_CONE = "elliptic"
#: Layout of the constraint Jacobian (MuJoCo ``jacobian``). Sparse, although MuJoCo's "auto" picks
#: dense below 60 degrees of freedom: the vehicle's 42 are a shallow tree (32 wheels, each a leaf),
#: so its Jacobian rows and the Newton solver's Hessian are mostly zeros. The trajectories are the
#: same as with the dense layout (to the printed digits); ``mj_step`` on the first 2 s of the flat
#: course took 170 instead of 532 us, on the stairs 132 instead of 204 us (CPU time, load 3.6).
JACOBIAN = "sparse"
#: Relative tolerance of the constraint solver (MuJoCo ``tolerance``; the default 1e-8). Looser
#: tolerances saved no time: 1e-6 and 1e-4 cut the flat course's 5.7 iterations to 5.3 and 5.2
#: only (Newton converges quadratically), and 1e-4 took more on the stairs.
SOLVER_TOLERANCE = 1e-8
#: Iterations of MuJoCo's no-slip post-solver (0: off; it did not stop the pyramidal creep).
NOSLIP_ITERATIONS = 0


def _f(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _geom(geom: Geom, friction: float, rim_shape: str = "cylinder") -> str:
    if geom.collides:
        contact = f'contype="1" conaffinity="0" condim="3" friction="{friction!r} 0.005 0.0001"'
        group = 'group="0"'
    else:
        contact = 'contype="0" conaffinity="0"'
        group = 'group="1"'
    if geom.kind == "cylinder" and geom.collides and rim_shape == "sphere":
        shape = f'type="sphere" size="{geom.size[0]!r}" rgba="0.15 0.15 0.15 1"'
    elif geom.kind == "cylinder":
        shape = f'type="cylinder" size="{_f(geom.size)}" zaxis="0 1 0" rgba="0.15 0.15 0.15 1"'
    else:
        shape = f'type="box" size="{_f(geom.size)}" rgba="0.8 0.55 0.1 1"'
    return (
        f'<geom name={quoteattr(geom.name)} {shape} pos="{_f(geom.pos)}" {contact} {group} '
        'mass="0"/>'
    )


def _body_xml(
    body: Body, children: dict[str, list[Body]], p: VehicleParameters, depth: int
) -> list[str]:
    pad = "  " * depth
    lines = [f'{pad}<body name={quoteattr(body.name)} pos="{_f(body.pos)}">']
    lines.append(
        f'{pad}  <inertial pos="{_f(body.com)}" mass="{body.mass!r}" diaginertia="{_f(body.inertia)}"/>'
    )
    if body.joint == "free":
        lines.append(f"{pad}  <freejoint name={quoteattr(body.name)}/>")
    elif body.joint == "hinge":
        limits = ""
        if body.role == "flipper":
            low, high = p.flipper_range_rad
            limits = f' limited="true" range="{low!r} {high!r}"'
        lines.append(
            f'{pad}  <joint name={quoteattr(body.name)} type="hinge" axis="{_f(body.axis)}" '
            f'armature="{body.armature!r}" damping="0"{limits}/>'
        )
    lines.extend(pad + "  " + _geom(geom, p.friction, p.rim_shape) for geom in body.geoms)
    for child in children.get(body.name, []):
        lines.extend(_body_xml(child, children, p, depth + 1))
    lines.append(f"{pad}</body>")
    return lines


def vehicle_mjcf(params: VehicleParameters = ABSOLEM, start_height_m: float = 0.1) -> str:
    """The vehicle's MJCF document (no terrain; add it with :mod:`carote.terrain`).

    Args:
        params: The parameter table.
        start_height_m: Initial height [m] of the base frame above the world origin.

    Returns:
        MJCF text with a ``chassis`` body on a free joint, one velocity actuator per pseudo-wheel
        and one torque motor per flipper.
    """
    bodies = vehicle_body_tree(params)
    children: dict[str, list[Body]] = {}
    for body in bodies:
        children.setdefault(body.parent, []).append(body)
    root = children[""][0]
    root = Body(
        root.name, root.parent, (0.0, 0.0, start_height_m), root.joint, root.axis, root.armature,
        root.mass, root.com, root.inertia, root.geoms, root.role, root.side,
    )  # fmt: skip
    actuators = []
    for body in bodies:
        if body.role in ("track_wheel", "flipper_wheel"):
            limit = params.wheel_torque_limit_nm
            actuators.append(
                f'    <velocity name="wheel_{body.name}" joint="{body.name}" '
                f'kv="{params.wheel_kv_nms_per_rad!r}" forcelimited="true" '
                f'forcerange="{-limit!r} {limit!r}"/>'
            )
        elif body.role == "flipper":
            limit = params.flipper_effort_limit_nm
            actuators.append(
                f'    <motor name="{body.name}" joint="{body.name}" ctrllimited="true" '
                f'ctrlrange="{-limit!r} {limit!r}"/>'
            )
    lines = [
        '<mujoco model="absolem">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{PHYSICS_DT_S!r}" integrator="implicitfast" jacobian="{JACOBIAN}" '
        f'cone="{FRICTION_CONE}" impratio="{IMPRATIO!r}" tolerance="{SOLVER_TOLERANCE!r}" '
        f'noslip_iterations="{NOSLIP_ITERATIONS}"/>',
        f'  <default><geom solref="{CONTACT_TIMECONST_S!r} 1"/></default>',
        "  <worldbody>",
        *_body_xml(root, children, params, 2),
        "  </worldbody>",
        "  <actuator>",
        *actuators,
        "  </actuator>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


def shipped_vehicle_mjcf_path() -> Path:
    """Path of the shipped MJCF of :data:`~carote.vehicles.parameters.ABSOLEM` (package data).

    The file is :func:`vehicle_mjcf` of the default table, written for users who want to open the
    vehicle in MuJoCo's viewer; a test keeps it equal to the generated text.
    """
    return Path(str(files("carote.vehicles") / "assets" / "absolem.xml"))
