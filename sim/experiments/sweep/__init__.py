"""Sweeps: a grid of scenarios x seeds x sun angles, every algorithm on each, resumable and parallel.

A sweep is described by a :class:`SweepSpec` (read from TOML by :func:`load_sweep`, or built in code
as ``rover reproduce`` does). It expands into :class:`Item` s, one per (scenario, seed, sun
azimuth); an item runs *every* algorithm on one prepared problem (the cost tables are built once,
the single paths can be judged against the Pareto front of the same problem, and identical cell
paths are simulated once) and yields one :class:`Row` per algorithm.

Results go to ``<out>/results-<fingerprint>.jsonl``: one JSON record per finished item, appended and
flushed as soon as the item finishes, in completion order (and synced to disk at most a second
later, and at the end). The fingerprint hashes everything that
changes an item's result (algorithms, simulation on/off, Pareto options, corner rule, and the
content of the planner, rover data, calibration, simulator and rover model files), not the grid: a
rerun, or a grown grid, skips the items already in the file; another configuration or another
version of the code writes another file. A truncated last line (a killed run) is ignored.

Items run in this process (one worker), over local processes (``concurrent.futures``, ``spawn``),
or on Ray (``backend="ray"``; imported lazily). Rows come back sorted by item id (natural order,
``paper-sim:2`` before ``paper-sim:10``) and then by the spec's algorithm order, so the rows are the
same whatever the backend and worker count; the wall-clock fields (:data:`WALL_CLOCK_FIELDS`) are
the only ones that differ and :meth:`Row.identity` leaves them out.

TOML format::

    name = "example"                      # optional
    algorithms = ["astar", "astar-norm", "astar-po", "pareto"]
    simulate = false                      # drive every distinct path in MuJoCo
    corner_cutting = false
    [pareto]                              # optional
    objectives = ["length", "climb"]      # default: length, energy, solar with a solar criterion,
    epsilon = 0.0                         #          else length, climb
    [[grid]]                              # one or more; or scenarios/seeds/sun_azimuth_deg at top level
    scenarios = ["paper-sim:0-79", "mars", "maps/site.toml"]   # A-B and A-B/S ranges for paper-sim
    seeds = [0, 1]                        # or a count: seeds = 2 means [0, 1]
    sun_azimuth_deg = [70, 250]           # optional; default: each scenario's own sun
"""


from sim.experiments.sweep.backends import run_sweep
from sim.experiments.sweep.spec import (
    INPUT_FILES,
    RAY_MISSING,
    Item,
    SweepConfig,
    SweepSpec,
    expand_scenarios,
    input_files,
    inputs_digest,
    load_sweep,
    make_spec,
    natural_key,
)
from sim.experiments.sweep.store import (
    Finished,
    Row,
    SweepOutcome,
    finish_item,
    item_entry,
    item_entry_json,
    load_results,
    results_line,
    results_path,
    run_item,
)

__all__ = ["INPUT_FILES", "RAY_MISSING", "Finished", "Item", "Row", "SweepConfig", "SweepOutcome", "SweepSpec",
           "expand_scenarios", "finish_item", "input_files", "inputs_digest", "item_entry", "item_entry_json",
           "load_results", "load_sweep", "make_spec", "natural_key", "results_line", "results_path", "run_item",
           "run_sweep"]
