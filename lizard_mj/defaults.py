"""The library's defaults and choices that are not the paper's, in one place.

The paper's own numbers live in :mod:`lizard_mj.paper`; this module holds the settings this
package chose (search budgets, backends, contact models, the speed hold), each read by the
function or class that uses it as its default and by the CLI's help. It imports nothing
heavy, so ``lizard-mj --help`` stays fast.
"""

from __future__ import annotations

import math

#: Where batched gait evaluations run (:class:`lizard_mj.biomech.parallel.Evaluator`).
BACKENDS = ("serial", "threads", "processes", "ray")
DEFAULT_BACKEND = "threads"
#: MuJoCo integrators the 33-DOF model accepts; the first is the default.
INTEGRATORS = ("discrete", "implicitfast", "implicit", "Euler")
#: MuJoCo integrators the three-link model accepts; the first (the paper's RK4) the default.
THREE_LINK_INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
#: Where the GRM servo acts: the paper's virtual yaw joint at the head, or the pelvis.
GRM_PLACES = ("root", "pelvis")
#: Stance contacts (:class:`lizard_mj.biomech.gait.GaitConfig`); the first is the paper's.
STANCE_MODELS = ("weld", "connect")
#: When the pelvis yaw is held: all stride (the paper) or only in stance.
YAW_HOLDS = ("always", "stance")
#: The morphologies by name (:data:`lizard_mj.biomech.model.MORPHOLOGIES`).
MORPHOLOGY_NAMES = ("paper", "authors-code")

#: The speed hold of the searches: band half-width (m/s) and penalty weight (N^2 m^2/(m/s)^2).
SPEED_TOL = 0.05
SPEED_WEIGHT = 100.0

#: Offscreen video: the views, and the frame rate (frames/s) and size (pixels) of a video.
CAMERAS = ("top", "side", "track", "quad")
VIDEO = {"fps": 30.0, "width": 640, "height": 480}
#: A gait video: its view, stride periods shown, seconds of video per simulated second.
GAIT_VIDEO = {"camera": "track", "periods": 2, "slowdown": 25.0}
#: A three-link video: its view and slow-down.
THEORY_VIDEO = {"camera": "top", "slowdown": 10.0}

#: ``lizard-mj optimize``: CMA-ES evaluations, seed, initial step (box widths), start, restarts.
OPTIMIZE = {"budget": 3000, "seed": 1, "sigma0": 0.15, "start": "authors", "restarts": 2}
#: Fig 10 sweep: seconds between writes of finished points.
FIG10_FLUSH_S = 5.0
#: Fig 13 sweep: CMA-ES evaluations per amplitude and pass, initial step, seed, whether the
#: stride period is searched, and the passes (None: 2 with the period free, 1 without).
FIG13 = {"budget": 400, "sigma0": 0.08, "seed": 1, "free_period": True, "passes": None}
#: Fig 13 evaluations a search that settle the stride trend: the sweep's default and the full
#: ``reproduce``'s (each pass alone gives the trend the kept points give at 200 and at 400 on
#: the settled evaluation, docs/models.md gives the passes' rho; 400 leaves more margin).
FIG13_SETTLED_BUDGET = FIG13["budget"]
#: The sweeps' time step (s) at T = 30 ms: T/1500, each period on 1500 steps (the paper used
#: T/1000); ``fig10_summary.json`` and ``fig13_summary.json`` (``timestep_check``) re-run
#: some of their points at REFERENCE_TIMESTEP and give the difference (docs/models.md).
FIG10_TIMESTEP = 2e-5
FIG13_TIMESTEP = 2e-5
#: The model file's own step (s; mjcf/lizard.xml), what a spec's ``timestep=None`` means: the
#: step against which a sweep at a coarser step states its error.
REFERENCE_TIMESTEP = 1e-5

#: The free trunk's ground (``--trunk free``): MuJoCo's frictional contacts, elliptic cone.
#: ``mu``: Coulomb friction of foot on ground, MuJoCo's own default (1.0), high-friction
#: ground (rough sand and rock, where the zebra-tailed lizard runs, are not slippery; the
#: paper's welded foot is the limit mu -> inf); an option, ``--mu``. Torsional friction: mu
#: times the toe's contact radius (half the foot's width), the twist a toe patch resists.
#: ``timeconst_s``: the contact's time constant (soft-constraint solref), 20 steps of the
#: model's 1e-5 s step (docs/free_trunk.md measures the results' change with it);
#: ``dampratio``: critical.
FREE_GROUND = {"mu": 1.0, "timeconst_s": 2e-4, "dampratio": 1.0}
#: The softest contact a free run takes (s): a third of the 30 ms period, the stance of a
#: duty factor near the real lizard's (Table 5); a ground slower than that cannot return a
#: foot within its stance.
FREE_TIMECONST_MAX_S = 0.01
#: The free trunk's residual actuators (OpenSim's residual reduction): PD servos on root_z,
#: root_roll and root_pitch toward the rail's values (and the GRM servo on root_yaw), at the
#: other servos' bandwidth times ``--residuals`` (1: nearly the rail; 0: none, the trunk free).
FREE_RESIDUAL_SCALE = 1.0
#: A free-trunk gait falls over when the trunk's roll or pitch passes this (deg) or a trunk
#: segment's end goes below the ground.
FREE_FALL_TILT_DEG = 60.0
#: The free trunk's compliant stance (lizard_mj.biomech.compliant.Stance): the share of their
#: braced servo gains the hind legs keep in their planned stance (1: all, the default), and
#: how far below the floor the stance ankle puts the toe (m; 0: on it, the default). The
#: bounds a search of them keeps: gains from 1/1000 of the braced ones to all of them; a toe
#: pressed in up to 1 mm, under a quarter of the swing toe's lowest clearance above the ground
#: (half the hind foot's vertical extent, 13 mm x sin 135 deg / 2 = 4.6 mm, section 3B); the
#: hind legs' fore-aft sweep turned by up to half a period either way (0: Table 3's phase).
FREE_STANCE_BOUNDS = {
    "stiffness": (1e-3, 1.0),
    "depth_m": (0.0, 1e-3),
    "sweep_phase": (-math.pi, math.pi),
}
#: ``lizard-mj optimize --trunk free``: CMA-ES evaluations, and the residual weight w of
#: f = Eq 21 + w R (R the residual effort, N^2 m^2; lizard_mj.biomech.free_search): a residual
#: costs this many times a joint torque of the same size.
FREE_SEARCH = {"budget": 400, "residual_weight": 100.0}
#: The weight w_J of the residuals' vertical impulse J (m g T) in ``reproduce``'s free-trunk
#: searches, f + w_J J^2: R weighs the vertical residual by the COM height, so unpriced the
#: search leaves most of the weight to the residuals (docs/free_trunk.md measures both).
#: ``optimize --trunk free`` keeps 0 unless told.
REPRODUCE_IMPULSE_WEIGHT = 100.0
