"""Reproduce the paper's Table 1 with physics columns: environments, rows, aggregation, files, figures.

``rover reproduce`` is a sweep (:mod:`sim.experiments.sweep`) over the paper's two experiments:

* **Simulation** -- the 80 ``paper-sim:K`` environments (18 x 20 cells; for the simulator 1 m cells
  and a relief of :data:`planner.scenarios.PAPER_SIM_RELIEF_M` = 1 m, Earth gravity), the sun at its
  default (azimuth 70 deg, elevation 30 deg) only to measure incidence: the paper's runs had no solar
  criterion;
* **Mars** -- the ``mars`` case study (100 x 100 cells of 1 m, 34.4 m of relief, 30 % rocks, Mars
  gravity) with the sun at azimuth 70 and 250 deg;

each with ``runs`` obstacle-layout seeds (``0 .. runs-1``) and the algorithms ``astar``,
``astar-norm`` (the paper's "A*"), ``astar-po`` ("A*-PO") and ``pareto`` (when installed).

The pipeline writes ``rows.csv`` / ``rows.json`` (one row per environment x algorithm, see
:class:`sim.experiments.sweep.Row`), builds the table from the same rows (:func:`build_table`: means
with sample standard deviations per environment group and algorithm, the paper's rows beside them;
the CSV's floats round-trip, so :func:`read_rows_csv` of the file gives the same table), and writes
``table.md``, ``table.csv``, ``claims.md``, ``reproduce.json`` and PNG figures.
"""


from sim.experiments.reproduce.claims import Claim, claims, claims_markdown
from sim.experiments.reproduce.report import (
    example_item,
    figure_fronts,
    figure_mars,
    figure_paper_sim,
    figures,
    write_report,
)
from sim.experiments.reproduce.spec import (
    ALGORITHMS,
    LABELS,
    MARS_SUN_AZIMUTHS_DEG,
    SCHEMA,
    parse_environments,
    reproduce_spec,
)
from sim.experiments.reproduce.table import (
    STAT_COLUMNS,
    TABLE_HEADERS,
    Stat,
    TableRow,
    build_table,
    environment_groups,
    read_rows_csv,
    rows_json,
    table_markdown,
    write_rows,
    write_rows_csv,
    write_table_csv,
)

__all__ = [
    "ALGORITHMS",
    "Claim",
    "LABELS",
    "MARS_SUN_AZIMUTHS_DEG",
    "SCHEMA",
    "STAT_COLUMNS",
    "Stat",
    "TABLE_HEADERS",
    "TableRow",
    "build_table",
    "claims",
    "claims_markdown",
    "environment_groups",
    "example_item",
    "figure_fronts",
    "figure_mars",
    "figure_paper_sim",
    "figures",
    "parse_environments",
    "read_rows_csv",
    "reproduce_spec",
    "rows_json",
    "table_markdown",
    "write_report",
    "write_rows",
    "write_rows_csv",
    "write_table_csv",
]
