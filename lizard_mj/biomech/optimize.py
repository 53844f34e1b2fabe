"""Torque-minimising gait search over the Table 4 parameters (paper section 4, Eq 21).

The objective is the cost of Eq 21 (``cost_eq21``: the squared joint torques of q4..q33 summed
and averaged over one period, N^2 m^2) at the target speed. The period is fixed (T = 30 ms,
section 4) unless the search frees it (a tenth parameter, ``period_s``, within
:data:`~lizard_mj.biomech.gait.PERIOD_BOUNDS_S`: Fig 13's points have periods of their own);
the speed is the stride the stance legs sweep divided by T. It is held by a
**penalty**: ``f = cost_eq21 + w * max(0, |v - v*| - tol)^2`` with v the mean centre-of-mass
speed, v* = 4 m/s, tol = 0.05 m/s and w = 100 N^2 m^2 / (m/s)^2 (so a gait 0.5 m/s off pays
~20 N^2 m^2, fifty times the authors' cost). A gait that cannot be run (a joint past its
range, a diverging run) scores :data:`FAIL_COST`.

CMA-ES (pycma's ``fmin2``: box bounds, restarts with a growing population, a parallel
objective so each generation is one batch for the :class:`~.parallel.Evaluator`) works in
coordinates scaled to the box, [0, 1] per parameter; ``sigma0`` is in those units. The box
(:func:`param_bounds`) comes from the joint ranges in ``mjcf/lizard.xml``. An optional SLSQP
polish (scipy) follows, with forward-difference gradients evaluated as one batch.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from lizard_mj import defaults, interrupts, paper
from lizard_mj.biomech.gait import FREE_PERIOD_NAMES, PARAM_NAMES, PERIOD_BOUNDS_S
from lizard_mj.biomech.parallel import Evaluator
from lizard_mj.errors import LizardInputError

#: Objective of a gait that cannot be run (N^2 m^2); far above any runnable gait's.
FAIL_COST = 1e3


@dataclass(frozen=True)
class SpeedHold:
    """How the target speed is held: a quadratic penalty outside a tolerance band.

    Attributes:
        target: Target speed v* (m/s).
        tol: Half-width of the band with no penalty (m/s); ``inf`` switches the hold off.
        weight: Penalty weight w (N^2 m^2 per (m/s)^2).
    """

    target: float = paper.RUN_SPEED
    tol: float = defaults.SPEED_TOL
    weight: float = defaults.SPEED_WEIGHT

    def validate(self) -> SpeedHold:
        """Raise :class:`LizardInputError` on a non-physical setting."""
        if not (math.isfinite(self.target) and 0.0 < self.target <= 50.0):
            raise LizardInputError(f"`speed` must be in (0, 50] m/s, got {self.target:g}")
        if not (self.tol >= 0.0):
            raise LizardInputError(f"`speed_tol` must be >= 0 m/s, got {self.tol:g}")
        if not (math.isfinite(self.weight) and self.weight >= 0.0):
            raise LizardInputError(f"speed penalty weight must be >= 0, got {self.weight:g}")
        return self

    def penalty(self, speed: float) -> float:
        """Penalty (N^2 m^2) for a mean speed ``speed`` (m/s)."""
        if math.isinf(self.tol):
            return 0.0
        excess = max(0.0, abs(speed - self.target) - self.tol)
        return self.weight * excess * excess

    def as_dict(self) -> dict:
        """Field name -> value, with the rule spelled out."""
        return {**asdict(self), "rule": "f = cost_eq21 + weight * max(0, |v - target| - tol)^2"}


def objective(result: dict, hold: SpeedHold) -> float:
    """The minimised value f (N^2 m^2) of one evaluation result.

    Eq 21 plus the speed penalty; on the free trunk also the result's ``residual_cost``
    (w R) and ``impulse_cost`` where it has one (:class:`~lizard_mj.biomech.free_search.FreePoint`).
    """
    if not result.get("ok"):
        return FAIL_COST
    cost = float(result["cost_eq21"])
    if "residual_cost" in result:
        cost += float(result["residual_cost"])
    if "impulse_cost" in result:
        cost += float(result["impulse_cost"])
    return cost + hold.penalty(float(result["speed_m_s"]))


def param_bounds(model, period: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds (rad) of the nine Table 4 parameters from the model's joint ranges.

    With ``period=True`` a tenth row bounds ``period_s`` (s) to
    :data:`~lizard_mj.biomech.gait.PERIOD_BOUNDS_S`.

    * waist amplitude in [0, waist range], tail amplitude in [-tail range, 0] (the authors'
      signs; with a free phase the other sign is the same motion);
    * waist and tail phases in [-pi, 3pi]: two turns, so no optimum sits on a bound;
    * hip z amplitude and offset within the hip z range (their sum is checked per gait);
    * hip x amplitude within half the hip x range (its offset equals it: the angle spans
      [0, 2 a]);
    * hip y amplitude: the hip y angle is 90 deg + a sin, kept inside the hip y range;
    * knee amplitude within the knee range.

    Every amplitude is also capped at 90 deg (:meth:`GaitParams.validate`). A gait inside the
    box can still drive a joint past its range; the simulator refuses it (:data:`FAIL_COST`).
    """

    def rng(name: str) -> tuple[float, float]:
        lo, hi = model.jnt_range[model.joint(name).id]
        return float(lo), float(hi)

    cap = math.pi / 2
    w_hi = rng("waist")[1]
    t_lo = rng("tail")[0]
    z_lo, z_hi = rng("hind_left_hip_z")
    x_lo, x_hi = rng("hind_left_hip_x")
    y_lo, y_hi = rng("hind_left_hip_y")
    k_lo, k_hi = rng("hind_left_knee")
    y_amp = min(cap, y_hi - math.pi / 2, math.pi / 2 - y_lo)
    lo = [
        0.0,
        -math.pi,
        -min(cap, -t_lo),
        -math.pi,
        max(-cap, z_lo),
        z_lo,
        max(-cap, x_lo / 2),
        -y_amp,
        max(-cap, k_lo),
    ]
    hi = [
        min(cap, w_hi),
        3 * math.pi,
        0.0,
        3 * math.pi,
        min(cap, z_hi),
        z_hi,
        min(cap, x_hi / 2),
        y_amp,
        min(cap, k_hi),
    ]
    if period:
        lo.append(PERIOD_BOUNDS_S[0])
        hi.append(PERIOD_BOUNDS_S[1])
    return np.array(lo), np.array(hi)


