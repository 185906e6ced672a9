"""The console's contact alarm: the contact monitor on the plant's physics steps, detection only.

Each control period the loop hands :class:`ContactAlarm` the plant's
:attr:`carote.sim.YoubotPlant.last_period`, as ``carote experiment carote`` does: the momentum
observer (eq. 2.29) runs at the physics rate on the arm joints and the calibrated detector
(:func:`carote.experiments.carote_calibration.calibrated_detector`) flags, isolates and locates
a contact (:class:`carote.aware.ContactMonitor`). The console does not react to it (the
reaction is ``carote experiment carote``'s); the alarm only says what the monitor sees.

The status line shows ``contact: <link> (<force> N)`` while the detector fires and for
:data:`HOLD_S` of simulated time after its last detection (a contact of one period would
otherwise be gone before the page refreshes), and ``contacts: none`` otherwise.

Cost: detection is about 0.2 ms a control period (five physics steps), but locating the contact
on the link's surface (:func:`carote.observers.locate_contact`, the estimate of the point and
the force) takes about 6 ms, which would break the 100 Hz loop if it ran every period of a
lasting contact. So a contact is located at its first detection and again at most every
:data:`LOCATE_EVERY_S` while it lasts; in between, the observer still runs every physics step
and the detector checks every residual (the same thresholds and joint-limit masking as
:meth:`carote.aware.ContactMonitor.update`), which keeps the alarm raised.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from carote.aware import ContactEvent
    from carote.observers import ContactDetector
    from carote.robots import MobileManipulator
    from carote.sim import PhysicsTrace
    from carote.validation import FloatArray

__all__ = [
    "HOLD_S",
    "LIMIT_MARGIN_RAD",
    "LOCATE_EVERY_S",
    "NO_CONTACT_TEXT",
    "AlarmState",
    "ContactAlarm",
]

#: How long [s] (simulated) the status line keeps showing a contact after its last detection.
HOLD_S = 0.5

#: Shortest time [s] (simulated) between two locations of a lasting contact.
LOCATE_EVERY_S = 0.2

#: An arm joint this close [rad] to a position limit is left out of detection (the limit's
#: reaction torque is not a contact), as in :class:`carote.aware.ContactMonitor`.
LIMIT_MARGIN_RAD = 0.01

#: The status text while no contact is detected.
NO_CONTACT_TEXT = "contacts: none"


@dataclass(frozen=True)
class AlarmState:
    """The alarm after one control period.

    Attributes:
        time_s: End of the period [s] (simulated).
        in_contact: Whether the detector fired during the period.
        event: The newest located contact (``None`` before the first detection).
        shown: Whether the status line shows ``event`` (the detector fired within
            :data:`HOLD_S`).
        last_detection_s: End of the last period in which the detector fired [s] (``-inf``
            before the first).
    """

    time_s: float
    in_contact: bool
    event: ContactEvent | None
    shown: bool
    last_detection_s: float = float("-inf")


class ContactAlarm:
    """A :class:`carote.aware.ContactMonitor` fed once per control period, and its status text.

    Args:
        robot: The robot.
        detector: The calibrated detector.
        physics_dt: The physics step [s].
        hold_s: How long a contact stays on the status line after its last detection [s].
        locate_every_s: Shortest time between two locations of a lasting contact [s].

    Attributes:
        monitor: The contact monitor.
        detections: Periods in which the detector fired, since :meth:`reset`.
        links: The links of every contact detected since :meth:`reset`, in order, without
            repetitions next to each other.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        detector: ContactDetector,
        physics_dt: float,
        hold_s: float = HOLD_S,
        locate_every_s: float = LOCATE_EVERY_S,
    ) -> None:
        """Build the monitor; :meth:`reset` it with the first measured state before use."""
        from carote.aware import ContactMonitor

        self.monitor = ContactMonitor(
            robot, detector, physics_dt, limit_margin_rad=LIMIT_MARGIN_RAD
        )
        self.detector = detector
        self.hold_s = hold_s
        self.locate_every_s = locate_every_s
        n_a = robot.n_a
        self._n_a = n_a
        self._lower_rad = robot.position_lower[:n_a] + LIMIT_MARGIN_RAD
        self._upper_rad = robot.position_upper[:n_a] - LIMIT_MARGIN_RAD
        self.detections = 0
        self.links: list[str] = []
        self._state = AlarmState(0.0, False, None, False)

    def reset(self, q: FloatArray, dq: FloatArray, time_s: float = 0.0) -> None:
        """Start again at the measured configuration ``q`` and rates ``dq`` (no contact)."""
        self.monitor.reset(q, dq)
        self.detections = 0
        self.links = []
        self._state = AlarmState(time_s, False, None, False)

    def update(self, trace: PhysicsTrace) -> AlarmState:
        """Observe one control period's physics steps; returns the alarm's new state."""
        previous = self._state
        time_s = float(trace.time[-1])
        event = previous.event
        if event is None or time_s - event.time_s >= self.locate_every_s:
            _, located = self.monitor.update(trace)  # detects, and locates on a detection
            fired = located is not None
            if located is not None:
                event = located
                if not self.links or self.links[-1] != located.link:
                    self.links.append(located.link)
        else:  # a contact located moments ago: detect only
            fired = self._detects(self.monitor.residuals(trace), trace)
        last = time_s if fired else previous.last_detection_s
        self.detections += fired
        shown = event is not None and time_s - last <= self.hold_s
        self._state = AlarmState(time_s, fired, event, shown, last)
        return self._state

    def _detects(self, residual_nm: FloatArray, trace: PhysicsTrace) -> bool:
        q_arm = trace.q[:, : self._n_a]
        free = (q_arm > self._lower_rad) & (q_arm < self._upper_rad)
        seen = np.where(free, residual_nm, 0.0)
        return any(self.detector.detect(row).contact for row in seen)

    @property
    def state(self) -> AlarmState:
        """The newest state (immutable; safe to read from any thread)."""
        return self._state

    def status(self) -> str:
        """The status text: ``contact: <link> (<force> N)``, or :data:`NO_CONTACT_TEXT`."""
        state = self._state
        event = state.event
        if not state.shown or event is None:
            return NO_CONTACT_TEXT
        force_n = float(np.linalg.norm(event.force_world_n))
        return f"**contact: {event.link} ({force_n:.1f} N)**"
