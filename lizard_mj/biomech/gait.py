"""Sine joint motions of the biomechanical model (paper section 3B, Eq 3, Tables 3 and 4).

Every joint follows q_i = a_i sin(2 pi t / T + b_i) + c_i (Eq 3) with T = 0.03 s. Nine numbers
set the gait (Table 4, :class:`GaitParams`); the rest is fixed as in the authors' code
(RunLizard.m), written here in Eq 3's sine-with-phase form for the left hind leg:

* waist a1 sin(wt + b1), tail a2 sin(wt + b2), no offset (Eq 4);
* root yaw (body1) = pelvis - waist, so that the pelvis (body2) turns as 20 deg sin(wt);
* hip z = a_z sin(wt) + c_z; hip x = a_x sin(wt + pi/2) + a_x (offset equal to amplitude);
  hip y = a_y sin(wt) + pi/2; knee = a_k sin(wt + 3 pi/2) - (2 a_x - a_k);
* the right hind leg is the left one mirrored and half a period later (Table 3, Eqs 5-8):
  z and x joints q_R(t) = -q_L(t + T/2), y joints q_R(t) = q_L(t + T/2);
* fore legs held at zero (Eq 9);
* feet: world-fixed orientation (appendix A2, Eqs 42, 45, 48, 51: the ankle rotations are not
  multiplied by the body's), facing forward, hind feet at 135 deg about y (toe forward and 45
  deg down) in swing, fore feet level.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from lizard_mj import defaults, paper
from lizard_mj.errors import LizardInputError, lookup
from lizard_mj.jsonfile import read_json
from lizard_mj.outputs import check_settled

#: Table 4 names, in Table 4 order (radians).
PARAM_NAMES = (
    "waist_amplitude",
    "waist_phase",
    "tail_amplitude",
    "tail_phase",
    "hip_z_amplitude",
    "hip_z_offset",
    "hip_x_amplitude",
    "hip_y_amplitude",
    "knee_amplitude",
)
#: The optional tenth parameter: the stride period T (s). A gait without it runs at its
#: simulator's period (T = 0.03 s, section 4); Fig 13's points have periods of their own
#: (stride duration = stride length / 4 m/s at every amplitude, 24.3 to 34.0 ms).
PERIOD_PARAM = "period_s"
#: The nine Table 4 names and the period: a period-free search's vector.
FREE_PERIOD_NAMES = (*PARAM_NAMES, PERIOD_PARAM)
#: Bounds of ``period_s`` (s): from half the paper's T = 30 ms (twice its joint rates) to 1.5
#: times the real lizard's stride duration (80 +- 3 ms, Table 5), so that both the paper's
#: model (24-34 ms, Fig 13) and the real animal lie well inside.
PERIOD_BOUNDS_S = (0.015, 0.120)


@dataclass(frozen=True)
class GaitParams:
    """The nine design parameters of Table 4 (rad).

    Attributes:
        waist_amplitude: a4, waist amplitude (body2 relative to body1).
        waist_phase: b4, waist phase.
        tail_amplitude: a5, tail amplitude (body3 relative to body2).
        tail_phase: b5, tail phase.
        hip_z_amplitude: a20, left hip z amplitude.
        hip_z_offset: offset of the left hip z angle (Table 4 item 6).
        hip_x_amplitude: a21, left hip x amplitude (its offset equals it).
        hip_y_amplitude: a22, left hip y amplitude (offset 90 deg).
        knee_amplitude: a23, left knee amplitude.
        period_s: Stride period T (s), optional (:data:`PERIOD_PARAM`); None runs the gait
            at its simulator's period (T = 0.03 s). Within :data:`PERIOD_BOUNDS_S`.
    """

    waist_amplitude: float
    waist_phase: float
    tail_amplitude: float
    tail_phase: float
    hip_z_amplitude: float
    hip_z_offset: float
    hip_x_amplitude: float
    hip_y_amplitude: float
    knee_amplitude: float
    period_s: float | None = None

    @classmethod
    def from_vector(cls, x) -> GaitParams:
        """From the Table 4 vector (9 values, rad), or 10 with ``period_s`` (s) last."""
        x = list(x)
        if len(x) not in (len(PARAM_NAMES), len(FREE_PERIOD_NAMES)):
            raise LizardInputError(
                f"need {len(PARAM_NAMES)} gait parameters (or {len(FREE_PERIOD_NAMES)} with "
                f"{PERIOD_PARAM}), got {len(x)}"
            )
        return cls(*(float(v) for v in x)).validate()

    @classmethod
    def from_mapping(cls, values: dict) -> GaitParams:
        """From a mapping of the nine names to radians (and optionally ``period_s`` to seconds).

        Unknown or missing names are errors; a ``period_s`` of null is no period.
        """
        if not isinstance(values, dict):
            raise LizardInputError("gait parameters must be a JSON object of name: radians")
        unknown = sorted(set(values) - set(FREE_PERIOD_NAMES))
        if unknown:
            raise LizardInputError(
                f"unknown gait parameter {unknown[0]!r}: the names are {', '.join(PARAM_NAMES)} "
                f"(and optionally {PERIOD_PARAM})"
            )
        missing = [n for n in PARAM_NAMES if n not in values]
        if missing:
            raise LizardInputError(f"missing gait parameter {missing[0]!r}")
        out = {}
        names = [*PARAM_NAMES, *([PERIOD_PARAM] if values.get(PERIOD_PARAM) is not None else [])]
        for n in names:
            v = values[n]
            unit = "s" if n == PERIOD_PARAM else "rad"
            if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
                raise LizardInputError(f"gait parameter {n!r} must be a number ({unit}), got {v!r}")
            try:
                out[n] = float(v)
            except OverflowError:
                raise LizardInputError(
                    f"gait parameter {n!r} is too large to be an angle (rad)"
                ) from None
        return cls(**out).validate()

    @classmethod
    def from_json(cls, path: str | Path) -> GaitParams:
        """Read ``{"params": {...}}`` or a flat ``{name: radians}`` JSON file."""
        p = Path(path)
        check_settled(p.parent, str(p))  # a commit a killed run left half-done: not read
        data = read_json(p, "parameter file")
        if isinstance(data, dict) and isinstance(data.get("params"), dict):
            data = data["params"]
        return cls.from_mapping(data)

    def vector(self) -> np.ndarray:
        """Table 4 vector (rad), with ``period_s`` (s) appended when the gait has one."""
        names = PARAM_NAMES if self.period_s is None else FREE_PERIOD_NAMES
        return np.array([getattr(self, n) for n in names])

    def as_dict(self) -> dict[str, float]:
        """Name -> radians (and ``period_s`` -> seconds when the gait has a period)."""
        d = asdict(self)
        if self.period_s is None:
            del d[PERIOD_PARAM]
        return d

    def with_period(self, period_s: float | None) -> GaitParams:
        """The same joint motion at another stride period (s; None: the simulator's)."""
        return replace(self, period_s=None if period_s is None else float(period_s)).validate()

    def validate(self) -> GaitParams:
        """Raise :class:`LizardInputError` on a value the model cannot run.

        That is a non-finite value, an amplitude over 90 deg, a phase past
        :data:`PHASE_LIMIT` or a period outside :data:`PERIOD_BOUNDS_S`.
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == PERIOD_PARAM:
                lo, hi = PERIOD_BOUNDS_S
                if v is not None and not (math.isfinite(v) and lo <= v <= hi):
                    raise LizardInputError(
                        f"gait parameter {PERIOD_PARAM!r} must be within [{lo:g}, {hi:g}] s "
                        f"(stride period), got {v:g}"
                    )
                continue
            if not math.isfinite(v):
                raise LizardInputError(f"gait parameter {f.name!r} must be finite, got {v}")
            if f.name.endswith("amplitude") and abs(v) > math.pi / 2:
                raise LizardInputError(
                    f"gait parameter {f.name!r} must be within +-90 deg, got {math.degrees(v):.1f}"
                )
            if f.name.endswith("phase") and abs(v) > PHASE_LIMIT:
                raise LizardInputError(
                    f"gait parameter {f.name!r} must be within +-{PHASE_LIMIT:g} rad (a phase; "
                    f"beyond that sin() of it is noise), got {v:g}"
                )
        return self


#: Largest phase (rad) a gait may give: 2 pi times 100 turns is still exact to 1e-13 rad.
PHASE_LIMIT = 2 * math.pi * 100

#: Named gaits (Table 4 order, rad): ``authors``, the authors' published optimum
#: (RunLizard.m); ``optimum``, the best gait our CMA-ES found for Eq 21 at 4 m/s on this model
#: (paper morphology, weld stance, yaw held all stride), as printed by
#: ``lizard-mj optimize --out DIR --budget 8000 --restarts 4`` (seed 1, MuJoCo 4.0.1):
#: cost_eq21 0.01045 N^2 m^2 at 3.950 m/s (the authors' gait:
#: 0.717 at 4.44 m/s). The tests re-evaluate it; ``lizard-mj optimize``
#: finds it again from the authors' gait.
PRESETS: dict[str, GaitParams] = {
    "authors": GaitParams.from_vector(list(paper.AUTHORS_X)),
    "optimum": GaitParams.from_vector(
        [
            0.653868742575878,
            -0.541481417351735,
            -0.6679480133834486,
            0.3413322543376869,
            0.6445680132740739,
            0.450113973487263,
            0.5612502427006772,
            -0.7923679799784561,
            0.45946617297775605,
        ]
    ),
}


def preset(name: str) -> GaitParams:
    """A named preset (``authors`` or ``optimum``)."""
    return lookup(PRESETS, name, "preset")


#: Stance contact models: ``weld``, the paper's (Eq 11: J_c is the Jacobian of the foot's
#: position and angle, f_c the reaction force and moment): from touch-down to lift-off the
#: foot is held in position, heading and roll and pitches about the toe as Fig 8 has it; the
#: ground's moment on it is the GRM. ``connect``: the toe alone is pinned (a point contact,
#: no ground moment; the GRM servo at the head holds the yaw in stance too).
STANCE_MODELS = defaults.STANCE_MODELS

#: When the pelvis yaw is held on 20 deg sin(2 pi t / T): ``always``, as the paper
#: prescribes it, by the ground through the stance foot and by the GRM servo at the head in
#: flight (and in a ``connect`` stance); ``stance``, only while a hind foot is on the ground
#: (no external moment in flight: the yaw moves as the body's angular momentum lets it).
YAW_HOLDS = defaults.YAW_HOLDS


@dataclass(frozen=True)
class GaitConfig:
    """Fixed settings of the gait (SI units, rad).

    Attributes:
        period: Stride period T (s), section 4.
        pelvis_amplitude: Pelvis yaw amplitude (rad): 20 deg sin(2 pi t / T).
        hind_ankle_angle: World-frame hind foot angle about y in swing (rad), 135 deg.
        speed: Forward speed (m/s) the run starts at; the stance legs set it from then on.
        periods: Periods simulated; the last one is measured.
        yaw_hold: When the pelvis yaw is held (:data:`YAW_HOLDS`): ``always`` (the paper) or
            ``stance`` only (no external moment in flight, the physical choice).
        stance: Stance contact model (:data:`STANCE_MODELS`): ``weld`` (the paper's) or
            ``connect`` (the toe alone pinned).
    """

    period: float = paper.GAIT_PERIOD
    pelvis_amplitude: float = paper.PELVIS_AMPLITUDE
    hind_ankle_angle: float = paper.HIND_ANKLE_SWING
    speed: float = paper.RUN_SPEED
    periods: int = 4
    yaw_hold: str = "always"
    stance: str = "weld"

    def validate(self) -> GaitConfig:
        """Raise :class:`LizardInputError` on a value the model cannot run with."""
        for name, lo, hi, unit in (
            ("period", 1e-3, 10.0, "s"),
            ("pelvis_amplitude", 0.0, math.pi / 2, "rad"),
            ("hind_ankle_angle", math.pi / 2, math.pi, "rad"),
            ("speed", 0.0, 50.0, "m/s"),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise LizardInputError(f"{name} must be in [{lo:g}, {hi:g}] {unit}, got {v:g}")
        if not (isinstance(self.periods, int) and 2 <= self.periods <= 1000):
            raise LizardInputError(f"periods must be an integer in [2, 1000], got {self.periods}")
        if self.yaw_hold not in YAW_HOLDS:
            raise LizardInputError(f"yaw_hold must be 'always' or 'stance', got {self.yaw_hold!r}")
        if self.stance not in STANCE_MODELS:
            raise LizardInputError(f"stance must be 'weld' or 'connect', got {self.stance!r}")
        return self


def _sine(a: float, b: float, c: float, wt: np.ndarray, w: float):
    """A sin(wt + b) + c and its rate."""
    return a * np.sin(wt + b) + c, a * w * np.cos(wt + b)


def tail_motion(
    params: GaitParams, cfg: GaitConfig, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The tail's desired angle and rate (rad, rad/s) at times ``t`` (s), Table 3."""
    w = 2 * math.pi / cfg.period
    return _sine(params.tail_amplitude, params.tail_phase, 0.0, w * np.asarray(t, dtype=float), w)


def joint_motion(
    params: GaitParams, cfg: GaitConfig, t: np.ndarray, sweep_phase: float = 0.0
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Desired angle and rate (rad, rad/s) of every joint but the ankles, at times ``t`` (s).

    ``sweep_phase`` (rad) is the phase of the hind legs' fore-aft sweep (hip z): 0 in Table 3;
    the free trunk's :class:`~lizard_mj.biomech.compliant.Stance` may turn it, which times the
    sweep against the stance the hip x and knee make (touch-down timing).

    Returns:
        ``{joint name: (q, qdot)}`` for root_yaw, waist, tail and the shoulder, hip and knee
        joints (Table 3); the ankles follow from the world-fixed foot orientation
        (:mod:`lizard_mj.biomech.sim`).
    """
    p = params
    w = 2 * math.pi / cfg.period
    wt = w * np.asarray(t, dtype=float)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    waist = _sine(p.waist_amplitude, p.waist_phase, 0.0, wt, w)
    pelvis = _sine(cfg.pelvis_amplitude, 0.0, 0.0, wt, w)
    out["root_yaw"] = (pelvis[0] - waist[0], pelvis[1] - waist[1])
    out["waist"] = waist
    out["tail"] = tail_motion(p, cfg, t)
    left = {
        "hip_z": (p.hip_z_amplitude, sweep_phase, p.hip_z_offset),
        "hip_x": (p.hip_x_amplitude, math.pi / 2, p.hip_x_amplitude),
        "hip_y": (p.hip_y_amplitude, 0.0, math.pi / 2),
        "knee": (p.knee_amplitude, 3 * math.pi / 2, -(2 * p.hip_x_amplitude - p.knee_amplitude)),
    }
    for j, (a, b, c) in left.items():
        out[f"hind_left_{j}"] = _sine(a, b, c, wt, w)
        # Mirror (sign -1 for rotations about z and x, +1 about y), half a period later.
        s = 1.0 if j.endswith("_y") else -1.0
        out[f"hind_right_{j}"] = _sine(s * a, b + math.pi, s * c, wt, w)
    zero = np.zeros_like(wt)
    for side in ("left", "right"):
        for j in ("shoulder_z", "shoulder_x", "shoulder_y", "knee"):
            out[f"fore_{side}_{j}"] = (zero, zero)
    return out