def names_of(x: Sequence[float]) -> tuple[str, ...]:
    """The parameter names of a search vector: Table 4's nine, or ten with ``period_s``."""
    return FREE_PERIOD_NAMES if len(x) == len(FREE_PERIOD_NAMES) else PARAM_NAMES


@dataclass
class SearchResult:
    """Outcome of a search.

    Attributes:
        x: Best parameter vector (rad, Table 4 order; ``period_s`` in s last, if searched).
        f: Its objective value (N^2 m^2).
        result: Its evaluation (``cost_eq21``, ``speed_m_s``, ...).
        evaluations: Gait evaluations spent.
        wall_s: Wall time (s).
        history: One entry per generation: ``evaluations``, ``wall_s``, ``best_f``,
            ``best_cost_eq21``, ``best_speed_m_s``, ``median_f``, ``sigma``, ``restart``.
        stop: Why it stopped.
        interrupted: True when Ctrl-C stopped it (the best so far is kept).
    """

    x: np.ndarray
    f: float
    result: dict
    evaluations: int
    wall_s: float
    history: list[dict] = field(default_factory=list)
    stop: str = ""
    interrupted: bool = False

    def params(self) -> dict[str, float]:
        """Best parameters by name (rad; ``period_s`` in s)."""
        return {n: float(v) for n, v in zip(names_of(self.x), self.x, strict=True)}


class _BudgetSpentError(Exception):
    """Raised inside the objective when the evaluation budget is spent."""


class _StopRequestedError(Exception):
    """Raised inside the objective after a batch once Ctrl-C asked the search to stop."""


