"""The contact-aware orbit controller (CAROTE's closed loop, thesis chapter 1; issue 15).

Around an unchanged :class:`carote.teleop.OrbitController`, each control period:

1. **detect**: :class:`~carote.aware.monitor.ContactMonitor` runs the momentum observer over the
   physics steps of the period just simulated, thresholds and isolates the contact link and
   estimates the contact point and force;
2. **map**: a detected contact becomes a sphere of :class:`~carote.aware.contact_map.ContactMap`
   (merged with a nearby one, forgotten ``remember_s`` after its last confirmation);
3. **recover**: the mapped spheres join the scene's known obstacles in the controller's obstacle
   set, where the collision level (eq. 3.5) holds them at the top of the stack while the orbit
   task goes on below it, with no operator input; and while any is mapped the self-motion cost
   changes from the manipulability alone to the linear combination of the manipulability and
   the clearance potentials of eq. 2.69 (``clearance_gain``,
   :class:`carote.teleop.self_motion.ClearanceMotion`), as chapter 1 describes CAROTE's
   control block;
4. **reflex**: for ``reflex_s`` after an episode's first detection (and, up to
   ``reflex_while_detected_s``, for as long as the detector keeps firing) the command is
   corrected (:func:`~carote.aware.reflex.reflex_command`) so that the contact point no longer
   moves into   the obstacle and backs off along the estimated force;
5. **tell**: the :class:`~carote.aware.contact_event.ReactionState` of the period.

The detection of the period just simulated acts at the next command: the reaction takes one
control period after the physics step that crossed the threshold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from carote.aware.contact_event import ContactEvent, ReactionState
from carote.aware.contact_map import ContactMap
from carote.aware.params import ContactAwareParams
from carote.aware.reflex import reflex_command

if TYPE_CHECKING:
    from carote.aware.monitor import ContactMonitor
    from carote.control import Obstacle
    from carote.sim import PhysicsTrace
    from carote.teleop import ControlOutput, OrbitCommand, OrbitController
    from carote.validation import FloatArray

__all__ = ["MOVE_BACK_ITERATIONS", "AwareOutput", "ContactAwareController"]

#: Steps of moving a new mapped sphere out of the controller's link shapes (a step can leave it
#: touching another shape).
MOVE_BACK_ITERATIONS = 4


@dataclass(frozen=True)
class AwareOutput:
    """One period of the contact-aware controller.

    Attributes:
        u: The command ``(n_u,)``.
        control: The orbit controller's output (its ``u`` before the reflex).
        reaction: The reaction's state.
    """

    u: FloatArray
    control: ControlOutput
    reaction: ReactionState


class ContactAwareController:
    """Orbit controller plus contact monitor, contact map and reflex.

    Args:
        controller: The orbit controller, built with link shapes (its collision level).
        monitor: The contact monitor (``None`` with ``params.enabled`` false).
        params: The reaction's parameters.
    """

    def __init__(
        self,
        controller: OrbitController,
        monitor: ContactMonitor | None,
        params: ContactAwareParams | None = None,
    ) -> None:
        """Keep the parts; the map starts empty."""
        self.controller = controller
        self.monitor = monitor
        self.params = params or ContactAwareParams()
        self.map = ContactMap(self.params)
        #: The controller's parameters without a contact (the pure-manipulability self-motion).
        self.free_params = controller.params
        self.event: ContactEvent | None = None
        self._last_contact_s = -np.inf
        self._episode = False
        self._pending: ContactEvent | None = None
        self._reflex_since_s = -np.inf

    def observe(self, trace: PhysicsTrace) -> tuple[FloatArray | None, bool]:
        """Feed the physics steps of the period just simulated; ``(residuals, detected)``.

        The first detection of an episode (periods with a detection in a row) starts the reflex;
        the contact is mapped from the episode's detection ``map_delay_s`` later (the residual
        has grown by then: the isolation and the point are more reliable). Later detections of
        the same episode only keep its sphere remembered (the residual decays over ``1/K``
        after the contact ends, and the point estimated from a decaying residual drifts).
        """
        if self.monitor is None or not self.params.enabled:
            return None, False
        residuals, event = self.monitor.update(trace)
        if event is None:
            self._episode = False
            return residuals, False
        # A new episode right after a reflex is the reflex's own accelerations as often as a
        # new contact: within ``refractory_s`` it only refreshes the last sphere.
        fresh = event.time_s - self._last_contact_s > self.params.refractory_s
        if not self._episode and fresh:
            self._pending = event
            self.event = event
            self._reflex_since_s = event.time_s
        elif not self._episode and self.params.reflex_on_every_episode:
            self.event = event  # a new push within the refractory time: back off again
            self._reflex_since_s = event.time_s
        elif self._pending is not None and self._as_distal(event, self._pending):
            # The residual has grown: isolate and locate again. A more proximal isolation is
            # kept out: the reflex's own decelerations load the proximal joints most.
            self._pending = event
            self.event = event
        elif self.params.reflex_while_detected_s > 0.0:
            self.event = event  # a contact that goes on: the reflex follows its latest estimate
        self._episode = True
        self._last_contact_s = event.time_s
        self.map.refresh(event.time_s)
        return residuals, True

    def _inflation_m(self, link: str) -> float:
        """How much larger [m] the controller's shape of ``link`` is than the true link."""
        from carote.aware.monitor import LINK_SURFACE_RADIUS_M

        radii = [
            float(getattr(shape.shape, "radius", LINK_SURFACE_RADIUS_M))
            for shape in self.controller.links
            if shape.frame == link
        ]
        return max(0.0, min(radii, default=LINK_SURFACE_RADIUS_M) - LINK_SURFACE_RADIUS_M)

    def _as_distal(self, event: ContactEvent, than: ContactEvent) -> bool:
        """Whether ``event`` is isolated on a joint at least as distal as ``than``'s."""
        names = self.controller.robot.arm_joint_names
        if event.joint not in names or than.joint not in names:
            return True
        return names.index(event.joint) >= names.index(than.joint)

    def _map_pending(self, q: FloatArray) -> None:
        """Insert the pending contact, moved out of the controller's link shapes.

        The contact point lies on the link's true surface; the controller's link shapes are
        larger, so a sphere whose surface passes through the point starts inside them. With
        ``initial_clearance_m`` finite, the sphere is moved away from the nearest link shape
        along the separating normal (not along the estimated force, whose direction is only
        approximate) until the controller's clearance from it is that much, in at most
        :data:`MOVE_BACK_ITERATIONS` steps; ``-inf`` leaves it through the contact point.
        """
        from carote.control import clearances

        event = self._pending
        if event is None:
            return
        if self._episode and event.time_s - self._reflex_since_s < self.params.map_delay_s:
            return  # wait for the residual to settle before isolating the contact
        self._pending = None
        entry = self.map.insert(event)
        links = self.controller.links
        if not links or not np.isfinite(self.params.initial_clearance_m):
            return
        for _ in range(MOVE_BACK_ITERATIONS):
            pairs = clearances(self.controller.robot, q, links, [entry.obstacle(0)])
            nearest = min(pairs, key=lambda c: c.distance)
            shift = self.params.initial_clearance_m - nearest.distance
            if self.params.clear_true_links:  # the target is on the true link's surface
                shift -= self._inflation_m(nearest.link)
            if shift <= 1e-4:
                return
            entry = self.map.move_back(entry, shift, nearest.normal)

    def _cautious(self, u: FloatArray) -> FloatArray:
        """``u`` scaled uniformly so no command exceeds ``caution_speed_scale`` of its limit."""
        scale = self.params.caution_speed_scale
        if scale >= 1.0:
            return u
        ratio = float(np.max(np.abs(u) / self.controller.robot.velocity_limit))
        if ratio <= scale:
            return u
        slowed: FloatArray = u * (scale / ratio)
        return slowed

    def switch_self_motion(self, contact: bool) -> None:
        """Self-motion: manipulability alone, or with the clearance potentials once mapped."""
        gain = self.params.clearance_gain if contact else self.free_params.clearance_gain
        influence = (
            self.params.clearance_influence_m if contact else self.free_params.clearance_influence_m
        )
        current = self.controller.params
        if current.clearance_gain != gain or current.clearance_influence_m != influence:
            self.controller.params = replace(
                current, clearance_gain=gain, clearance_influence_m=influence
            )

    def step(
        self,
        q: FloatArray,
        command: OrbitCommand,
        target: FloatArray | None,
        dt: float,
        time_s: float,
        obstacles: Sequence[Obstacle] = (),
        in_contact: bool = False,
    ) -> AwareOutput:
        """One control period at time ``time_s`` [s] (see the module docstring).

        Args:
            q: Measured configuration ``(n,)``.
            command: The operator's command.
            target: The localized target [m] (``None``: lost).
            dt: Control period [s].
            time_s: Time of the period's start [s].
            obstacles: The obstacles the controller knows from the start.
            in_contact: Whether :meth:`observe` detected a contact in the last period.
        """
        from carote.kinematics import point_jacobian

        enabled = self.monitor is not None and self.params.enabled
        if enabled:
            self._map_pending(q)
            self.map.forget(time_s)
        mapped: list[Obstacle] = self.map.obstacles() if enabled else []
        if enabled:
            self.switch_self_motion(bool(mapped))
            # Recovering around a mapped contact, the self-motion is what carries the arm
            # clear: a held command does not stop it then.
            self.controller.hold_self_motion = not mapped
        control = self.controller.step(q, command, target, dt, obstacles=[*obstacles, *mapped])
        u = control.u
        if enabled and mapped and time_s - self._last_contact_s <= self.params.caution_s:
            u = self._cautious(u)
            self.controller.forget_solution()  # the next trade must not pull back toward it
        removed = 0.0
        event = self.event
        since = time_s - self._reflex_since_s
        held = in_contact and since <= self.params.reflex_while_detected_s
        reflex = enabled and event is not None and (since <= self.params.reflex_s or held)
        if reflex and event is not None:
            robot = self.controller.robot
            from carote.kinematics import frame_pose

            pose = frame_pose(robot, q, event.link)
            offset = pose[:3, :3].T @ (event.point_world_m - pose[:3, 3])
            J = point_jacobian(robot, q, event.link, offset)  # (3, n_u)
            result = reflex_command(u, J, event.force_world_n, self.params.backoff_speed_m_s)
            u, removed = result.u, result.removed_speed_m_s
            self.controller.forget_solution()
        phase = "reflex" if reflex else ("recovering" if mapped else "free")
        state = ReactionState(phase, in_contact, event, len(mapped), removed)
        return AwareOutput(u, control, state)
