"""Settings, body motion and results of the three-link model (its sim's inputs and outputs)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from lizard_mj import paper
from lizard_mj.errors import LizardInputError


@dataclass(frozen=True)
class TheoryConfig:
    """Gait settings of the three-link study (SI units, angles in rad).

    Attributes:
        period: Pelvis yaw and stride period Tp (s), section 2C.
        pelvis_amplitude: Pelvis yaw amplitude (rad): q2 = A sin(2 pi t / Tp).
        speed: Initial forward speed of the centre of mass V0 (m/s), section 2D.
        duty: Stance share of a stride per foot (Fig 4).
        fx_peak: Peak fore-aft GRF (N), Fig 4a.
        fy_peak: Peak lateral GRF (N), Fig 4b.
        foot_distance: Touch-down distance of the foot from the posterior body's COM (m).
        foot_angle: Touch-down angle of the foot from the posterior body's heading (rad),
            + for the left foot, - for the right.
        first_stance: Foot in mid-stance at t = 0 (``left``: see :mod:`.grf`).
        warmup_periods: Periods simulated before the measured one.
        measure_periods: Periods measured (the cost is averaged per period).
    """

    period: float = paper.THEORY_PERIOD
    pelvis_amplitude: float = paper.PELVIS_AMPLITUDE
    speed: float = paper.RUN_SPEED
    duty: float = paper.THEORY_DUTY
    fx_peak: float = paper.GRF_FX_PEAK
    fy_peak: float = paper.GRF_FY_PEAK
    foot_distance: float = paper.FOOT_DISTANCE
    foot_angle: float = paper.FOOT_ANGLE
    first_stance: str = "left"
    warmup_periods: int = 1
    measure_periods: int = 1

    def validate(self) -> TheoryConfig:
        """Raise :class:`LizardInputError` on a value the study cannot run with."""
        checks = {
            "period": (self.period, 1e-3, 10.0, "s"),
            "pelvis_amplitude": (self.pelvis_amplitude, 0.0, math.pi / 2, "rad"),
            "speed": (self.speed, 0.0, 50.0, "m/s"),
            "duty": (self.duty, 1e-3, 0.5, ""),
            "foot_distance": (self.foot_distance, 0.0, 1.0, "m"),
        }
        for name, (v, lo, hi, unit) in checks.items():
            if not (math.isfinite(v) and lo <= v <= hi):
                raise LizardInputError(f"{name} must be in [{lo:g}, {hi:g}] {unit}, got {v:g}")
        for name in ("fx_peak", "fy_peak", "foot_angle"):
            if not math.isfinite(getattr(self, name)):
                raise LizardInputError(f"{name} must be finite")
        if self.first_stance not in ("left", "right"):
            raise LizardInputError("first_stance must be 'left' or 'right'")
        if self.warmup_periods < 0 or self.measure_periods < 1:
            raise LizardInputError("need warmup_periods >= 0 and measure_periods >= 1")
        return self


@dataclass(frozen=True)
class Undulation:
    """Design vector of Eq (1): waist and tail amplitude (rad) and phase (rad).

    Angles follow MuJoCo's hinges: counter-clockwise seen from above, each link relative to
    the posterior body; phases are relative to the pelvis sine (phase 0 at t = 0).
    """

    waist_amplitude: float
    waist_phase: float
    tail_amplitude: float
    tail_phase: float

    @classmethod
    def from_vector(cls, x: np.ndarray) -> Undulation:
        """From ``[a1, b1, a2, b2]`` (rad)."""
        return cls(*(float(v) for v in x)).validate()

    @classmethod
    def from_degrees(cls, a1_deg: float, b1: float, a2_deg: float, b2: float) -> Undulation:
        """From amplitudes in degrees and phases in radians (the CLI's units)."""
        return cls.from_vector(np.array([math.radians(a1_deg), b1, math.radians(a2_deg), b2]))

    def vector(self) -> np.ndarray:
        """``[a1, b1, a2, b2]`` (rad)."""
        return np.array(
            [self.waist_amplitude, self.waist_phase, self.tail_amplitude, self.tail_phase]
        )

    def validate(self) -> Undulation:
        """Finite values, amplitudes in [-90, 90] deg; raise :class:`LizardInputError`."""
        for name, v in asdict(self).items():
            if not math.isfinite(v):
                raise LizardInputError(f"{name} must be finite, got {v}")
        for name in ("waist_amplitude", "tail_amplitude"):
            v = getattr(self, name)
            if abs(v) > math.pi / 2:
                raise LizardInputError(
                    f"{name} must be within +-90 deg, got {math.degrees(v):.1f} deg"
                )
        return self


@dataclass
class Evaluation:
    """Result of one forward run, measured over its last ``measure_periods`` periods.

    Attributes:
        x: Design vector ``[a1, b1, a2, b2]`` (rad).
        cost: Eq (2), integral of Tbw^2 + Tbt^2 over one period (N^2 m^2 s).
        grm_peak: Peak |M_z| over the measured window (N m).
        periodicity: max |tau(t) - tau(t - Tp)| / max |tau| over the window (joint torques).
        tracking_rms: RMS tracking error of yaw, waist, tail over the window (rad).
        t: Step start times of the window (s).
        series: Per-step arrays over the window (see :meth:`ThreeLinkSim.evaluate`).
        warnings: MuJoCo warning counts raised during the run, by warning name.
    """

    x: np.ndarray
    cost: float
    grm_peak: float
    periodicity: float
    tracking_rms: np.ndarray
    t: np.ndarray
    series: dict[str, np.ndarray] = field(repr=False)
    warnings: dict[str, int] = field(default_factory=dict)
