"""The youBot in MuJoCo as a plant for velocity-level controllers.

:class:`YoubotPlant` reads the state in CAROTE's coordinate order, takes a command ``u`` (arm joint
rates, base twist in the base frame) and advances the physics. Every joint is a velocity servo:
``tau = qfrc_bias + tau_f(dq_ref) + omega B_ii (dq_ref - dq)``, clipped to the joint's effort limit
and recomputed at every physics step (``B_ii`` the joint's own inertia, ``omega`` the servo
bandwidth, so light and heavy joints respond alike and the discrete loop stays stable;
``tau_f(dq_ref) = F_v dq_ref + F_s tanh(dq_ref / 0.01 rad/s)`` feeds the joint's own friction
forward, as a drive's integral action would, so the servos track despite the MJCF's ``damping``
and ``frictionloss``); the joint torques the observer issue needs are the ones the simulation
applied.

A momentum observer runs at the physics rate while the controller runs at the control period:
after each :meth:`YoubotPlant.step`, :attr:`YoubotPlant.last_period` holds every physics step of
that period (a :class:`PhysicsTrace`), and callbacks can act before and read after each step
(an external push through ``xfrc_applied``, the true contact torques).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote import validation as check
from carote.errors import ConfigurationError
from carote.robots.mobile_manipulator import MobileManipulator
from carote.robots.youbot import youbot
from carote.sim._plant_kernel import plant_kernels
from carote.sim.gl_platform import choose_gl_platform
from carote.validation import FloatArray

__all__ = ["PhysicsTrace", "PlantState", "YoubotPlant"]

#: Rate [rad/s or m/s] over which the servo's Coulomb feed-forward changes sign (a smooth sgn).
FRICTION_SIGN_WIDTH = 0.01

#: A callback run around each physics step; it receives the ``mujoco.MjData`` of the plant.
PhysicsCallback = Callable[[object], None]


@dataclass(frozen=True)
class PlantState:
    """Sampled state: time [s], configuration ``q`` and rates ``dq`` (CAROTE order), torques."""

    time: float
    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    target: FloatArray


@dataclass(frozen=True)
class PhysicsTrace:
    """Every physics step of one control period, in CAROTE's coordinate order.

    Row ``k`` holds the state at the *end* of physics step ``k`` and the generalized force applied
    *during* it, so a discrete observer started at the period's first state consumes
    ``(q[k], dq[k], tau[k])`` in order.

    Attributes:
        time: End time of each step ``(K,)`` [s].
        q: Configuration after each step ``(K, n)`` [rad, m].
        dq: Coordinate rates after each step ``(K, n)`` [rad/s, m/s].
        tau: Actuator force applied during each step ``(K, n)`` [N m, N] (``qfrc_actuator``).
    """

    time: FloatArray
    q: FloatArray
    dq: FloatArray
    tau: FloatArray


class YoubotPlant:
    """MuJoCo youBot driven by velocity commands at a control period of ``control_dt`` [s]."""

    def __init__(
        self,
        model: object,
        control_dt: float = 0.01,
        servo_bandwidth: float = 60.0,
        robot: MobileManipulator | None = None,
    ) -> None:
        """Wrap a compiled scene and place the robot at its home configuration.

        Args:
            model: ``mujoco.MjModel`` from :func:`carote.sim.build_youbot_scene`.
            control_dt: Control period [s]; a whole multiple of the physics step.
            servo_bandwidth: Bandwidth ``omega`` [rad/s] of the joint velocity servos;
                ``omega * physics_dt`` must stay below 0.5.
            robot: CAROTE model of the same robot (default :func:`carote.robots.youbot`).

        Raises:
            ConfigurationError: ``control_dt`` is not a multiple of the physics step, or the
                servo bandwidth is too high for it.
        """
        choose_gl_platform()  # MuJoCo reads MUJOCO_GL on its first import
        import mujoco

        self.model = model
        self.data = mujoco.MjData(model)
        self.robot = robot or youbot()
        physics_dt = float(model.opt.timestep)  # type: ignore[attr-defined]
        steps = round(check.scalar("control_dt", control_dt, minimum=0.0, strict=True) / physics_dt)
        if steps < 1 or abs(steps * physics_dt - control_dt) > 1e-9:
            raise ConfigurationError(
                f"control_dt ({control_dt} s) must be a multiple of the physics step ({physics_dt} s)"
            )
        self.control_dt = control_dt
        self._substeps = steps
        names = self.robot.joint_names
        self._qpos = np.array([model.jnt_qposadr[model.joint(n).id] for n in names])  # type: ignore[attr-defined]
        self._dof = np.array([model.jnt_dofadr[model.joint(n).id] for n in names])  # type: ignore[attr-defined]
        self._actuators = np.array([model.actuator(f"motor_{n}").id for n in names])  # type: ignore[attr-defined]
        #: Torque / force limit [N m, N] of each coordinate's motor, in CAROTE's order.
        self.effort_limits = np.asarray(model.actuator_ctrlrange)[self._actuators, 1]  # type: ignore[attr-defined]
        bandwidth = check.scalar("servo_bandwidth", servo_bandwidth, minimum=0.0, strict=True)
        if bandwidth * physics_dt > 0.5:
            raise ConfigurationError(
                f"servo_bandwidth * physics_dt must stay below 0.5 for a stable servo, got "
                f"{bandwidth * physics_dt:.3g}"
            )
        self._bandwidth = bandwidth
        self._inertia = np.zeros((model.nv, model.nv))  # type: ignore[attr-defined]
        self._viscous = np.asarray(model.dof_damping)[self._dof]  # type: ignore[attr-defined]
        self._coulomb = np.asarray(model.dof_frictionloss)[self._dof]  # type: ignore[attr-defined]
        self._target_site = model.site("target").id  # type: ignore[attr-defined]
        self._reference = np.zeros(self.robot.n)
        self._trace_time = np.zeros(steps)
        self._trace_q = np.zeros((steps, self.robot.n))
        self._trace_dq = np.zeros((steps, self.robot.n))
        self._trace_tau = np.zeros((steps, self.robot.n))
        self.reset(self.robot.home())

    @property
    def servo_bandwidth(self) -> float:
        """Bandwidth ``omega`` [rad/s] of the joint velocity servos."""
        return self._bandwidth

    @property
    def physics_dt(self) -> float:
        """The physics time step [s]."""
        return float(self.model.opt.timestep)  # type: ignore[attr-defined]

    @property
    def last_period(self) -> PhysicsTrace:
        """The physics steps of the last :meth:`step` (copies; zeros before the first one)."""
        return PhysicsTrace(
            time=self._trace_time.copy(),
            q=self._trace_q.copy(),
            dq=self._trace_dq.copy(),
            tau=self._trace_tau.copy(),
        )

    def reset(self, q: npt.ArrayLike) -> PlantState:
        """Place the robot at ``q`` at rest and time zero."""
        import mujoco

        q = self.robot.check_configuration(q)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = q
        mujoco.mj_forward(self.model, self.data)
        self._reference = np.zeros(self.robot.n)
        return self.state()

    def state(self) -> PlantState:
        """The current state (copies)."""
        data = self.data  # fancy indexing copies
        return PlantState(
            time=float(data.time),
            q=data.qpos[self._qpos],
            dq=data.qvel[self._dof],
            tau=data.ctrl[self._actuators],
            target=np.array(data.site_xpos[self._target_site]),
        )

    def step(
        self,
        u: npt.ArrayLike,
        before_physics_step: PhysicsCallback | None = None,
        after_physics_step: PhysicsCallback | None = None,
    ) -> PlantState:
        """Hold command ``u`` (``(n_u,)``, CAROTE order) for one control period.

        Args:
            u: Command ``(dq_a, u_b)``.
            before_physics_step: Called with the ``MjData`` before each physics step, after the
                servo torques are set (e.g. to write ``xfrc_applied``).
            after_physics_step: Called with the ``MjData`` after each physics step (its constraint
                forces are those of the step just taken).

        Returns:
            The state at the end of the period; :attr:`last_period` holds every physics step.
        """
        import mujoco

        command = self.robot.check_command(u)
        q = self.data.qpos[self._qpos]  # a copy (fancy indexing)
        # The base servo tracks world-frame coordinate rates: dq_b = G(q_b) u_b (eq. 2.2).
        self._reference = self.robot.command_map(q) @ command
        mujoco.mj_fullM(self.model, self.data, self._inertia)
        gains = self._bandwidth * np.diag(self._inertia)[self._dof]
        reference = self._reference
        friction = self._viscous * reference + self._coulomb * np.tanh(
            reference / FRICTION_SIGN_WIDTH
        )
        data = self.data
        kernels = plant_kernels()
        drive, record = kernels["_drive"], kernels["_record"]
        # The MjData arrays are fixed buffers: their views are taken once per period.
        qpos, qvel, qfrc_bias = data.qpos, data.qvel, data.qfrc_bias
        ctrl, qfrc_actuator = data.ctrl, data.qfrc_actuator
        dof, positions, actuators = self._dof, self._qpos, self._actuators
        effort = self.effort_limits
        for k in range(self._substeps):
            drive(qfrc_bias, qvel, dof, friction, gains, reference, effort, actuators, ctrl)
            if before_physics_step is not None:
                before_physics_step(data)
            mujoco.mj_step(self.model, data)
            record(
                data.time,
                qpos,
                qvel,
                qfrc_actuator,
                positions,
                dof,
                k,
                self._trace_time,
                self._trace_q,
                self._trace_dq,
                self._trace_tau,
            )
            if after_physics_step is not None:
                after_physics_step(data)
        return self.state()
