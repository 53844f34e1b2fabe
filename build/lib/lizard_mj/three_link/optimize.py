"""SQP search for the torque-minimising undulation (paper section 2C, Eq 2).

Minimise F(a1, b1, a2, b2) = integral over one period of Tbw^2 + Tbt^2, subject to
peak |M_z| <= bound, with :func:`scipy.optimize.minimize` (``method="SLSQP"``, the SQP
the paper ran with MATLAB's fmincon) from several starts. Gradients are forward differences
whose five evaluations run as one threaded :func:`mujoco.rollout.rollout` batch.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from lizard_mj.three_link.sim import Evaluation, ThreeLinkSim

#: Bound (rad) on each Cartesian coefficient p = a cos b, q = a sin b of the SLSQP search.
COEFFICIENT_BOUND = math.radians(60.0)
#: Samples per period of the GRM bound, each |M_z(t_j)| <= bound a constraint of its own.
GRM_SAMPLES = 184

#: Default starts: every pairing of in-phase / anti-phase waist and tail at 15 deg.
DEFAULT_STARTS = tuple(
    (math.radians(15.0), b1, math.radians(15.0), b2)
    for b1 in (0.0, math.pi)
    for b2 in (0.0, math.pi)
)


def to_cartesian(x: np.ndarray) -> np.ndarray:
    """``[a1, b1, a2, b2]`` to ``[p1, q1, p2, q2]`` with a sin(wt + b) = p sin wt + q cos wt."""
    a1, b1, a2, b2 = x
    return np.array([a1 * math.cos(b1), a1 * math.sin(b1), a2 * math.cos(b2), a2 * math.sin(b2)])


def from_cartesian(z: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_cartesian`; phases in (-pi, pi]."""
    p1, q1, p2, q2 = z
    return np.array(
        [math.hypot(p1, q1), math.atan2(q1, p1), math.hypot(p2, q2), math.atan2(q2, p2)]
    )


@dataclass
class OptimumResult:
    """Best SLSQP run over all starts.

    Attributes:
        x: Optimal ``[a1, b1, a2, b2]`` (rad), phases wrapped to (-pi, pi].
        evaluation: Evaluation at ``x``.
        converged: The GRM bound holds and some start ended in an SLSQP success within 1e-6
            of the best cost.
        message: SLSQP's message for the best run.
        runs: One record per start (start, end, cost, success, iterations).
        nfev: Forward simulations spent, all starts together.
    """

    x: np.ndarray
    evaluation: Evaluation
    converged: bool
    message: str
    runs: list[dict]
    nfev: int


