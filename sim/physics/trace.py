"""The record of one simulated episode: summary numbers plus time series buffered in NumPy.

This is the contract between the episode runner (``sim/episode.py``), the comparison table and
JSON (``sim/compare.py``) and the rerun recording (``sim/recording.py``). Every series has one
row per recorded control step; ``time_s`` is the ``sim_time`` timeline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Episode outcomes.
OUTCOMES = ("reached", "tipped", "stuck", "timeout", "left-map", "unstable", "blocked")


@dataclass(frozen=True, eq=False)
class EpisodeTrace:
    """One rover episode along one planned path.

    Summary fields are SI with units in their names. Series (all length ``T``):
    ``time_s``, ``position_m`` (T, 3), ``quat_xyzw`` (T, 4, body to world), ``wheel_power_w``
    (mechanical, motoring only), ``energy_j`` (cumulative mechanical), ``electrical_energy_j``
    (cumulative), ``planned_energy_j`` (cumulative prediction at the same progress along the
    path), ``incidence`` (simulated panel incidence), ``planned_incidence``, ``speed_mps``,
    ``cross_track_m``.

    ``extras`` holds what a ground-truth world adds to the episode (``hazard_contacts``,
    ``drivable_contacts``; with replanning the replans, sensed cells, executed cells, ...); it is
    empty when the map is the world, so such an episode's JSON is what it always was.
    ``timeline`` holds the navigator's events over simulated time (scans with their hits and the
    belief's changes, replans with their paths) for the recording; it is not part of the JSON.
    """

    algorithm: str
    path_index: int
    cells: np.ndarray
    outcome: str
    reason: str
    distance_m: float
    energy_j: float
    electrical_energy_j: float
    solar_incidence: float | None
    solar_incidence_distance: float | None
    duration_s: float
    max_cross_track_m: float
    rms_cross_track_m: float
    rock_contacts: int
    max_tilt_deg: float
    series: dict[str, np.ndarray] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)
    timeline: list[dict[str, Any]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """The ``simulated`` object of ``rover.run/1``."""
        return {
            "distance_m": self.distance_m,
            "energy_j": self.energy_j,
            "electrical_energy_j": self.electrical_energy_j,
            "solar_incidence": self.solar_incidence,
            "solar_incidence_distance": self.solar_incidence_distance,
            "duration_s": self.duration_s,
            "max_cross_track_m": self.max_cross_track_m,
            "rms_cross_track_m": self.rms_cross_track_m,
            "rock_contacts": self.rock_contacts,
            "max_tilt_deg": self.max_tilt_deg,
        }

    @property
    def steps(self) -> int:
        """Number of recorded rows."""
        t = self.series.get("time_s")
        return 0 if t is None else int(len(t))
