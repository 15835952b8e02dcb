"""The seed paper's Table 1 (A. Lavin, "A Pareto Front-Based Multiobjective Path Planning Algorithm").

Values are kept as the strings printed in the paper ("n/a" included), so that a table can show them
exactly as published; :attr:`PaperRow.values` gives them as numbers. The paper's "A*" is this
project's ``astar-norm`` (every criterion min-max normalised over the open list, smallest sum
expanded) and its "A*-PO" is ``astar-po``. The paper ran MATLAB R2013a on an Intel Core i5 laptop,
so its search times compare with ours only as ratios.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Where the numbers come from.
SOURCE = "Lavin, A Pareto Front-Based Multiobjective Path Planning Algorithm, Table 1"

#: Column keys of Table 1 in the paper's order, with the paper's headers.
COLUMNS = (
    ("steps", "F1: Path Length (steps)"),
    ("mean_elevation", "F2: Average Elevation [0:1]"),
    ("solar_incidence", "F3: Solar Incidence [0:1]"),
    ("time_s", "Search Time (seconds)"),
)


@dataclass(frozen=True)
class PaperRow:
    """One row of Table 1, values as printed.

    Attributes
    ----------
    label
        The paper's algorithm name (``A*`` or ``A*-PO``).
    algorithm
        This project's name for it (``astar-norm`` or ``astar-po``).
    environment
        ``Simulation`` (the 80 ``paper-sim`` environments) or ``Mars`` (the case study).
    steps, mean_elevation, solar_incidence, time_s
        The printed values (``"n/a"`` where the paper has no value).
    """

    label: str
    algorithm: str
    environment: str
    steps: str
    mean_elevation: str
    solar_incidence: str
    time_s: str

    @property
    def values(self) -> dict[str, float | None]:
        """The four values as numbers (``None`` for ``n/a``), keyed as :data:`COLUMNS`."""
        return {k: None if getattr(self, k) == "n/a" else float(getattr(self, k)) for k, _ in COLUMNS}


#: Table 1 as printed.
TABLE_1: tuple[PaperRow, ...] = (
    PaperRow("A*", "astar-norm", "Simulation", "31.1", "0.72", "n/a", "0.19"),
    PaperRow("A*-PO", "astar-po", "Simulation", "28.3", "0.65", "n/a", "0.28"),
    PaperRow("A*", "astar-norm", "Mars", "161.4", "0.45", "0.53", "1.21"),
    PaperRow("A*-PO", "astar-po", "Mars", "151.3", "0.39", "0.69", "1.42"),
)


def paper_row(algorithm: str, environment: str) -> PaperRow | None:
    """The published row of ``algorithm`` (project name) in ``environment``, if the paper has one."""
    return next((r for r in TABLE_1 if r.algorithm == algorithm and r.environment == environment), None)