class Problem:
    """Objective and GRM constraints in Cartesian coefficients, with batched gradients.

    The search runs on z = [p1, q1, p2, q2] (see :func:`to_cartesian`) rather than on
    amplitude and phase: in polar form every zero amplitude is a stationary point for its
    phase, where a search started on the wrong side stalls; in Cartesian form the problem is
    smooth through the unbent body.
    """

    def __init__(self, sim: ThreeLinkSim, grm_bound: float | None, cost_scale: float, h: float):
        self.sim, self.grm_bound, self.scale, self.h = sim, grm_bound, cost_scale, h
        self._cache: dict[bytes, tuple] = {}
        self.nfev = 0
        n = sim.n_period * sim.cfg.measure_periods
        self._samples = np.linspace(
            0, n, GRM_SAMPLES * sim.cfg.measure_periods, endpoint=False, dtype=int
        )

    def _point(self, z: np.ndarray) -> tuple:
        key = np.asarray(z, dtype=float).tobytes()
        if key not in self._cache:
            Z = np.vstack([z, z + self.h * np.eye(len(z))])
            ev = self.sim.evaluate(np.array([from_cartesian(zz) for zz in Z]))
            self.nfev += len(Z)
            c = np.array([e.cost for e in ev]) / self.scale
            g = np.array([e.series["grm"][self._samples] for e in ev])
            peak = np.array([e.grm_peak for e in ev])
            self._cache[key] = (
                c[0],
                (c[1:] - c[0]) / self.h,
                g[0],
                (g[1:] - g[0]).T / self.h,
                peak[0],
                (peak[1:] - peak[0]) / self.h,
            )
        return self._cache[key]

    def f(self, z: np.ndarray) -> float:
        """Eq (2) cost, scaled by the unbent body's."""
        return self._point(z)[0]

    def df(self, z: np.ndarray) -> np.ndarray:
        """Forward-difference gradient of :meth:`f`."""
        return self._point(z)[1]

    def con(self, z: np.ndarray) -> np.ndarray:
        """GRM bound at the sampled instants, >= 0 where it holds."""
        g = self._point(z)[2]
        return np.concatenate([self.grm_bound - g, self.grm_bound + g]) / self.grm_bound

    def dcon(self, z: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`con`."""
        dg = self._point(z)[3]
        return np.vstack([-dg, dg]) / self.grm_bound

    def grm_peak(self, z: np.ndarray) -> float:
        """Peak |M_z| over the measured period (N m)."""
        return self._point(z)[4]

    def dgrm_peak(self, z: np.ndarray) -> np.ndarray:
        """Forward-difference gradient of :meth:`grm_peak`."""
        return self._point(z)[5]


def wrap_phases(x: np.ndarray) -> np.ndarray:
    """Wrap the phases of ``[a1, b1, a2, b2]`` to (-pi, pi]; amplitudes unchanged."""
    x = np.array(x, dtype=float)
    for i in (1, 3):
        x[i] = math.remainder(x[i], 2 * math.pi)
    return x


def optimize(
    sim: ThreeLinkSim,
    *,
    starts: tuple[tuple[float, float, float, float], ...] = DEFAULT_STARTS,
    grm_bound: float | None = None,
    maxiter: int = 100,
    ftol: float = 1e-10,
    fd_step: float = 1e-5,
    cost_scale: float | None = None,
    progress: Callable[[int], None] | None = None,
) -> OptimumResult:
    """Minimise Eq (2) from each start with SLSQP and return the best feasible optimum.

    Args:
        sim: Simulator of one morphology and gait.
        starts: Initial design vectors ``[a1, b1, a2, b2]`` (rad).
        grm_bound: Bound on peak |M_z| (N m); None for no bound.
        maxiter: SLSQP iterations per start.
        ftol: SLSQP tolerance on the objective, which is scaled by the unbent body's cost.
        fd_step: Forward-difference step on the Cartesian coefficients (rad).
        cost_scale: Scale of the objective (N^2 m^2 s); the unbent body's cost when None.
        progress: Called with 1 after each start (e.g. a tqdm bar's ``update``).

    Returns:
        The best run; ``converged`` is False if no start ended in a feasible SLSQP success.
    """
    extra = 1  # the final evaluation at the optimum
    if cost_scale is None:
        cost_scale = sim.evaluate(np.zeros((1, 4)))[0].cost
        extra += 1
    problem = Problem(sim, grm_bound, max(cost_scale, 1e-300), fd_step)
    bounds = [(-COEFFICIENT_BOUND, COEFFICIENT_BOUND)] * 4
    constraints = [{"type": "ineq", "fun": problem.con, "jac": problem.dcon}] if grm_bound else []
    runs, best = [], None
    for x0 in starts:
        z0 = np.clip(
            to_cartesian(np.asarray(x0, dtype=float)), -COEFFICIENT_BOUND, COEFFICIENT_BOUND
        )
        r = minimize(
            problem.f,
            z0,
            jac=problem.df,
            method="SLSQP",
            bounds=bounds,
            constraints=constraints,
            options={"maxiter": maxiter, "ftol": ftol},
        )
        cost, grm = problem.f(r.x) * problem.scale, problem.grm_peak(r.x)
        # The bound is imposed at GRM_SAMPLES instants a period; allow the peak between them.
        feasible = grm_bound is None or grm <= grm_bound * 1.01
        runs.append(
            {
                "start": [float(v) for v in x0],
                "end": [float(v) for v in from_cartesian(r.x)],
                "cost": float(cost),
                "grm_peak_Nm": float(grm),
                "success": bool(r.success),
                "feasible": bool(feasible),
                "iterations": int(r.nit),
            }
        )
        key = (not feasible, cost)
        if best is None or key < best[0]:
            best = (key, r, feasible)
        if progress:
            progress(1)
    assert best is not None
    (_, best_cost), r, feasible = best
    x = from_cartesian(r.x)
    evaluation = sim.evaluate(x[None])[0]
    # Converged: some start ended in a feasible SLSQP success at (or within 1e-6 of) the best
    # cost, so the best point is a verified stationary point, not an iteration-limit stop.
    converged = feasible and any(
        run["success"] and run["feasible"] and run["cost"] <= best_cost * (1 + 1e-6) for run in runs
    )
    return OptimumResult(
        x=x,
        evaluation=evaluation,
        converged=bool(converged),
        message=str(r.message),
        runs=runs,
        nfev=problem.nfev + extra,
    )
