"""Fit the planner's energy coefficients to simulated electrical energy (``rover calibrate``).

The planner predicts the battery energy of a path as (see :mod:`planner.objectives`)::

    E = sum_moves max(0, m g (crr d + dz)) / eta  +  tau_turn * sum_corners |dpsi|

``crr``, ``eta`` and ``tau_turn`` are fitted by nonlinear least squares (started from the linear
fit on the uphill and level drives, where the prediction is linear in ``crr / eta``, ``1 / eta``
and ``tau_turn``) on the residual ``(planned - simulated) / max(simulated, floor)``; the floor (half
the level run's energy) keeps steep descents, where the planner predicts no motoring energy and
the rover spends almost none, from dominating.

Generated test drives, each at Mars and Earth gravity by default: level straight runs along an
axis and a diagonal, constant slopes up (5-20 deg) and down (3-20 deg), a path with 90 degree
corners (turns in place), a zigzag of 45 degree bends (turned on the move), and a few mixed drives:
the ``astar-norm`` path across small random terrains with rocks (their own seeds, not the
evaluation scenarios'), which mix turns, climbs and descents in the proportions the planners make.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.costmap import Costmap
from planner.grid import HEADINGS_RAD, step_lengths_m
from planner.objectives import path_metrics, path_moves
from planner.rover import EARTH_GRAVITY_MPS2, MARS_GRAVITY_MPS2, RoverParams
from planner.scenarios import Scenario, from_arrays, mars_terrain
from planner.sun import Sun
from planner.terrain import normalise, random_obstacles, spectral_terrain
from sim.physics.episode import EpisodeConfig, run_episode

#: Keys of ``RoverParams`` that calibration fits.
FITTED = ("crr", "drive_efficiency", "turn_energy_j_per_rad")


@dataclass(frozen=True, eq=False)
class Case:
    """One calibration drive: a terrain and a path on it."""

    name: str
    scenario: Scenario
    cells: np.ndarray


@dataclass(frozen=True)
class CaseResult:
    """What one calibration drive measured, and the path's regressors."""

    name: str
    gravity_mps2: float
    outcome: str
    length_m: float
    climb_m: float
    turn_rad: float
    electrical_energy_j: float
    mechanical_energy_j: float
    duration_s: float
    monotone: bool

    def regressors(self, mass_kg: float) -> np.ndarray:
        """``(m g D, m g Z, Psi)``."""
        return np.array([mass_kg * self.gravity_mps2 * self.length_m,
                         mass_kg * self.gravity_mps2 * self.climb_m, self.turn_rad])


@dataclass(frozen=True)
class Fit:
    """Fitted coefficients and the relative residual of every case (planned / simulated - 1)."""

    params: dict[str, float]
    residuals: dict[str, float]
    fitted_cases: tuple[str, ...]

    @property
    def max_abs_residual(self) -> float:
        """Largest relative residual over the fitted cases."""
        return max(abs(self.residuals[c]) for c in self.fitted_cases)


def _straight(n: int, drow: int, dcol: int, r0: int = 1, c0: int = 1) -> np.ndarray:
    return np.array([(r0 + i * drow, c0 + i * dcol) for i in range(n + 1)])


def _scenario(name: str, elevation: np.ndarray, gravity: float, rover: RoverParams) -> Scenario:
    occ = np.zeros(elevation.shape, dtype=bool)
    rows, cols = elevation.shape
    return from_arrays(name, occ, elevation, 1.0, start=(1, 1), goal=(rows - 2, cols - 2), rover=rover,
                       sun=Sun(70.0, 30.0), gravity_mps2=gravity, slope_limit=False)


