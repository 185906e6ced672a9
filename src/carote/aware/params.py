"""Parameters of the contact-aware reaction (issue 15): reflex, map and recovery."""

from __future__ import annotations

import math
from dataclasses import dataclass

from carote.errors import ConfigurationError

__all__ = ["ContactAwareParams"]


@dataclass(frozen=True)
class ContactAwareParams:
    """How the contact-aware controller reacts to a detected contact.

    Attributes:
        observer_gain: Gain ``K`` [1/s] of the momentum observer (eq. 2.29): a time constant
            ``1/K``; 50 gives 20 ms, the setting the observer experiment calibrated.
        reflex_s: How long the reflex lasts after the first detection of a contact [s]: the
            commanded motion of the contact point is removed and the point backs off.
        backoff_speed_m_s: Speed [m/s] at which the contact point backs off along the estimated
            force during the reflex; ``backoff_speed_m_s * reflex_s`` is the back-off distance
            (20 mm/s over 0.15 s: 3 mm).
        mapped_radius_m: Radius [m] of the sphere that maps a contact: centred behind the
            contact point, along the estimated force, so its surface passes through the point.
        remember_s: How long a mapped obstacle stays in the controller's obstacle set after it
            was last confirmed [s]; ``inf``: for the whole run.
        merge_distance_m: A new contact closer than this [m] to a mapped sphere's centre
            refreshes that sphere instead of adding one.
        max_mapped: At most this many mapped obstacles; the oldest is forgotten first.
        initial_clearance_m: A mapped sphere is moved away from the controller's link shapes
            (larger than the true links) along the separating normal until they clear it by
            this much [m]; ``-inf``: it stays with its surface through the contact point.
        map_delay_s: The contact is isolated and mapped from the detection this long [s] after
            the first one of an episode (the residual rises with time constant ``1/K``).
        refractory_s: A detection within this time [s] of the previous one maps nothing new
            (the reflex's own decelerations disturb the residual).
        clearance_gain: Gain ``k`` [m^4/s] of the clearance potentials (eq. 2.69) that join the
            manipulability in the self-motion once a contact is mapped
            (:class:`carote.teleop.self_motion.ClearanceMotion`,
            ``OrbitParams.clearance_gain``); the
            manipulability's weight stays ``OrbitParams.manipulability_gain``. 0: the
            self-motion stays pure manipulability and only the collision level avoids.
        clearance_influence_m: Their influence distance ``d0`` [m].
        caution_speed_scale: While an obstacle is mapped and within ``caution_s`` of the last
            detection, the command is scaled down uniformly (its direction kept: every level
            and the self-motion keep their proportions) so that no command exceeds this
            fraction of its velocity limit: a robot that has just met an obstacle it did not
            know moves on slowly, so that a further unseen one is met at a lower speed. 1: off.
        caution_s: How long after the last detection the caution lasts [s].
        clear_true_links: ``initial_clearance_m`` is measured from the true links' surface
            (:data:`carote.aware.LINK_SURFACE_RADIUS_M`) instead of the controller's larger
            shapes: the sphere then stays where the contact was, and the controller's shapes
            start inside it by their excess radius (the collision level pushes them out).
        reflex_while_detected_s: The reflex goes on past ``reflex_s`` for as long as the
            detector keeps firing, up to this long after the episode's first detection [s],
            following the latest estimate of the force; 0: it lasts ``reflex_s``.
        reflex_on_every_episode: A detection episode within ``refractory_s`` of the previous
            one restarts the reflex from its own estimate (it still maps nothing new).
        enabled: ``False``: no observer, no reaction: the orbit controller exactly as it is.
    """

    observer_gain: float = 50.0
    reflex_s: float = 0.15
    backoff_speed_m_s: float = 0.02
    mapped_radius_m: float = 0.04
    remember_s: float = math.inf
    merge_distance_m: float = 0.04
    max_mapped: int = 8
    initial_clearance_m: float = 0.003
    refractory_s: float = 0.3
    map_delay_s: float = 0.02
    clearance_gain: float = 1e-5
    clearance_influence_m: float = 0.08
    caution_speed_scale: float = 0.3
    caution_s: float = 2.0
    reflex_while_detected_s: float = 0.0
    clear_true_links: bool = False
    reflex_on_every_episode: bool = True
    enabled: bool = True

    def __post_init__(self) -> None:
        """Refuse non-positive gains, times, radii and counts.

        Raises:
            ConfigurationError: Naming the field and its valid range.
        """
        positive = {
            "observer_gain": self.observer_gain,
            "reflex_s": self.reflex_s,
            "mapped_radius_m": self.mapped_radius_m,
            "remember_s": self.remember_s,
            "merge_distance_m": self.merge_distance_m,
            "clearance_influence_m": self.clearance_influence_m,
            "caution_speed_scale": self.caution_speed_scale,
        }
        for name, value in positive.items():
            if not value > 0.0:
                raise ConfigurationError(f"ContactAwareParams.{name} must be > 0, got {value!r}")
        if not self.backoff_speed_m_s >= 0.0:
            raise ConfigurationError(
                f"ContactAwareParams.backoff_speed_m_s must be >= 0, got {self.backoff_speed_m_s!r}"
            )
        if not self.clearance_gain >= 0.0:
            raise ConfigurationError(
                f"ContactAwareParams.clearance_gain must be >= 0, got {self.clearance_gain!r}"
            )
        if not self.caution_speed_scale <= 1.0 or not self.caution_s >= 0.0:
            raise ConfigurationError(
                "ContactAwareParams.caution_speed_scale must lie in (0, 1] and caution_s be "
                f">= 0, got {self.caution_speed_scale!r} and {self.caution_s!r}"
            )
        if self.max_mapped < 1:
            raise ConfigurationError(
                f"ContactAwareParams.max_mapped must be >= 1, got {self.max_mapped!r}"
            )
