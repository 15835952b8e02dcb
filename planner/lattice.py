"""The heading lattice: search states ``(cell, heading of arrival)`` for objectives with turns.

A move's energy depends on the turn into it (:data:`planner.objectives.HEADING_OBJECTIVES`), so
a search that minimises energy exactly cannot use cells as states. The lattice's states are

* ``(cell, k)`` for each cell and each of the 8 grid headings ``k`` (:data:`planner.grid.HEADINGS_RAD`)
  with which a move can arrive there (a state exists only if its arrival move exists);
* the **start state** ``(start, none)``: the rover is placed facing its first move, so no turn
  is paid before it;
* the **goal state** ``(goal, none)``: the goal is reached in any heading, and a search stops
  there, so every move into the goal cell leads to this one state.

Successors keep the grid's neighbour order: move ``k`` from any state of cell ``i`` leads to the
state ``(succ[i, k], k)`` (or the goal state), so the lattice's successor table has the layout of
:class:`planner.objectives.MoveTables` and the same search kernels run on it. A move's cost on the
lattice is the cell-level cost of the move plus, for a heading objective, the turn term
``turn[h, k]`` from the state's arrival heading ``h`` (0 from the start state).

States are numbered cell by cell (cell-major, then heading, then the no-heading slot), so the
states of a cell sit together in memory.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.objectives import MoveTables

#: Heading slot of the start and goal states (no arrival heading).
NO_HEADING = 8


@dataclass(frozen=True, eq=False)
class HeadingLattice:
    """States ``(cell, heading of arrival)`` of a grid graph and their successor table.

    Attributes
    ----------
    succ
        ``(S, 8)`` ``int32``: the state reached by move ``k``, or -1.
    cell
        ``(S,)`` flat cell index of each state.
    heading
        ``(S,)`` arrival heading ``k`` of each state, :data:`NO_HEADING` for the start and goal states.
    start, goal
        The start and goal states (the same state when the start is the goal).
    """

    succ: np.ndarray
    cell: np.ndarray
    heading: np.ndarray
    start: int
    goal: int

    @property
    def size(self) -> int:
        """Number of states."""
        return int(self.cell.shape[0])

    def lift(self, table: np.ndarray, turn: np.ndarray | None = None) -> np.ndarray:
        """``(S, 8)`` cost table of the lattice from a cell-level ``(n, 8)`` table.

        ``turn`` is the ``(8, 8)`` heading-change term (arrival heading, move) of the objective,
        or ``None`` for an objective that does not depend on the heading.
        """
        out = np.asarray(table, dtype=float)[self.cell]
        if turn is not None:
            padded = np.zeros((NO_HEADING + 1, 8))
            padded[:NO_HEADING] = turn
            out = out + padded[self.heading]
        return out

    def cells_of(self, states: np.ndarray) -> np.ndarray:
        """Flat cell index of each state."""
        return self.cell[np.asarray(states, dtype=np.int64)]


def heading_lattice(succ: np.ndarray, start: int, goal: int) -> HeadingLattice:
    """Build the heading lattice of the grid graph ``succ`` (``(n, 8)``, -1 for no move).

    Parameters
    ----------
    succ
        Cell-level successor table (:func:`planner.grid.neighbour_table`).
    start, goal
        Flat indices of the start and goal cells.
    """
    succ = np.asarray(succ)
    n = succ.shape[0]
    ok = succ >= 0
    src, k = np.nonzero(ok)
    exists = np.zeros((n, NO_HEADING + 1), dtype=bool)
    exists[succ[src, k], k] = True
    exists[goal, :NO_HEADING] = False
    exists[goal, NO_HEADING] = True
    exists[start, NO_HEADING] = True
    flat = exists.ravel()
    ids = np.full(flat.shape[0], -1, dtype=np.int64)
    where = np.flatnonzero(flat)
    ids[where] = np.arange(where.shape[0])
    ids = ids.reshape(n, NO_HEADING + 1)
    cell = where // (NO_HEADING + 1)
    heading = (where % (NO_HEADING + 1)).astype(np.int64)
    # the state each cell move leads to: (succ[i, k], k), or the goal state
    target = np.where(ok, succ, 0)
    row = ids[target, np.arange(8)[None, :]]
    row = np.where(ok & (succ == goal), ids[goal, NO_HEADING], row)
    row = np.where(ok, row, -1)
    lsucc = np.ascontiguousarray(row[cell], dtype=np.int32)
    return HeadingLattice(lsucc, cell, heading, int(ids[start, NO_HEADING]), int(ids[goal, NO_HEADING]))


@dataclass(frozen=True, eq=False)
class SearchGraph:
    """The graph a search runs on for some objectives: the grid's cells, or the heading lattice.

    ``succ`` and each table of ``costs`` are ``(S, 8)`` (S = cells, or lattice states);
    :meth:`cells_of` maps states back to flat cells (the identity without a lattice).
    """

    succ: np.ndarray
    costs: tuple[np.ndarray, ...]
    start: int
    goal: int
    lattice: HeadingLattice | None

    def cells_of(self, states: np.ndarray) -> np.ndarray:
        """Flat cell index of each state."""
        states = np.asarray(states, dtype=np.int64)
        return states if self.lattice is None else self.lattice.cells_of(states)

    def lift(self, values: np.ndarray) -> np.ndarray:
        """Per-state values from per-cell ``values`` (``(..., n)`` -> ``(..., S)``)."""
        values = np.asarray(values)
        return values if self.lattice is None else values[..., self.lattice.cell]


def needs_heading(tables: MoveTables, names: Sequence[str]) -> bool:
    """Whether any objective of ``names`` depends on the heading of arrival (a non-zero turn term)."""
    return any(tables.turn_table(n) is not None for n in names)


def search_graph(
    tables: MoveTables, names: Sequence[str], start: int, goal: int, heading: bool | None = None
) -> SearchGraph:
    """The graph and ``float64`` cost tables to search for objectives ``names``.

    Parameters
    ----------
    tables
        The cell-level move tables.
    names
        Objective names (:data:`planner.objectives.OBJECTIVE_NAMES`).
    start, goal
        Flat start and goal cells.
    heading
        ``None`` (default): the heading lattice when an objective depends on the heading
        (:func:`needs_heading`), the cells otherwise; ``True``: the lattice always; ``False``:
        the cells, where a heading objective loses its turn term (``energy`` becomes the
        move-only energy).
    """
    use = needs_heading(tables, names) if heading is None else bool(heading)
    if not use:
        # writable copies: the compiled kernels are specialised for writable arrays
        costs = tuple(np.array(tables.objective(n), dtype=np.float64) for n in names)
        return SearchGraph(np.array(tables.succ, dtype=np.int32), costs, int(start), int(goal), None)
    lat = heading_lattice(tables.succ, start, goal)
    costs = tuple(np.ascontiguousarray(lat.lift(tables.objective(n), tables.turn_table(n))) for n in names)
    return SearchGraph(lat.succ, costs, lat.start, lat.goal, lat)
