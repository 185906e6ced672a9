r"""Robot-side guard that predicts its own servos: limits held by the plant, coupling included.

:func:`carote.teleop.limit_command` sizes the box of one period as if every joint were a
first-order lag of its own, ``ddq_i = omega (u_i - dq_i)``. The youBot's drives are velocity
servos on a coupled arm. The drive law of :class:`carote.sim.YoubotPlant`,
``tau = n(q, dq) + F_v r + F_s tanh(r / w) + omega B_ii (r - dq)``, updated at every physics step
``h`` and integrated with the joint damping implicit, gives in the rigid-body dynamics
``B(q) ddq + n + F_v dq + F_s sgn(dq) = tau`` (eq. 2.37), up to the Coulomb term's mismatch and
while no motor saturates,

.. math::
   \dot q_{k+1} - r = D\,(\dot q_k - r), \qquad
   D = I - h\,(B + h F_v)^{-1} K, \qquad K = \operatorname{diag}(\omega B_{ii} + F_{v,i}).

The off-diagonal inertia makes ``D`` non-diagonal: when joints 2 and 3 accelerate, joint 4 is
dragged past its own reference (0.3 rad/s past a 1.571 rad/s limit at the start of fig. 3.4), and
a joint that brakes for its position limit is pushed on by the others.

:class:`ServoGuard` therefore

1. clips the command into the box of :func:`carote.teleop.command_box` at the decoupled lag's
   rest configuration ``q + dq / omega``, with speeds ``(1 - velocity_margin) v`` and, given
   the motors' effort limits ``E``, braking accelerations from the effort each motor has to
   spare beyond holding its present rate: ``(E -+ (n + F_v dq)) / B_ii`` for a joint moving
   up (down), :data:`BRAKING_SHARE` of it, capped at ``ddq_max``;
2. gives the servos the reference that makes the *coupled* plant end the period where the
   decoupled lag would, ``y = u + e^{-omega T} (dq_0 - u)`` for ``N`` physics steps per period:

   .. math:: (I - D^N)\, r = y - D^N \dot q_0 ;

3. where the predicted rates ``dq_k = r + D^k (dq_0 - r)`` (``k = 1..N``) would pass a velocity
   limit, scales the period's change of velocity, ``y(s) = y_0 + s (y - y_0)`` from the present
   rates ``y_0`` (clipped to the box's speeds), by the largest ``s in [0, 1]`` that keeps them
   (affine in ``s``); the joints that brake for a position limit are served first;
4. where the linear prediction needs more effort than a motor has (``|n + a_k| > E``), predicts
   the period step by step with that motor's effort clipped and cuts the free joints' change
   back where that keeps a joint dragged by the others' coupling within its velocity limit.
   The braking plans of step 1 are not re-checked here (step 5 does);
5. checks the planned reference by predicting the plant, and cuts it where the prediction
   passes a limit. Steps 1-4 hold for one period and for the decoupled lag's rest point; they
   miss what follows the period (a joint pressed against its limit by the others' coupling,
   a motor saturated while the others brake, the plant's own joint-limit stop). Step 5
   predicts the period and then a braking plan (every command ramped to zero at
   :attr:`ServoGuard.braking_rates`, ``ddq_max`` for the arm, one control period at a time)
   physics step by physics step, on the robot's rigid-body dynamics along the predicted path:
   ``B(q)`` at the start of every control period (the servos' gains with it), ``n(q, dq)`` at
   every step (compiled composite-body and Newton-Euler passes on the robot's tree, the same
   numbers as Pinocchio's), the drive torques clipped to the motors' limits, and the plant's
   soft constraints, the joints' dry friction and their limit stops, solved together as MuJoCo
   solves them. Once the commands are zero it follows the arm for as long as a motor is
   saturated or a joint pressed against its stop (at most :data:`SETTLE_TIME_S`), and ends at
   the servos' coupled rest. The plan passes when no joint passes a position limit by more than
   :data:`POSITION_SLACK` and no command the box's speed. Else the fallback, the last
   reference ramped one period toward zero (the first period of the braking plan the last
   check passed), is predicted too; each excess may then be as large as the fallback's, and the
   commands that break their bound are moved toward the fallback by the largest fraction that
   passes (bisection); where none does (a joint dragged by the others), they are held at the
   fallback and the others scaled toward it.

With ``B(q)``, ``g(q)`` and ``C(q, dq_0)`` held at the period's start over the whole plan, the
plan ending where its commands reached zero and the friction taken as ``F_s sgn(dq)`` (in a
reversal MuJoCo's soft friction resists the change of rate, not the rate), the prediction was
off by up to 5 cm where a saturated motor let a joint be dragged toward its limit, and some
command sequences passed a limit by a few mrad (``tests/test_orbit_servo_guard.py``).

The reference is what the robot's drives receive (within the velocity limits); the box is what
the controller's command is held to. Steps 1-5 run as compiled code
(:mod:`carote.teleop._servo_guard_kernel`), the inverses and Pinocchio's terms in NumPy between
its parts.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.dynamics import mass_matrix
from carote.errors import ConfigurationError
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop import _servo_guard_kernel as kernel
from carote.teleop._servo_guard_kernel import guard_kernels
from carote.teleop.command_box import RobotLimits
from carote.validation import FloatArray

__all__ = ["ServoGuard"]

#: Smallest braking acceleration the box assumes [rad/s^2], even for a motor near saturation.
_MIN_BRAKING = 0.5
#: Share of the motor's spare effort that the box counts on for braking; the rest is left to the
#: coupling of the joints that keep moving.
BRAKING_SHARE = 0.8
#: Predicted velocity excess [rad/s, m/s] below which cutting the free joints back is not worth it.
_SHORTFALL_TOLERANCE = 1e-4
#: The shares of the free joints' fraction tried, in turn, when a motor saturates.
_SHARES = (0.75, 0.5, 0.25, 0.0)
#: Slope of a predicted rate in the step's fraction below which the rate counts as not moving.
_SLOPE_THRESHOLD = 1e-12
#: Predicted excess over a position limit [rad, m] that step 5 accepts, for a joint held against
#: its stop (whose compliance the prediction models): the 1 mrad the limit measure
#: (:data:`carote.experiments.orbit_measures.LIMIT_TOLERANCE`) counts as a violation, less
#: 0.3 mrad for the prediction's error (at most 0.1 mrad over the adversarial sequences of
#: ``tests/test_orbit_servo_guard.py``).
POSITION_SLACK = 7e-4
#: Time [s] in which the braking plan ramps a base command from its limit to zero (and an
#: arm joint's, when no ``ddq_max`` is given).
BRAKING_TIME_S = 0.2
#: The plant's soft joint-limit stop, as MuJoCo's default ``solref = (0.02, 1)`` and
#: ``solimp = (0.9, 0.95, ...)`` make it: impedance ``d`` (its smaller end: more give),
#: damping ``b = 2 / (d_max tau)`` [1/s] and stiffness ``k = d / (d_max^2 tau^2)`` [1/s^2].
_STOP_TIME, _STOP_IMPEDANCE, _STOP_IMPEDANCE_MAX = 0.02, 0.9, 0.95
_STOP_WIDTH, _STOP_MIDPOINT, _STOP_POWER = 0.001, 0.5, 2.0
_STOP_DAMPING = 2.0 / (_STOP_IMPEDANCE_MAX * _STOP_TIME)
#: Rate [rad/s, m/s] over which the servos' Coulomb feed-forward and the joints' friction change
#: sign in step 5's model: the width of :class:`carote.sim.YoubotPlant`'s smooth sign.
FRICTION_SIGN_WIDTH = 0.01
#: Arm rate [rad/s] below which step 5's prediction counts a joint as at rest: once the braking
#: plan's commands are zero it goes on until every arm joint is, at most :data:`SETTLE_TIME_S`.
REST_RATE = 0.01
#: Longest time [s] step 5 follows the arm after its braking plan (a motor saturated by the
#: others' coupling can still be carrying a joint at speed when the commands reach zero).
SETTLE_TIME_S = 0.3
#: Halvings of the fraction in step 5's search.
_BISECTIONS = 6
#: How much more than the fallback's predicted excess a cut command may have [rad; rad/s, m/s]:
#: without it, a joint pressed against its stop by the others' coupling freezes the whole arm
#: for micro-radians of difference between two plans that brake the same way.
_POSITION_GRACE, _VELOCITY_GRACE = 1e-5, 1e-4


#: Pinocchio joint kinds the guard's prediction models: revolute about, or prismatic along, an
#: axis of the joint's frame (or any axis, for the unaligned kinds).
_REVOLUTE_AXES = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0)}
_PRISMATIC_AXES = {"PX": (1.0, 0.0, 0.0), "PY": (0.0, 1.0, 0.0), "PZ": (0.0, 0.0, 1.0)}


def _chain_tables(robot: MobileManipulator) -> tuple[npt.NDArray[np.int64], FloatArray]:
    """The robot's kinematic tree as the compiled prediction reads it (``CHAIN_*`` columns).

    Raises:
        ConfigurationError: A joint is neither revolute nor prismatic with one coordinate.
    """
    model = robot.pinocchio_model
    columns = [int(c) for c in robot.velocity_columns]
    count = model.njoints - 1
    index = np.zeros((count, 3), dtype=np.int64)
    values = np.zeros((count, kernel.CHAIN_VALUES))
    for i in range(1, model.njoints):
        joint, name = model.joints[i], model.names[i]
        kind = joint.shortname().removeprefix("JointModel")
        unaligned = getattr(joint.extract(), "axis", None)
        if kind in _PRISMATIC_AXES or kind == "PrismaticUnaligned":
            index[i - 1, kernel.CHAIN_KIND] = kernel.CHAIN_PRISMATIC
            axis = _PRISMATIC_AXES.get(kind, unaligned)
        elif kind.removeprefix("RUB").removeprefix("R") in ("X", "Y", "Z") or kind in (
            "RevoluteUnaligned",
            "RevoluteUnboundedUnaligned",
        ):
            index[i - 1, kernel.CHAIN_KIND] = kernel.CHAIN_REVOLUTE
            letter = kind[-1]
            axis = (
                _REVOLUTE_AXES.get(f"R{letter}", unaligned)
                if "Unaligned" not in kind
                else unaligned
            )
        else:
            raise ConfigurationError(
                f"ServoGuard models revolute and prismatic joints only; joint {name!r} is {kind}"
            )
        index[i - 1, kernel.CHAIN_PARENT] = model.parents[i] - 1
        index[i - 1, kernel.CHAIN_COORDINATE] = columns.index(joint.idx_v)
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        row = values[i - 1]
        row[kernel.CHAIN_AXIS : kernel.CHAIN_AXIS + 3] = np.asarray(axis, dtype=np.float64)
        row[kernel.CHAIN_ROTATION : kernel.CHAIN_ORIGIN] = placement.rotation.ravel()
        row[kernel.CHAIN_ORIGIN : kernel.CHAIN_MASS] = placement.translation
        row[kernel.CHAIN_MASS] = inertia.mass
        row[kernel.CHAIN_COM : kernel.CHAIN_INERTIA] = inertia.lever
        row[kernel.CHAIN_INERTIA :] = inertia.inertia.ravel()
    return index, values


class ServoGuard:
    """The robot-side guard, with its servos' coupled response predicted from the robot model.

    A guard keeps a work space for its compiled period (:mod:`carote.teleop._servo_guard_kernel`):
    one guard per control loop, not shared between threads.

    Args:
        robot: The robot (its rigid-body model gives ``B(q)`` and ``n(q, dq)``, its friction
            ``F_v``).
        control_dt: Control period ``T`` [s].
        physics_dt: The servo's update step ``h`` [s]; it must divide ``T``.
        servo_bandwidth_radps: Bandwidth ``omega`` of the joints' velocity servos [rad/s].
        ddq_max: Arm joint accelerations ``(n_a,)`` [rad/s^2]: the box brakes at them and
            the commands' change per period is limited to them; ``None``: neither.
        velocity_margin: Fraction of each velocity limit kept free for what the model leaves
            out (the Coulomb mismatch, the change of ``B(q)`` within a period).
        effort_limits: Each coordinate's torque or force limit ``(n,)`` [N m, N]: the servos'
            predicted efforts are then kept within them (a saturated servo can neither follow
            its reference nor resist the coupling); ``None``: not checked.

    Raises:
        CaroteError: A non-positive period, step, bandwidth, acceleration or effort, a step that
            does not divide the period, or a margin outside ``[0, 0.5)``.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        control_dt: float,
        physics_dt: float,
        servo_bandwidth_radps: float,
        ddq_max: npt.ArrayLike | None = None,
        velocity_margin: float = 0.01,
        effort_limits: npt.ArrayLike | None = None,
    ) -> None:
        """Check the parameters and start from rest."""
        self.robot = robot
        self.control_dt = check.scalar("control_dt", control_dt, minimum=0.0, strict=True)
        self.physics_dt = check.scalar("physics_dt", physics_dt, minimum=0.0, strict=True)
        substeps = round(self.control_dt / self.physics_dt)
        if substeps < 1 or abs(substeps * self.physics_dt - self.control_dt) > 1e-9:
            raise ConfigurationError(
                f"physics_dt ({physics_dt} s) must divide control_dt ({control_dt} s)"
            )
        self.substeps = substeps
        self.bandwidth = check.scalar(
            "servo_bandwidth_radps", servo_bandwidth_radps, minimum=0.0, strict=True
        )
        self.ddq_max = None
        if ddq_max is not None:
            self.ddq_max = check.vector("ddq_max", ddq_max, robot.n_a)
            if np.any(self.ddq_max <= 0.0):
                raise ConfigurationError("ddq_max must be positive for every arm joint")
        margin = check.scalar("velocity_margin", velocity_margin, minimum=0.0)
        if margin >= 0.5:
            raise ConfigurationError(f"velocity_margin must lie in [0, 0.5), got {margin}")
        self.velocity_margin = margin
        self._limit = np.asarray(robot.velocity_limit, dtype=np.float64)
        self._speed = self._limit * (1.0 - margin)
        self._viscous = np.asarray(robot.joint_friction.viscous, dtype=np.float64)
        self._effort: FloatArray | None = None
        if effort_limits is not None:
            effort = check.vector("effort_limits", effort_limits, robot.n)
            if np.any(effort <= 0.0):
                raise ConfigurationError("effort_limits must be positive for every coordinate")
            # The Coulomb feed-forward's share is kept free: it is not affine in the reference.
            self._effort = effort - np.asarray(robot.joint_friction.coulomb, dtype=np.float64)
        self._lag = math.exp(-self.bandwidth * self.control_dt)
        self._limits = RobotLimits(robot)
        self._columns = np.asarray(robot.velocity_columns, dtype=np.int64)
        n, n_a, n_u = robot.n, robot.n_a, robot.n_u
        # What the compiled period (carote.teleop._servo_guard_kernel) reads, packed once.
        table = np.zeros((kernel.TABLE_ROWS, max(n, n_u)))
        table[kernel.ROW_SPEED, :n_u] = self._speed
        table[kernel.ROW_LIMIT, :n_u] = self._limit
        table[kernel.ROW_VISCOUS, :n] = self._viscous
        if self._effort is not None:
            table[kernel.ROW_EFFORT, :n] = self._effort
        if self.ddq_max is not None:
            table[kernel.ROW_DDQ_MAX, :n_a] = self.ddq_max
        table[kernel.ROW_Q_MIN, :n_a] = self._limits.q_min
        table[kernel.ROW_Q_MAX, :n_a] = self._limits.q_max
        table[kernel.ROW_FINITE_SPEED, :n_a] = self._limits.finite_speed
        if self._effort is None:  # the prediction's efforts are then unbounded
            table[kernel.ROW_EFFORT, :n] = np.inf
        braking = np.where(np.isfinite(self._limit), self._limit, 0.0) / BRAKING_TIME_S
        if self.ddq_max is not None:
            braking[:n_a] = self.ddq_max
        #: Rate at which step 5's braking plan ramps each command to zero ``(n_u,)``.
        self.braking_rates = braking
        table[kernel.ROW_BRAKING, :n_u] = braking
        table[kernel.ROW_COULOMB, :n] = np.asarray(robot.joint_friction.coulomb, dtype=np.float64)
        pinocchio_model = robot.pinocchio_model
        table[kernel.ROW_ARMATURE, :n] = np.asarray(pinocchio_model.armature)[self._columns]
        self._table = table
        # The soft constraints' weights: each coordinate's inverse inertia at MuJoCo's qpos0.
        zero = np.zeros(n)
        table[kernel.ROW_INVERSE_WEIGHT, :n] = np.diag(np.linalg.inv(mass_matrix(robot, zero)))
        self._chain_index, self._chain_values = _chain_tables(robot)
        self._gravity = np.array(pinocchio_model.gravity.linear, dtype=np.float64)
        self._matrices = np.stack([self.physics_dt * np.diag(self._viscous), np.eye(n)])
        scalars = np.empty(kernel.SCALAR_COUNT)
        scalars[kernel.SCALAR_BANDWIDTH] = self.bandwidth
        scalars[kernel.SCALAR_PHYSICS_DT] = self.physics_dt
        scalars[kernel.SCALAR_CONTROL_DT] = self.control_dt
        scalars[kernel.SCALAR_LAG] = self._lag
        scalars[kernel.SCALAR_THRESHOLD] = _SLOPE_THRESHOLD
        scalars[kernel.SCALAR_TOLERANCE] = _SHORTFALL_TOLERANCE
        scalars[kernel.SCALAR_BRAKING_SHARE] = BRAKING_SHARE
        scalars[kernel.SCALAR_MIN_BRAKING] = _MIN_BRAKING
        scalars[kernel.SCALAR_POSITION_SLACK] = POSITION_SLACK
        scalars[kernel.SCALAR_CHECK_SPEED] = 1.0 - margin  # the box's speeds
        scalars[kernel.SCALAR_STOP_IMPEDANCE] = _STOP_IMPEDANCE
        scalars[kernel.SCALAR_STOP_DAMPING] = _STOP_DAMPING
        scalars[kernel.SCALAR_BISECTIONS] = _BISECTIONS
        scalars[kernel.SCALAR_POSITION_GRACE] = _POSITION_GRACE
        scalars[kernel.SCALAR_VELOCITY_GRACE] = _VELOCITY_GRACE
        scalars[kernel.SCALAR_SIGN_WIDTH] = FRICTION_SIGN_WIDTH
        scalars[kernel.SCALAR_REST_RATE] = REST_RATE
        scalars[kernel.SCALAR_STOP_IMPEDANCE_MAX] = _STOP_IMPEDANCE_MAX
        scalars[kernel.SCALAR_STOP_TIME] = _STOP_TIME
        scalars[kernel.SCALAR_STOP_WIDTH] = _STOP_WIDTH
        scalars[kernel.SCALAR_STOP_MIDPOINT] = _STOP_MIDPOINT
        scalars[kernel.SCALAR_STOP_POWER] = _STOP_POWER
        scalars[kernel.SCALAR_SETTLE_PERIODS] = math.ceil(SETTLE_TIME_S / self.control_dt - 1e-9)
        self._scalars = scalars
        self._shares = np.asarray(_SHARES, dtype=np.float64)
        # The box brakes on the motors' spare effort when both limits are known (else it is
        # command_box's, computed before the kernel runs).
        self._effort_box = self._effort is not None and self.ddq_max is not None
        flags = np.zeros(4, dtype=np.int64)
        flags[kernel.FLAG_N_A] = n_a
        flags[kernel.FLAG_SUBSTEPS] = self.substeps
        flags[kernel.FLAG_CHECK_EFFORT] = self._effort is not None
        flags[kernel.FLAG_EFFORT_BOX] = self._effort_box
        self._flags = flags
        self._lower = np.empty(n_u)
        self._upper = np.empty(n_u)
        self._no_effects = np.zeros(n)
        self._pinocchio_rates = np.zeros(n)
        # The parts' work space: B(q), B + h F_v, diag(K), I - D^N; the shared vectors; D^k.
        self._work = np.zeros((kernel.WORK_ROWS, n, n))
        self._vectors = np.zeros((kernel.VECTOR_ROWS, n))
        self._powers = np.zeros((self.substeps, n, n))
        #: Smallest fraction ``s`` of the last period's change of velocity that was allowed.
        self.last_fraction = 1.0
        #: The last command as the box holds it ``(n_u,)`` (the reference serves it).
        self.last_command = np.zeros(robot.n_u)
        #: The last reference the guard gave ``(n_u,)``: step 5's fallback brakes from it.
        self.last_reference = np.zeros(robot.n_u)
        #: What step 5 did in the last period: 0 the plan passed, 1 the commands that broke a
        #: bound were cut, 2 all were.
        self.last_check = 0
        #: The reference steps 1-4 planned in the last period, before step 5's check ``(n_u,)``.
        self.last_plan = np.zeros(robot.n_u)

    def limit(
        self, q: npt.ArrayLike, dq: npt.ArrayLike, u: npt.ArrayLike
    ) -> tuple[FloatArray, bool]:
        """The servo reference to apply for the next period, and whether it differs from ``u``.

        One inertia ``B(q)`` (CRBA) and one ``n(q, dq)`` (RNEA) from Pinocchio per call;
        everything else runs as compiled code (:mod:`carote.teleop._servo_guard_kernel`): a
        handful of ``(n, n)`` products and solves for steps 1-4, and step 5's prediction (one
        for a plan clear of the limits, up to sixteen where it cuts), which evaluates the
        rigid-body model itself along the predicted path.

        Args:
            q: Measured configuration ``(n,)`` [rad, m].
            dq: Measured coordinate rates ``(n,)`` [rad/s, m/s].
            u: Received command ``(n_u,)``.

        Returns:
            ``(u_safe, clipped)``: the reference in command space (within the velocity limits),
            and whether the box or step 5 cut the command.
        """
        robot = self.robot
        q = robot.check_configuration(q)
        rates = check.vector("dq", dq, robot.n)
        received = robot.check_command(u)
        q_pin = robot.to_pinocchio(q)
        model, data = robot.pinocchio_model, robot.pinocchio_data
        crba = pin.crba(model, data, q_pin)
        effects = self._no_effects
        if self._effort is not None:
            v = self._pinocchio_rates
            v[self._columns] = rates
            effects = pin.nonLinearEffects(model, data, q_pin, v)
        if not self._effort_box:  # the box of command_box at the decoupled lag's rest
            rest = q.copy()
            rest[: robot.n_a] += rates[: robot.n_a] / self.bandwidth
            self._lower[:], self._upper[:] = self._limits.box(
                rest, self.control_dt, self.ddq_max, None
            )
        mapping = robot.command_map(q)  # dq = G(q) u
        boxed = np.empty(robot.n_u)
        work, vectors = self._work, self._vectors
        parts = guard_kernels()
        clipped = parts["_prepare"](
            q,
            rates,
            received,
            crba,
            effects,
            self._columns,
            mapping,
            self._table,
            self._matrices,
            self._scalars,
            self._flags,
            work,
            vectors,
            self._lower,
            self._upper,
            boxed,
        )
        # The inverses are NumPy's (LAPACK's gesv, as every run so far has used it).
        solved = np.linalg.solve(work[kernel.WORK_DAMPED], work[kernel.WORK_GAIN])
        inverse = self._command_inverse(mapping)  # G^+
        steps = self._powers
        parts["_servo_steps"](
            solved,
            mapping,
            inverse,
            rates,
            self._table,
            self._matrices,
            self._scalars,
            steps,
            work,
            vectors,
        )
        solve = np.linalg.inv(work[kernel.WORK_LAST])  # (I - D^N)^-1
        safe = np.empty(robot.n_u)
        saturated = parts["_reference"](
            solve,
            inverse,
            rates,
            self._lower,
            self._upper,
            steps,
            self._table,
            self._scalars,
            self._flags,
            work,
            vectors,
            safe,
        )
        if saturated:
            parts["_effort_period"](
                np.linalg.inv(work[kernel.WORK_DAMPED]),  # (B + h F_v)^-1
                inverse,
                rates,
                self._table,
                self._scalars,
                self._shares,
                self.substeps,
                work,
                vectors,
                safe,
            )
        planned = safe.copy()
        self.last_check = int(
            parts["_checked"](
                q,
                rates,
                self._chain_index,
                self._chain_values,
                self._gravity,
                mapping,
                inverse,
                self.last_reference,
                self._table,
                self._scalars,
                self._flags,
                work,
                vectors,
                safe,
            )
        )
        fractions = vectors[kernel.VECTOR_FRACTIONS]
        self.last_fraction = min(float(fractions[0]), float(fractions[1]))
        self.last_command = boxed
        self.last_reference = safe.copy()
        self.last_plan = planned
        changed = self.last_check > 0 and bool(np.any(safe != planned))
        return safe, bool(clipped) or changed

    def _steps(self, inertia: FloatArray) -> FloatArray:
        """``D^k`` for ``k = 1..N`` ``(N, n, n)`` for the inertia ``B(q)``, in NumPy.

        The powers that :meth:`limit`'s compiled part computes (the same operations), for
        checking the servo model against the plant.
        """
        damping_step, identity = self._matrices
        gain = self.bandwidth * np.diag(inertia) + self._viscous  # K
        damped = inertia + damping_step  # B + h F_v
        one = identity - self.physics_dt * np.linalg.solve(damped, np.diag(gain))
        powers = np.empty((self.substeps, *one.shape))
        powers[0] = one
        for k in range(1, self.substeps):
            powers[k] = powers[k - 1] @ one
        return powers

    def _command_inverse(self, mapping: FloatArray) -> FloatArray:
        """``G(q)^+`` ``(n_u, n)``: the inverse when ``G`` is square."""
        if mapping.shape[0] == mapping.shape[1]:
            return np.asarray(np.linalg.inv(mapping))
        return np.asarray(np.linalg.pinv(mapping))