def calibration_cases(
    gravities: Sequence[float] = (MARS_GRAVITY_MPS2, EARTH_GRAVITY_MPS2),
    slopes_deg: Sequence[float] = (5.0, 10.0, 15.0, 20.0),
    down_slopes_deg: Sequence[float] = (3.0, 10.0, 20.0),
    run_cells: int = 12,
    rover: RoverParams | None = None,
    mixed: int = 4,
) -> list[Case]:
    """The generated test drives (see the module docstring)."""
    rover = rover or RoverParams.default()
    n = run_cells
    cases: list[Case] = []
    for g in gravities:
        tag = f"g{g:.2f}"
        flat = np.zeros((n + 3, n + 3))
        cases.append(Case(f"{tag}/flat", _scenario("flat", flat, g, rover), _straight(n, 0, 1)))
        cases.append(Case(f"{tag}/flat-diagonal", _scenario("flat", flat, g, rover),
                          _straight(n - 3, 1, 1)))
        for s in slopes_deg:
            elev = np.tile(np.arange(n + 3) * math.tan(math.radians(s)), (3, 1))
            cases.append(Case(f"{tag}/up-{s:g}", _scenario("up", elev, g, rover), _straight(n, 0, 1)))
        for s in down_slopes_deg:
            elev = np.tile(np.arange(n + 3) * math.tan(math.radians(s)), (3, 1))
            cases.append(Case(f"{tag}/down-{s:g}", _scenario("down", elev, g, rover),
                              _straight(n, 0, -1, c0=n + 1)))
        # two 90 degree corners: east 4, north 4, east 4 (turns in place)
        corners = [(1, c) for c in range(1, 5)] + [(r, 5) for r in range(1, 6)] + \
                  [(5, c) for c in range(6, 10)]
        cases.append(Case(f"{tag}/corners-90", _scenario("flat", flat, g, rover), np.array(corners)))
        # zigzag of 45 degree bends: E, NE, E, NE, ... (turned on the move)
        zig = [(1, 1)]
        for i in range(n):
            r, c = zig[-1]
            zig.append((r + (i % 2), c + 1))
        cases.append(Case(f"{tag}/zigzag-45", _scenario("flat", flat, g, rover), np.array(zig)))
        cases += mixed_cases(g, rover, count=mixed)
    return cases


def mixed_cases(gravity: float, rover: RoverParams, count: int = 4, shape: tuple[int, int] = (14, 16),
                relief_m: float | None = None) -> list[Case]:
    """``astar-norm`` paths across small random terrains with rocks (seeds 9000 + i).

    At Earth gravity: a smooth spectral terrain with 1 m of relief (the paper-sim scale); otherwise
    the ``mars`` terrain generator scaled to 4 m of relief and 10 % rocks, with cells steeper than the rover's
    slope limit impassable, as on ``mars``.
    """
    from planner.plan import plan

    earth_like = gravity > 5.0
    if relief_m is None:
        relief_m = 1.0 if earth_like else 4.0
    out = []
    for i in range(count):
        rng = np.random.default_rng(np.random.SeedSequence([9000 + i, int(gravity * 1000)]))
        if earth_like:
            elev = normalise(spectral_terrain(shape, hurst=1.0, rng=rng)) * relief_m
        else:
            elev = mars_terrain(shape, 1.0, relief_m, terrain_seed=9000 + i)
        start, goal = (1, 1), (shape[0] - 2, shape[1] - 2)
        slope_ok = Costmap(1.0, np.zeros(shape, dtype=bool), elev, rover.max_slope_deg).passable.copy()
        slope_ok[start] = slope_ok[goal] = True
        occ = random_obstacles(shape, 0.2 if earth_like else 0.1, rng, start, goal, passable=slope_ok)
        occ |= ~slope_ok
        sc = from_arrays(f"mixed-{i}", occ, elev, 1.0, start=start, goal=goal, rover=rover,
                         sun=Sun(70.0, 30.0), gravity_mps2=gravity, slope_limit=False)
        res = plan(sc, "astar-norm")
        if res.found:
            out.append(Case(f"g{gravity:.2f}/mixed-{i}", sc, np.array(res.paths[0].cells)))
    return out


def path_regressors(cells: np.ndarray, elevation_m: np.ndarray, cell_size_m: float) -> tuple[float, float, float, bool]:
    """Length, height gained, total heading change and whether the path never descends."""
    k = path_moves(cells)
    d = step_lengths_m(cell_size_m)[k]
    dz = np.diff(elevation_m[cells[:, 0], cells[:, 1]])
    dpsi = np.diff(HEADINGS_RAD[k])
    psi = float(np.abs((dpsi + np.pi) % (2 * np.pi) - np.pi).sum())
    return float(d.sum()), float(dz.sum()), psi, bool((dz >= 0).all())


