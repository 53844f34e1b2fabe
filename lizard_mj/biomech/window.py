"""Where a gait evaluation starts, which of its steps it measures and when it stops.

A run from rest carries a transient that every touch-down shrinks: the plastic impact of a
landing leaves the root's velocity set by the leg's rates, and what is left is the servos'
tracking error. Measured in half periods from a run's first touch-down, the cost is off the
settled one by a geometric sequence of alternating sign, of ratio about -0.01 (the Fig 10
gaits) to -0.25 (the slowest measured). So an evaluation

1. starts on the plan at the last stance step of the left foot (a stance start: that foot's
   impact at step 0 sets the root's velocity, and the first touch-down comes soonest);
2. measures from its first touch-down on, window by window, and stops at the first window
   whose cost agrees with the one before to :data:`SETTLE_TOL`, whose error is then a
   fraction (|ratio| / (1 + |ratio|) <= 0.33) of that agreement;
3. takes half a period as its window where the gait is mirror-symmetric: the right hind leg
   is the left one mirrored and half a period later (Table 3, Eqs 5-8) and the waist, tail
   and pelvis yaw change sign half a period later, so on a mirror-symmetric model the
   settled motion's second half is its first mirrored, with the same cost (the halves of a
   settled period agree to 3e-6). The speed is the mean over the last whole period.

``docs/evaluation_window.md`` gives its agreement with the last period of a long run and its
steps (``experiments/window_accuracy.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import mujoco
import numpy as np

from lizard_mj.biomech.plan import Plan

#: Relative tolerance of the model's left/right mirror check (masses, inertias, positions).
MIRROR_TOL = 1e-9
#: Consecutive windows' costs must agree to this (relative) for an evaluation to stop.
SETTLE_TOL = 3e-3
#: Most windows an evaluation measures; the last is taken as it is if none agreed before.
MAX_WINDOWS = 16


def rule() -> dict:
    """The evaluation rule by name and tolerances, as results record it (and resumes match)."""
    return {
        "start": "left foot's last stance step",
        "window": "half period where mirror-symmetric, else a period",
        "settle_tol": SETTLE_TOL,
        "max_windows": MAX_WINDOWS,
    }


@dataclass(frozen=True)
class Window:
    """The run of an evaluation and where it measures.

    Attributes:
        source: The gait's own plan of one period.
        start: Step of ``source`` the run starts at.
        first: The run's first touch-down: where its first window begins.
        unit: Steps of a window: half a period (``half``) or a whole one.
        half: Whether a window is half a period (the mirror symmetry).
    """

    source: Plan
    start: int
    first: int
    unit: int
    half: bool

    @cached_property
    def plan(self) -> Plan:
        """The plan the run follows: ``source`` begun at ``start`` (:func:`rolled`)."""
        return rolled(self.source, self.start)

    def stance_at(self, k: int) -> np.ndarray:
        """The stance flags of the run's step ``k`` (cyclic in the period)."""
        return self.source.stance[(self.start + k) % len(self.source.stance)]

    @property
    def longest(self) -> int:
        """Steps of a run that measures :data:`MAX_WINDOWS` windows."""
        return self.first + MAX_WINDOWS * self.unit

    def marks(self, least: int = 2) -> list[int]:
        """Steps at which a run may stop: the ends of its ``least``-th and later windows."""
        return [self.first + j * self.unit for j in range(least, MAX_WINDOWS)]

    def from_first_landing(self) -> Window:
        """The same windows, the run begun at its first touch-down (a warm start's run)."""
        start = (self.start + self.first) % len(self.source.stance)
        return Window(self.source, start, 0, self.unit, self.half)


def rolled(plan: Plan, start: int) -> Plan:
    """The same periodic plan begun at its step ``start``."""

    def r(a: np.ndarray) -> np.ndarray:
        return np.roll(a, -start, axis=0)

    return replace(
        plan, q=r(plan.q), qd=r(plan.qd), stance=r(plan.stance), swing_toe_z=r(plan.swing_toe_z)
    )


def mirror_symmetric(model: mujoco.MjModel) -> bool:
    """Whether every ``*_left_*`` body has a ``*_right_*`` twin mirrored about the x-z plane.

    Same mass and principal inertia, position and centre of mass with y negated.
    """
    flip = np.array([1.0, -1.0, 1.0])
    for b in range(model.nbody):
        name = model.body(b).name
        if "_left_" not in name:
            continue
        try:
            t = model.body(name.replace("_left_", "_right_")).id
        except KeyError:
            return False
        pairs = (
            (model.body_mass[b], model.body_mass[t]),
            (model.body_inertia[b], model.body_inertia[t]),
            (model.body_pos[b] * flip, model.body_pos[t]),
            (model.body_ipos[b] * flip, model.body_ipos[t]),
        )
        for a, c in pairs:
            if not np.allclose(a, c, rtol=MIRROR_TOL, atol=MIRROR_TOL):
                return False
    return True


def plan_mirrored(plan: Plan) -> bool:
    """Whether the right hind foot's plan is the left one's half a period later."""
    n = len(plan.stance)
    if n % 2:
        return False
    h = n // 2
    if not np.array_equal(plan.stance[:, 1], np.roll(plan.stance[:, 0], -h)):
        return False
    # np.allclose(right, left half a period on, atol=1e-12), without its generality
    right, left = plan.swing_toe_z[:, 1], np.roll(plan.swing_toe_z[:, 0], -h)
    return bool(np.all(np.abs(right - left) <= 1e-12 + 1e-5 * np.abs(left)))


def landings(stance: np.ndarray) -> np.ndarray:
    """Steps k >= 1 at which a foot touches down (stance at k, not at k - 1), over two periods."""
    st = np.concatenate([stance, stance])
    return np.flatnonzero(np.any(st[1:] & ~st[:-1], axis=1)) + 1


def measure_window(plan: Plan, symmetric: bool) -> Window:
    """The run and windows of one evaluation of ``plan`` (see the module's text).

    Args:
        plan: The gait's plan of one period.
        symmetric: Whether the model is mirror-symmetric (:func:`mirror_symmetric`); the
            plan is checked too (:func:`plan_mirrored`).
    """
    n = len(plan.stance)
    left = plan.stance[:, 0]
    # the left foot's last stance step: stance now, swing at the next step (cyclically)
    ends = np.flatnonzero(left & ~np.roll(left, -1))
    start = int(ends[0]) if ends.size else 0
    down = landings(np.roll(plan.stance, -start, axis=0))
    half = symmetric and plan_mirrored(plan)
    return Window(plan, start, int(down[0]) if down.size else 0, n // 2 if half else n, half)
