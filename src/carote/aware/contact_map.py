"""The map of contacts: virtual obstacles where the robot touched something it did not know."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from carote.aware.contact_event import ContactEvent
from carote.aware.params import ContactAwareParams
from carote.validation import FloatArray

if TYPE_CHECKING:
    from carote.control import Obstacle

__all__ = ["ContactMap", "MappedObstacle"]


@dataclass(frozen=True)
class MappedObstacle:
    """A sphere inserted where a contact was detected.

    Attributes:
        center_m: Centre, world [m] ``(3,)``: behind the estimated contact point, against the
            estimated force ``F`` (which pushes the robot away from what it touched),
            ``c = p - r F / |F|``, so the sphere's surface passes through ``p``.
        radius_m: Radius [m].
        link: The isolated link that touched it.
        first_s: Time of the first contact that mapped it [s].
        last_s: Time of the last contact that confirmed it [s].
    """

    center_m: FloatArray
    radius_m: float
    link: str
    first_s: float
    last_s: float

    def obstacle(self, index: int) -> Obstacle:
        """The controller's model of it (:class:`carote.control.Obstacle`, a sphere)."""
        from carote.control import Obstacle, Sphere

        return Obstacle(Sphere(self.radius_m), self.center_m.copy(), f"mapped_{index}")


class ContactMap:
    """Mapped obstacles with a remember policy: forgotten ``remember_s`` after last confirmed.

    Args:
        params: Radius, merge distance, memory and capacity.
    """

    def __init__(self, params: ContactAwareParams) -> None:
        """Start empty."""
        self.params = params
        self.entries: list[MappedObstacle] = []

    def insert(self, event: ContactEvent) -> MappedObstacle:
        """Map ``event``: refresh a sphere within the merge distance, or add one.

        Returns:
            The sphere that now holds the contact.
        """
        p = self.params
        force = event.force_world_n
        norm = float(np.linalg.norm(force))
        direction = force / norm if norm > 1e-9 else np.zeros(3)
        center = event.point_world_m - p.mapped_radius_m * direction
        for index, entry in enumerate(self.entries):
            if float(np.linalg.norm(entry.center_m - center)) < p.merge_distance_m:
                refreshed = MappedObstacle(
                    entry.center_m, entry.radius_m, entry.link, entry.first_s, event.time_s
                )
                self.entries[index] = refreshed
                return refreshed
        added = MappedObstacle(center, p.mapped_radius_m, event.link, event.time_s, event.time_s)
        self.entries.append(added)
        if len(self.entries) > p.max_mapped:
            self.entries.pop(0)
        return added

    def refresh(self, time_s: float) -> None:
        """Mark the most recent sphere confirmed at ``time_s`` [s] (a contact goes on)."""
        if self.entries:
            last = self.entries[-1]
            self.entries[-1] = MappedObstacle(
                last.center_m, last.radius_m, last.link, last.first_s, time_s
            )

    def move_back(
        self, entry: MappedObstacle, distance_m: float, direction: FloatArray
    ) -> MappedObstacle:
        """Move ``entry`` by ``distance_m`` [m] against ``direction`` (away from the robot).

        Args:
            entry: A sphere of the map.
            distance_m: How far [m].
            direction: The robot's side of the sphere, e.g. the estimated force on the robot or
                the separating normal from the sphere to a link (normalized here).

        Returns:
            The moved sphere (``entry`` itself if it is not in the map or ``direction`` is 0).
        """
        norm = float(np.linalg.norm(direction))
        index = next((i for i, e in enumerate(self.entries) if e is entry), None)
        if norm < 1e-9 or index is None:
            return entry
        center = entry.center_m - distance_m * direction / norm
        moved = MappedObstacle(center, entry.radius_m, entry.link, entry.first_s, entry.last_s)
        self.entries[index] = moved
        return moved

    def forget(self, time_s: float) -> None:
        """Drop the spheres not confirmed within ``remember_s`` of ``time_s`` [s]."""
        keep = self.params.remember_s
        self.entries = [e for e in self.entries if time_s - e.last_s <= keep]

    def obstacles(self) -> list[Obstacle]:
        """The controller's obstacles, one sphere per entry."""
        return [entry.obstacle(index) for index, entry in enumerate(self.entries)]
