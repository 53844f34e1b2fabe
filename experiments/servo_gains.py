"""Derive the three-link servo gains of mjcf/three_link.xml and check their stability.

kp_i = w^2 M_ii and kv_i = 2 zeta w M_ii, with M the inertia of (root_yaw, waist, tail) once
the free root slides are eliminated (Schur complement), at the straight pose, variant (a).
Prints the gains, the closed-loop eigenvalues of the linearised servo loop and the largest
|lambda| dt (RK4 is stable for real lambda dt up to about 2.78).

Usage: python experiments/servo_gains.py [--omega RAD_PER_S] [--zeta Z] [--timestep S]
"""

from __future__ import annotations

import argparse

import numpy as np

from lizard_mj.three_link.model import compile_model, servo_inertia_matrix

p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
)
p.add_argument("--omega", type=float, default=300.0, help="servo bandwidth w (rad/s), default 300")
p.add_argument("--zeta", type=float, default=1.0, help="damping ratio, default 1 (critical)")
p.add_argument("--timestep", type=float, default=2.5e-5, help="integration step (s)")
a = p.parse_args()

m = compile_model()
Me = servo_inertia_matrix(m)  # full matrix, for the closed-loop eigenvalues
names = ("root_yaw", "waist", "tail")
kp = a.omega**2 * np.diag(Me)
kv = 2 * a.zeta * a.omega * np.diag(Me)
print(
    f"gait angular frequency 2 pi / 0.092 s = {2 * np.pi / 0.092:.1f} rad/s; servo w = {a.omega:g}"
)
for n, mi, p_, v_ in zip(names, np.diag(Me), kp, kv, strict=True):
    print(f"  {n:9s} M_ii = {mi:.4e} kg m^2   kp = {p_:.4g} N m/rad   kv = {v_:.4g} N m s/rad")
print(
    "  compiled (make_spec derives them per morphology):",
    {
        n: (float(m.actuator_gainprm[i, 0]), float(-m.actuator_biasprm[i, 2]))
        for i, n in enumerate(("waist", "tail", "root_yaw"))
    },
)
K, D = np.diag(kp), np.diag(kv)
S = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(Me, K), -np.linalg.solve(Me, D)]])
ev = np.linalg.eigvals(S)
print("closed-loop |lambda| (1/s):", np.sort(np.abs(ev)).round(0))
print(f"max |lambda| dt = {np.abs(ev).max() * a.timestep:.2f} at dt = {a.timestep:g} s")
print(f"tracking-error scale (w0/w)^2 = {(2 * np.pi / 0.092 / a.omega) ** 2:.3f} of the amplitude")

# Discretisation noise in the sampled torque near the optimum, for this w and for w = 1000.
from lizard_mj.three_link.sim import ThreeLinkSim  # noqa: E402

x = np.array([0.49, -3.1, 0.485, 3.13])  # near the optimum of variant (a)


def waist_torque(omega: float, dt: float) -> np.ndarray:
    ev = ThreeLinkSim(timestep=dt, servo_bandwidth=omega).evaluate(x[None])[0]
    return ev.series["waist_torque"][:: round(ev.t.size / 368)][:368]


print("max waist-torque error near the optimum vs a 3.125e-6 s reference (zeta = 1):")
for omega in sorted({a.omega, 1000.0}):
    ref = waist_torque(omega, 3.125e-6)
    err = np.abs(waist_torque(omega, a.timestep) - ref).max()
    print(
        f"  w = {omega:6.0f} rad/s, dt = {a.timestep:g} s: {err:.2e} N m "
        f"(peak torque there {np.abs(ref).max():.2e} N m)"
    )