class _Tracker:
    """Evaluates batches in box coordinates and remembers the best point and a history."""

    def __init__(
        self,
        evaluator: Evaluator,
        base: np.ndarray,
        free: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        hold: SpeedHold,
        budget: int,
        progress: Callable[[int], None] | None,
    ) -> None:
        self.ev, self.base, self.free = evaluator, base, free
        self.lo, self.hi, self.hold, self.budget = lo, hi, hold, budget
        self.progress = progress
        self.count = 0
        self.best_f = math.inf
        self.best_x = base.copy()
        self.best_res: dict = {}
        self.t0 = time.perf_counter()
        self.history: list[dict] = []
        self.restart = 0

    @classmethod
    def make(
        cls,
        evaluator: Evaluator,
        x: Sequence[float],
        bounds,
        free,
        hold: SpeedHold | None,
        budget: int,
        progress: Callable[[int], None] | None,
    ) -> _Tracker:
        """A tracker over the ``free`` parameters of ``x`` in the box ``bounds`` (rad)."""
        lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        x = np.asarray(x, dtype=float)
        if not (len(x) == len(lo) == len(hi)) or len(x) not in (
            len(PARAM_NAMES),
            len(FREE_PERIOD_NAMES),
        ):
            raise LizardInputError(
                f"the start has {len(x)} parameters and the box "
                f"{len(lo)}: they must match (9, or 10 with period_s)"
            )
        mask = np.ones(len(x), bool) if free is None else np.asarray(free, bool)
        hold = (hold or SpeedHold()).validate()
        return cls(evaluator, x, mask, lo[mask], hi[mask], hold, budget, progress)

    def result(self, stop: str, interrupted: bool) -> SearchResult:
        """The best point found so far, as a :class:`SearchResult`."""
        return SearchResult(
            x=self.best_x,
            f=self.best_f,
            result=self.best_res,
            evaluations=self.count,
            wall_s=time.perf_counter() - self.t0,
            history=self.history,
            stop=stop,
            interrupted=interrupted,
        )

    def full(self, u: Sequence[float]) -> np.ndarray:
        x = self.base.copy()
        x[self.free] = self.lo + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (self.hi - self.lo)
        return x

    def box(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x)[self.free] - self.lo) / (self.hi - self.lo)

    def __call__(self, U: Sequence[Sequence[float]]) -> list[float]:
        U = list(U)
        if interrupts.requested():
            raise _StopRequestedError
        if self.count + len(U) > self.budget:  # not a whole generation left: stop here
            raise _BudgetSpentError
        X = [self.full(u) for u in U]
        res = self.ev.map(X)
        fs = [objective(r, self.hold) for r in res]
        self.count += len(X)
        for x, f, r in zip(X, fs, res, strict=True):
            if f < self.best_f:
                self.best_f, self.best_x, self.best_res = f, x, r
        if self.progress:
            self.progress(len(X))
        self.history.append(
            {
                "evaluations": self.count,
                "wall_s": time.perf_counter() - self.t0,
                "best_f": self.best_f,
                "best_cost_eq21": self.best_res.get("cost_eq21", math.nan),
                "best_speed_m_s": self.best_res.get("speed_m_s", math.nan),
                "median_f": float(np.median(fs)),
                "restart": self.restart,
            }
        )
        if interrupts.requested():  # this batch is kept; the search stops here
            raise _StopRequestedError
        return fs


def popsize(n: int) -> int:
    """Pycma's default population of an ``n``-parameter search: 4 + floor(3 ln n)."""
    return 4 + int(3 * math.log(n))


def check_search(budget: int, sigma0: float, n: int = len(PARAM_NAMES)) -> None:
    """Raise :class:`LizardInputError` on a budget or step size CMA-ES cannot use.

    The budget must pay for at least one generation of ``n`` parameters (:func:`popsize`).
    """
    least = popsize(n)
    if not (isinstance(budget, int) and budget >= least):
        raise LizardInputError(
            f"`budget` must be at least {least} evaluations (one CMA-ES "
            f"generation of {n} parameters), got {budget!r}"
        )
    if not (math.isfinite(sigma0) and 0.0 < sigma0 <= 1.0):
        raise LizardInputError(f"`sigma0` must be in (0, 1] (box widths), got {sigma0:g}")


