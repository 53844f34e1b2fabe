"""A balance feedback through the hind legs for the free trunk: no residual, no external force.

The residual servos of :class:`~lizard_mj.biomech.free.FreeSim` hold the trunk from outside;
a lizard has only its legs. A :class:`Balance` closes a loop through them instead: every
``tick_s`` it reads the trunk's height, roll and pitch (and their rates) and its speed, and
shifts the planned targets of the hind legs. The hind leg that the plan has in stance shifts

* hip_y by ``pitch_kp`` x pitch + ``pitch_kd`` x pitch rate,
* hip_x by ``roll_kp`` x roll + ``roll_kd`` x roll rate,
* the knee by ``height_kp`` x (height - start height) + ``height_kd`` x vertical speed,
* hip_z (the leg's swing fore and aft) by ``speed_kp`` x (horizontal speed - the gait's
  speed, 4 m/s in section 3),

and the leg the plan has in swing places its foot for the next touch-down (Raibert's foot
placement for running machines, 1986: where the foot lands sets the next stance's push),

* hip_z by ``swing_speed_kp`` x (horizontal speed - the gait's speed),
* hip_x by ``swing_roll_kp`` x roll + ``swing_roll_kd`` x roll rate,
* hip_y by ``swing_pitch_kp`` x pitch + ``swing_pitch_kd`` x pitch rate,

for the left leg, and the mirror image for the right (roll changes sign under the mirror,
hip_x, hip_z and the knee do too: the right leg shifts hip_x by the same, hip_z and the knee
by minus the same; :func:`~lizard_mj.biomech.gait.joint_motion`'s mirror). The shifts hold
over a tick (a target step; its rate is not fed forward). The servos make the torques, so
they are measured and priced as every other joint torque (Eq 21 counts them); the ground
gives the only external force. ``experiments/balance_feedback.py`` searches the gains
(docs/free_trunk_balance.md).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from lizard_mj.biomech.model import SIDES
from lizard_mj.errors import LizardInputError

#: The stance leg's gains and the swing leg's, in :meth:`Balance.vector` order, and each
#: one's scale (the size of a gain that shifts a target by about 0.1 rad for a typical error:
#: 0.1 rad of tilt, 1 rad/s of tilt rate, 2.5 mm of height, 0.25 m/s of vertical speed, 1 m/s
#: of forward speed); units rad/rad, rad s/rad, rad/m, rad s/m, rad s/m.
STANCE_GAINS = ("pitch_kp", "pitch_kd", "roll_kp", "roll_kd", "height_kp", "height_kd", "speed_kp")
SWING_GAINS = (
    "swing_speed_kp",
    "swing_roll_kp",
    "swing_roll_kd",
    "swing_pitch_kp",
    "swing_pitch_kd",
)
GAINS = (*STANCE_GAINS, *SWING_GAINS)
GAIN_SCALES = (1.0, 0.1, 1.0, 0.1, 40.0, 0.4, 0.1, 0.1, 1.0, 0.1, 1.0, 0.1)
#: The sets of gains a search may vary, by name: the stance leg's, the swing leg's, all, and
#: the proportional ones of both legs (``kp``: a rate gain of a tenth of its scale already
#: makes the 2.5e-4 s loop unstable on some gaits, the touch-downs spiking the roll rate).
GAIN_SETS = {
    "stance": STANCE_GAINS,
    "swing": SWING_GAINS,
    "all": GAINS,
    "kp": tuple(g for g in GAINS if g.endswith("_kp")),
}
#: Each gain's bound, in units of its scale: a shift of about 0.5 rad for the typical error.
GAIN_BOUND = 5.0
#: The tick's bounds (s): at least 2 steps of 1e-5 s; at most a tenth of the 30 ms period.
TICK_BOUNDS = (2e-5, 3e-3)


@dataclass(frozen=True)
class Balance:
    """The hind legs' balance feedback: the stance and swing legs' gains, the loop's tick (s)."""

    pitch_kp: float = 0.0
    pitch_kd: float = 0.0
    roll_kp: float = 0.0
    roll_kd: float = 0.0
    height_kp: float = 0.0
    height_kd: float = 0.0
    speed_kp: float = 0.0
    swing_speed_kp: float = 0.0
    swing_roll_kp: float = 0.0
    swing_roll_kd: float = 0.0
    swing_pitch_kp: float = 0.0
    swing_pitch_kd: float = 0.0
    tick_s: float = 2.5e-4

    @classmethod
    def from_vector(cls, x, tick_s: float = 2.5e-4, names=GAINS) -> Balance:
        """The feedback whose gains ``names`` are ``x`` (SI units), the others zero."""
        if len(x) != len(names):
            raise LizardInputError(f"need {len(names)} balance gains, got {len(x)}")
        return cls(**dict(zip(names, map(float, x), strict=True)), tick_s=tick_s)

    @classmethod
    def from_scaled(cls, u, names=GAINS, tick_s: float = 2.5e-4) -> Balance:
        """The feedback whose gains ``names`` are ``u`` in units of each one's scale."""
        scales = np.array([GAIN_SCALES[GAINS.index(g)] for g in names])
        return cls.from_vector(np.asarray(u) * scales, tick_s=tick_s, names=names)

    def vector(self) -> np.ndarray:
        """The gains in :data:`GAINS` order (SI units)."""
        return np.array([getattr(self, g) for g in GAINS])

    def validate(self) -> Balance:
        """Raise :class:`LizardInputError` on a gain or tick outside its bounds."""
        for g, s in zip(GAINS, GAIN_SCALES, strict=True):
            v = getattr(self, g)
            if not (math.isfinite(v) and abs(v) <= GAIN_BOUND * s):
                raise LizardInputError(
                    f"balance {g} must be in [-{GAIN_BOUND * s:g}, {GAIN_BOUND * s:g}], got {v:g}"
                )
        lo, hi = TICK_BOUNDS
        if not (math.isfinite(self.tick_s) and lo <= self.tick_s <= hi):
            raise LizardInputError(
                f"balance tick must be in [{lo:g}, {hi:g}] s, got {self.tick_s:g}"
            )
        return self

    def as_dict(self) -> dict:
        """The feedback as a JSON mapping."""
        return asdict(self)

    def ticks(self, dt: float) -> int:
        """Steps of ``dt`` (s) a tick takes (at least one)."""
        return max(1, round(self.tick_s / dt))


