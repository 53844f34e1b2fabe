"""The numbers of Kim, Kim, Park & Seo, PLOS ONE 15(12): e0243798 (2020), in one place.

Each value names where it is given (section, equation, table or figure). SI units unless the
name says otherwise (``_DEG``, ``_MM``, ``_MS``, ``_G``). The models, the studies and the report
read the paper from here; nothing else in the package types a number of the paper.
"""

from __future__ import annotations

import math

# ------------------------------------------------------------------ both models
#: Running speed of the model and of the real lizard (m/s): sections 2D and 4, Table 5.
RUN_SPEED = 4.0
#: Pelvis yaw amplitude (rad): q2 = 20 deg sin(2 pi t / T), sections 2B and 3B.
PELVIS_AMPLITUDE = math.radians(20.0)

# ---------------------------------------------------- three-link model (section 2)
#: Pelvis yaw and stride period Tp (s), section 2C.
THEORY_PERIOD = 0.092
#: Stance share of a stride per foot, Fig 4.
THEORY_DUTY = 0.2
#: Peak fore-aft and lateral ground reaction force (N), Fig 4a and 4b.
GRF_FX_PEAK = 0.03
GRF_FY_PEAK = 0.02
#: Touch-down distance of the foot from the posterior body's centre of mass (m), section 2B.
FOOT_DISTANCE = 0.038
#: Touch-down angle of the foot from the posterior body's heading (rad), section 2B.
FOOT_ANGLE = math.radians(45.0)
#: Anterior, posterior, tail widths (m), section 2B (the links are cylinders).
THREE_LINK_WIDTHS = (0.0165, 0.013, 0.0045)
#: Fig 5 (a)-(e): lengths l1, l2, l3 (mm) and masses m1, m2, m3 (g), from its caption.
FIG5_VARIANTS_MM_G = {
    "a": (66, 42, 84, 4.0, 4.0, 2.0),
    "b": (60, 40, 92, 4.0, 4.0, 2.0),
    "c": (72, 42, 78, 4.0, 4.0, 2.0),
    "d": (66, 42, 84, 4.2, 4.0, 1.8),
    "e": (66, 42, 84, 3.8, 4.0, 2.2),
}
#: Fig 6 / section 2D: phase difference of the model's waist and tail to the real lizard's,
#: in periods T.
FIG6_PHASE_ERROR_T = {"waist": 0.002, "tail": 0.067}

# ---------------------------------------------- biomechanical model (sections 3-4)
#: Stride period T of the main simulation (s), section 4.
GAIT_PERIOD = 0.03
#: World-frame hind foot angle about y in swing (rad), section 3B and Fig 8.
HIND_ANKLE_SWING = math.radians(135.0)
#: Table 2: links body1..3, fore femur, tibia, foot, hind femur, tibia, foot.
TABLE2_LENGTHS = (0.066, 0.042, 0.084, 0.016, 0.012, 0.015, 0.019, 0.021, 0.013)  # m
TABLE2_WIDTHS = (0.0165, 0.013, 0.0045, 0.004, 0.003, 0.003, 0.0075, 0.0045, 0.0035)  # m
TABLE2_MASSES = (
    0.0036,
    0.0029,
    0.0020,
    0.00011,
    0.00006,
    0.00003,
    0.00036,
    0.00018,
    0.00008,
)  # kg
#: Shoulder and hip offsets (x, y) from body1's / body2's centre (m), appendix A2.
SHOULDER_OFFSET = (0.0, 0.00825)
PELVIS_OFFSET = (0.0, 0.0065)
#: The authors' published optimum x (Table 4 order, rad), as their RunLizard.m holds it.
AUTHORS_X = (
    0.30188,
    1.37730371856547,
    -0.698124196136074,
    3.26143965402836,
    0.377165908378455,
    -0.146235510910942,
    0.139626340159546,
    -0.541222889200813,
    -0.314159265358979,
)
#: Table 5: the paper's model (40 deg body joints) and Callisaurus draconoides [13], mean, sd.
TABLE5 = (
    # key, label, unit, paper model, real mean, real sd
    ("speed_m_s", "Speed", "m/s", 4.0, 4.0, 0.1),
    ("stride_length_mm", "Stride length", "mm", 135.2, 319.0, 11.0),
    ("stride_width_mm", "Stride width", "mm", 40.9, 51.0, 4.0),
    ("stride_duration_ms", "Stride duration", "ms", 34.0, 80.0, 3.0),
    ("duty_factor", "Duty factor", "%", 25.7, 24.0, 1.0),
    ("hip_height_mm", "Hip height", "mm", 30.3, 28.0, 1.0),
)
#: The real lizard's stride duration (s) and its SD, Table 5.
REAL_STRIDE_DURATION_S = next(r[4] for r in TABLE5 if r[0] == "stride_duration_ms") * 1e-3
REAL_STRIDE_DURATION_SD_S = next(r[5] for r in TABLE5 if r[0] == "stride_duration_ms") * 1e-3
#: Fig 12: tiptoe trajectory extents (mm) of the paper's model and of the real lizard.
FIG12_MODEL_MM = {"x": 58.5, "y": 25.8, "z": 8.7}
FIG12_REAL_MM = {"x": 199.0, "y": 49.0, "z": 56.0}
#: Fig 10: panel amplitudes (deg) of the waist (rows) and the tail (columns), and the phase
#: samples per axis of each panel.
FIG10_AMPLITUDES_DEG = (10.0, 20.0, 30.0, 40.0)
FIG10_RESOLUTION = 40
#: Fig 13: 20 amplitudes from 2 to 40 deg, and its end points (2 deg -> 40 deg) with the
#: flat duty factor.
FIG13_AMPLITUDES_DEG = tuple(float(a) for a in range(2, 41, 2))
FIG13_PAPER = {
    "stride_length_mm": (97.8, 135.2),
    "stride_duration_ms": (24.3, 34.0),
    "stride_frequency_hz": (41.2, 29.4),
    "duty_factor": (0.257, 0.257),
}
