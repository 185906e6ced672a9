"""Tracked vehicle: real-time factor of one dataset worker with the observer running (issue 11).

One case per shipped course: a whole recorded episode (scene compiled, operator, contact truth,
flipper observer, every column recorded at 1 kHz) of :data:`SIMULATED_S` simulated, started
:data:`LEAD_IN_M` before the end of the course's first segment, so that the episode meets the
course's first obstacle (stairs, step, rubble) rather than only its flat start. The issue's
target, >= 5x real time per worker, is a median of at most 200 us of wall time per 1 ms step,
i.e. ``SIMULATED_S / 5`` per call. The peer cases on rubble show the observer's share: without
the observer, and with the observer on its generic path (the rows of the whole CRBA and RNEA
each sample, as before the one-RNEA step of :meth:`FloatingBaseDynamics.row_inverse_dynamics`;
the residuals agree to 1.4e-14 N m). Wall times depend on the machine's load: the note prints it, with the
real-time factors of the last calls and the CPU time per step (which load inflates less).

``python benchmarks/bench_vehicle.py`` prints the real-time factor of every shipped course over
its whole default episode (seed 1), with the CPU time per step and the load, after warming the
vehicle's numba kernels (:mod:`carote.vehicles.kernels`; about 0.5 s once per process).

Measured on this project's 2-core machine at a load average of 1.7 (``--repeats 3``, median wall
per 1 ms step of the 3 s cases): flat 132 us (7.6x real time), mixed 87 us, rubble 85 us,
stairs 88 us, step 81 us; before the step's contact truth, control and state conversion were
compiled (same results, bit for bit), 163, 166, 132, 159 and 137 us (6.0-7.6x) in the same run.
mj_step takes about 95 us of flat's 132 us.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

from carote.dynamics import FloatingBaseDynamics, RowInverseDynamics
from carote.observers import MomentumObserver
from carote.terrain.course import Course, load_course, shipped_course_names
from carote.vehicles import flipper_observer, run_episode
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.flipper_observer import DEFAULT_FLIPPER_OBSERVER_GAIN
from carote.vehicles.kernels import compile_vehicle_kernels
from carote.vehicles.mjcf import PHYSICS_DT_S
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model
from harness import Case

SIMULATED_S = 3.0
#: Distance [m] before the end of a course's first segment at which the benchmark episodes start.
LEAD_IN_M = 0.4
_last: dict[str, tuple[float, float]] = {}


class _GenericRows(FloatingBaseDynamics):
    """The vehicle's dynamics without the one-RNEA step: the observer's generic path."""

    def row_inverse_dynamics(self, rows: Sequence[int]) -> RowInverseDynamics | None:
        return None


def generic_flipper_observer() -> MomentumObserver:
    dynamics = _GenericRows(vehicle_pinocchio_model(), actuated=flipper_names())
    return MomentumObserver(
        dynamics, DEFAULT_FLIPPER_OBSERVER_GAIN, PHYSICS_DT_S, joints=flipper_names()
    )


def _start_x_m(course: Course) -> float:
    return max(0.0, course.segments[0].length_m - LEAD_IN_M) if len(course.segments) > 1 else 0.0


def _episode(name: str, course: Course, observer: bool = True, generic: bool = False) -> None:
    wall, cpu = time.perf_counter(), time.process_time()
    residual = (generic_flipper_observer() if generic else flipper_observer()) if observer else None
    record = run_episode(
        course,
        seed=1,
        duration_s=SIMULATED_S,
        residual=residual,
        start_x_m=_start_x_m(course),
    )
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    _last[name] = (SIMULATED_S / wall, cpu / record.samples * 1e6)


def _note() -> str:
    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    factors = ", ".join(
        f"{name.split(': ', 1)[1].split(' ', 1)[0]} {rt:.1f}x ({cpu:.0f} us CPU/step)"
        for name, (rt, cpu) in _last.items()
    )
    return f"real-time factors of the last calls: {factors}; load average {load} on {os.cpu_count()} cores"


def _name(course_name: str, observer: bool = True, generic: bool = False) -> str:
    state = ("on (generic rows)" if generic else "on") if observer else "off"
    return f"vehicle: {course_name} episode {SIMULATED_S:g} s, observer {state}"


def _cases() -> list[Case]:
    cases = []
    names = shipped_course_names()
    for index, course_name in enumerate(names):
        course = load_course(course_name)
        name = _name(course_name)
        cases.append(
            Case(
                name,
                lambda name=name, course=course: _episode(name, course),
                target_us=SIMULATED_S / 5.0 * 1e6,
                note=_note if index == len(names) - 1 else None,
            )
        )
    rubble = load_course("rubble")
    bare = _name("rubble", observer=False)
    cases.append(Case(bare, lambda: _episode(bare, rubble, observer=False), peer=_name("rubble")))
    generic = _name("rubble", generic=True)
    cases.append(
        Case(generic, lambda: _episode(generic, rubble, generic=True), peer=_name("rubble"))
    )
    return cases


CASES = _cases()


if __name__ == "__main__":
    print(f"load average {os.getloadavg()} on {os.cpu_count()} cores")
    # once per process (a dataset worker pays it before its first episode): numba's import and
    # the step loops loaded from its disk cache (compiled there on the very first run)
    begin = time.perf_counter()
    compile_vehicle_kernels()
    print(f"vehicle kernels ready in {time.perf_counter() - begin:.2f} s")
    for course_name in shipped_course_names():
        course = load_course(course_name)
        begin, cpu = time.perf_counter(), time.process_time()
        record = run_episode(course, seed=1, residual=flipper_observer())
        wall, cpu = time.perf_counter() - begin, time.process_time() - cpu
        simulated = record.samples / 1000.0
        print(
            f"{course_name:>8}: {simulated / wall:.2f}x real time, {wall / record.samples * 1e6:.0f} us "
            f"wall and {cpu / record.samples * 1e6:.0f} us CPU per step ({record.samples} samples, "
            f"{record.status}, deepest penetration {record.deepest_penetration_m * 1e3:.1f} mm), "
            f"load {os.getloadavg()[0]:.1f}"
        )