class Feedback:
    """One run's loop: :meth:`shift` adds the tick's target shifts to its servo inputs.

    Args:
        sim: The :class:`~lizard_mj.biomech.free.FreeSim` running (its model, its held DOFs).
        balance: The gains.
        stance: The plan's stance flags of every step of the run (n, 2).
        qpos0: The run's first pose (its trunk height is the reference).
    """

    def __init__(self, sim, balance: Balance, stance: np.ndarray, qpos0: np.ndarray):
        m = sim.model
        self.balance, self.stance = balance.validate(), stance
        self.nq = m.nq
        self.q, self.v = sim.held_q, sim.held_dof  # height, roll, pitch
        self.xy = np.array([m.jnt_dofadr[m.joint(n).id] for n in ("root_x", "root_y")])
        self.z0, self.speed = float(qpos0[self.q[0]]), float(sim.cfg.speed)
        self.swing = any(getattr(balance, g) for g in SWING_GAINS)  # else swing legs untouched
        self.act = [
            [m.actuator(f"hind_{s}_{j}").id for j in ("hip_y", "hip_x", "knee", "hip_z")]
            for s in SIDES
        ]

    def shift(self, a: int, b: int, state: np.ndarray, ctrl: np.ndarray) -> None:
        """Shift ``ctrl[a:b]`` by the feedback on ``state`` (a FULLPHYSICS row at step a)."""
        g = self.balance
        q, v = state[1 : 1 + self.nq], state[1 + self.nq :]
        z, roll, pitch = q[self.q[0]] - self.z0, q[self.q[1]], q[self.q[2]]
        zd, roll_d, pitch_d = v[self.v[0]], v[self.v[1]], v[self.v[2]]
        d_pitch = g.pitch_kp * pitch + g.pitch_kd * pitch_d
        d_roll = g.roll_kp * roll + g.roll_kd * roll_d
        d_height = g.height_kp * z + g.height_kd * zd
        dv = math.hypot(*v[self.xy]) - self.speed
        d_speed = g.speed_kp * dv
        swing = self.swing and (
            g.swing_pitch_kp * pitch + g.swing_pitch_kd * pitch_d,
            g.swing_roll_kp * roll + g.swing_roll_kd * roll_d,
            g.swing_speed_kp * dv,
        )
        for i, sign in ((0, 1.0), (1, -1.0)):
            hip_y, hip_x, knee, hip_z = self.act[i]
            if self.stance[a, i]:
                ctrl[a:b, hip_y] += d_pitch
                ctrl[a:b, hip_x] += d_roll
                ctrl[a:b, knee] += sign * d_height
                ctrl[a:b, hip_z] += sign * d_speed
            elif swing:
                ctrl[a:b, hip_y] += swing[0]
                ctrl[a:b, hip_x] += swing[1]
                ctrl[a:b, hip_z] += sign * swing[2]


__all__ = [
    "GAINS",
    "GAIN_SCALES",
    "GAIN_SETS",
    "STANCE_GAINS",
    "SWING_GAINS",
    "Balance",
    "Feedback",
]