def measure(cases: list[Case], config: EpisodeConfig | None = None) -> list[CaseResult]:
    """Drive every case and record its energies."""
    out = []
    for case in cases:
        tr = run_episode(case.scenario, case.cells, algorithm="calibrate", config=config)
        length, climb, psi, monotone = path_regressors(case.cells, case.scenario.costmap.elevation_m,
                                                       case.scenario.costmap.cell_size_m)
        out.append(CaseResult(case.name, case.scenario.gravity_mps2, tr.outcome, length, climb, psi,
                              tr.electrical_energy_j, tr.energy_j, tr.duration_s, monotone))
    return out


def _planned_j(case: Case, params: np.ndarray, base: RoverParams) -> float:
    crr, eta, tau = (float(v) for v in params)
    rover = RoverParams.from_mapping({"crr": crr, "drive_efficiency": eta, "turn_energy_j_per_rad": tau},
                                     base=base)
    sc = case.scenario
    return path_metrics(case.cells, sc.costmap, rover, sc.sun, sc.gravity_mps2).energy_j


def fit(results: list[CaseResult], cases: list[Case], rover: RoverParams | None = None) -> Fit:
    """Least-squares fit of ``crr``, ``drive_efficiency`` and ``turn_energy_j_per_rad``."""
    from scipy.optimize import least_squares

    rover = rover or RoverParams.default()
    by_name = {c.name: c for c in cases}
    ok = [r for r in results if r.outcome == "reached"]
    lin = [r for r in ok if r.monotone and r.climb_m >= 0 and r.electrical_energy_j > 0]
    if len(lin) < 3:
        raise ValueError("calibration needs at least three successful uphill or level drives")
    x = np.array([r.regressors(rover.mass_kg) for r in lin])
    y = np.array([r.electrical_energy_j for r in lin])
    coef, *_ = np.linalg.lstsq(x / y[:, None], np.ones(len(y)), rcond=None)
    a, b, tau = (float(v) for v in coef)
    eta0 = float(np.clip(1.0 / b, 0.05, 1.0))
    x0 = np.array([float(np.clip(a * eta0, 0.0, 1.0)), eta0, max(0.0, tau)])
    floor = 0.5 * min((r.electrical_energy_j for r in lin if r.climb_m == 0 and r.turn_rad == 0),
                      default=float(y.min()))
    sims = np.array([r.electrical_energy_j for r in ok])
    scale = np.maximum(sims, floor)

    def residual(p: np.ndarray) -> np.ndarray:
        return np.array([_planned_j(by_name[r.name], p, rover) for r in ok]) / scale - sims / scale

    sol = least_squares(residual, x0, bounds=([0.0, 0.05, 0.0], [1.0, 1.0, np.inf]), x_scale=[0.01, 0.1, 10.0])
    crr, eta, tau = (float(v) for v in sol.x)
    params = {"crr": crr, "drive_efficiency": eta, "turn_energy_j_per_rad": tau}
    residuals = {}
    for r in results:
        planned = _planned_j(by_name[r.name], sol.x, rover)
        residuals[r.name] = planned / r.electrical_energy_j - 1.0 if r.electrical_energy_j > 0 else math.nan
    fitted = tuple(r.name for r in ok if r.electrical_energy_j >= floor)
    return Fit(params, residuals, fitted)


def calibrated_rover(scenario_rover: RoverParams, gravity_mps2: float) -> RoverParams:
    """The scenario's rover with the energy coefficients fitted at its gravity.

    ``rover calibrate`` stores one fit per simulated gravity under ``by_gravity`` in
    ``planner/data/calibration.json``; the planner's default ``params`` hold only one of them (the
    turning term, in J/rad, grows with the rover's weight). When the file has a fit at
    ``gravity_mps2`` (within 0.1 %) and the scenario's rover still carries the default
    coefficients (a scenario file that sets its own is left alone), those three are replaced.
    """
    import json

    from planner.rover import CALIBRATION_FILE

    if not CALIBRATION_FILE.exists():
        return scenario_rover
    default = RoverParams.default()
    if any(getattr(scenario_rover, k) != getattr(default, k) for k in FITTED):
        return scenario_rover
    doc = json.loads(CALIBRATION_FILE.read_text())
    for entry in doc.get("by_gravity", {}).values():
        if math.isclose(float(entry["gravity_mps2"]), gravity_mps2, rel_tol=1e-3):
            params = {k: float(entry["params"][k]) for k in FITTED}
            return RoverParams.from_mapping(params, base=scenario_rover)
    return scenario_rover