def cmaes(
    evaluator: Evaluator,
    x0: Sequence[float],
    *,
    bounds: tuple[np.ndarray, np.ndarray],
    budget: int = 3000,
    sigma0: float = 0.15,
    seed: int = 1,
    hold: SpeedHold | None = None,
    restarts: int = 2,
    free: Sequence[bool] | None = None,
    random_start: bool = False,
    progress: Callable[[int], None] | None = None,
) -> SearchResult:
    """CMA-ES over the free Table 4 parameters (pycma ``fmin2`` with bounds and restarts).

    Args:
        evaluator: Where the gaits run.
        x0: Start (rad, Table 4 order; a tenth value is ``period_s``, s); also the values of
            the parameters not free.
        bounds: Box (rad), :func:`param_bounds` (with ``period=True`` for ten values).
        budget: Most gait evaluations, all restarts together.
        sigma0: Initial step size, in units of each parameter's box width.
        seed: Random seed (pycma's; the same seed gives the same search).
        hold: Speed hold (default :class:`SpeedHold`).
        restarts: Restarts after the first run, each with twice the population (IPOP).
        free: Which parameters vary (default all of ``x0``'s).
        random_start: Start each run at a random point of the box (seeded) instead of x0.
        progress: Called with the number of evaluations just done.
    """
    import cma

    check_search(budget, sigma0, len(x0) if free is None else int(np.sum(free)))
    tr = _Tracker.make(evaluator, x0, bounds, free, hold, budget, progress)
    tr.restart = -1  # counted up by pycma's init_callback at the start of each run
    u0 = np.clip(tr.box(tr.base), 0.0, 1.0)
    rs = np.random.default_rng(seed)
    start: object = (lambda: rs.uniform(0.0, 1.0, tr.free.sum())) if random_start else u0
    opts = {
        "bounds": [0.0, 1.0],
        "seed": seed,
        "verbose": -9,
        "maxfevals": budget,
        "tolfun": 1e-9,
        "tolx": 1e-7,
    }
    stop = ""

    def on_iter(es) -> None:
        tr.history[-1]["sigma"] = float(es.sigma) if tr.history else None

    def on_init(es) -> None:
        tr.restart += 1

    interrupted = False
    try:
        _, es = cma.fmin2(
            None,
            start,
            sigma0,
            opts,
            parallel_objective=tr,
            restarts=restarts,
            incpopsize=2,
            callback=on_iter,
            init_callback=on_init,
        )
        stop = ", ".join(f"{k}" for k in es.stop()) or "done"
    except _BudgetSpentError:
        stop = "budget"
    except (KeyboardInterrupt, _StopRequestedError):
        stop, interrupted = "interrupted", True
    if tr.count >= budget and stop != "interrupted":
        stop = "budget"
    if not tr.best_res:
        if interrupted:  # Ctrl-C before the first generation came back: nothing to keep
            raise KeyboardInterrupt
        raise LizardInputError("the search evaluated no gait (budget too small?)")
    return tr.result(stop, interrupted)


def polish(
    evaluator: Evaluator,
    x: Sequence[float],
    *,
    bounds: tuple[np.ndarray, np.ndarray],
    hold: SpeedHold | None = None,
    maxiter: int = 30,
    step: float = 1e-3,
    free: Sequence[bool] | None = None,
    progress: Callable[[int], None] | None = None,
) -> SearchResult:
    """SLSQP (scipy) from ``x``, forward-difference gradients (one batch per gradient).

    ``step`` is the difference step in box widths; ``progress`` is called with the number of
    evaluations just done. The contact schedule moves in whole time
    steps, so the objective is piecewise smooth with small jumps; the polish reports what it
    found and is kept only where it lowered f.
    """
    from scipy.optimize import minimize

    tr = _Tracker.make(evaluator, x, bounds, free, hold, 10**9, progress)

    def f_and_grad(u: np.ndarray) -> tuple[float, np.ndarray]:
        pts = [u] + [np.clip(u + step * e, 0.0, 1.0) for e in np.eye(len(u))]
        fs = tr(pts)
        # A step clipped at the upper bound has no width: no slope there.
        g = np.array(
            [
                (fi - fs[0]) / (p[i] - u[i]) if p[i] != u[i] else 0.0
                for i, (fi, p) in enumerate(zip(fs[1:], pts[1:], strict=True))
            ]
        )
        return fs[0], g

    u0 = np.clip(tr.box(tr.base), 0.0, 1.0)
    try:
        minimize(
            f_and_grad,
            u0,
            jac=True,
            method="SLSQP",
            bounds=[(0.0, 1.0)] * len(u0),
            options={"maxiter": maxiter, "ftol": 1e-10},
        )
        stop = "done"
    except (KeyboardInterrupt, _StopRequestedError):
        stop = "interrupted"
    return tr.result(stop, stop == "interrupted")


def time_to_within(history: list[dict], final: float, rel: float = 0.01) -> float | None:
    """Wall time (s) at which the best objective first came within ``rel`` of ``final``."""
    for h in history:
        if h["best_f"] <= final * (1.0 + rel):
            return float(h["wall_s"])
    return None
