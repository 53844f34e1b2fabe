"""A compliant stance for the free trunk: a leg spring instead of a brace, a toe pressed in.

With the plan of section 3B the stance toe is planned *on* the floor and the hind legs'
servos are braced stiff: the foot then skims the floor with no force and the weight is
carried by the touch-downs' impacts (docs/free_trunk_compliant.md measures it). A
:class:`Stance` changes two things while the plan has a foot in stance: the leg's servos keep
a share of their gains (a leg spring instead of a brace) and the toe is planned a little
below the floor (the spring's preload). :class:`~lizard_mj.biomech.free.FreeSim` runs it
(:attr:`~lizard_mj.biomech.free.FreeSim.stance`); :mod:`.unaided_search` searches for a gait
and a stance that run with no residual servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lizard_mj import defaults
from lizard_mj.errors import LizardInputError


@dataclass(frozen=True)
class Stance:
    """The hind legs in their planned stance on the free trunk: a compliant, pressed stance.

    ``stiffness``: the share of their servo gains (kp and kv) a hind leg's servos keep while
    the plan has that foot in stance (1: all of them, the braced leg of
    :class:`~lizard_mj.biomech.free.FreeSim`); ``depth_m``: how far below the floor the stance
    ankle puts the toe (m; 0: on the floor, the plan of section 3B); ``sweep_phase``: the phase
    of the hind legs' fore-aft sweep (hip z, rad; 0: Table 3's), which times the sweep against
    the stance (touch-down timing: where in its sweep the foot lands). Bounds:
    :data:`~lizard_mj.defaults.FREE_STANCE_BOUNDS`.
    """

    stiffness: float = 1.0
    depth_m: float = 0.0
    sweep_phase: float = 0.0

    def validate(self) -> Stance:
        """Raise :class:`LizardInputError` on a value outside its bounds."""
        for name, unit in (("stiffness", ""), ("depth_m", " m"), ("sweep_phase", " rad")):
            lo, hi = defaults.FREE_STANCE_BOUNDS[name]
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise LizardInputError(
                    f"stance {name} must be in [{lo:g}, {hi:g}]{unit}, got {v:g}"
                )
        return self

    def as_dict(self) -> dict:
        """The stance as a JSON mapping (``sweep_phase`` where it is not Table 3's)."""
        out = {"stiffness": self.stiffness, "depth_m": self.depth_m}
        return {**out, "sweep_phase": self.sweep_phase} if self.sweep_phase else out


def set_phase_gains(m, base: tuple, hind_act: list, flags, stance: Stance, scale) -> None:
    """The servo gains of one contact phase of the plan, with ``stance``'s legs (in place).

    ``m`` the free model; ``base``: every servo's kp (``gainprm[:, 0]``) and bias
    (``biasprm[:, 1:3]``) of the braced set-up; ``hind_act``: each hind leg's actuators (left,
    right); ``flags``: the plan's stance (left, right); ``scale`` (the phase's rows, nu)
    takes each servo's share of its gains.
    """
    share = np.ones(m.nu)
    for i in range(2):
        if flags[i]:
            share[hind_act[i]] = stance.stiffness
    m.actuator_gainprm[:, 0] = base[0] * share
    m.actuator_biasprm[:, 1:3] = base[1] * share[:, None]
    scale[:] = share


__all__ = ["Stance", "set_phase_gains"]
