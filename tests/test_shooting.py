"""The free lizard's stride map (lizard_mj.biomech.shooting): its physics and its Newton solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lizard_mj.biomech import free_study, gait, shooting
from lizard_mj.biomech.free import FreeSim
from lizard_mj.errors import LizardInputError

STEP = 3e-5  # T / 1000, the authors' step: a quick stride


@pytest.fixture(scope="module")
def smap():
    return shooting.StrideMap(FreeSim(timestep=STEP), gait.preset("optimum"), residual_scale=1.0)


def _start(smap):
    _, _, qpos, qvel = smap.sim.start_state(smap.params)
    return qpos, qvel


def test_the_stride_map_is_the_free_simulator_s_period(smap):
    """One period of the map is the simulator's run from the same state, bit for bit."""
    sim, n = smap.sim, smap.n
    z = smap.z_of(*_start(smap))
    img, fell = smap(z[None])
    qpos, qvel = smap.qpos_qvel(z, xy=np.zeros(2))  # the map starts at x = y = 0
    run = sim.run_from(smap.plan, smap.k0, qpos, qvel, smap.params, 1.0, periods=2)
    assert run.fell_at is None and not fell[0]
    assert np.array_equal(img[0], smap.z_of(run.qpos[n], run.qvel[n]))


def test_the_stride_map_is_deterministic_whatever_runs_beside_it(smap):
    qpos, qvel = _start(smap)
    z = smap.z_of(qpos, qvel)
    alone, _ = smap(z[None])
    other = z + 1e-3 * smap.scale
    beside, _ = smap(np.stack([other, z, other]))
    assert np.array_equal(alone[0], beside[1])
    smap.sim.run(gait.preset("authors"), residual_scale=0.5, periods=2)  # another gait between
    again, _ = smap(z[None])
    assert np.array_equal(alone[0], again[0])


def test_with_no_residual_the_stride_turns_with_the_floor(smap):
    """The floor is the same in every heading: a turned start gives the turned image."""
    unaided = smap.at_scale(0.0)
    m, nkeep = unaided.sim.model, len(unaided.q_keep)
    yaw = int(np.flatnonzero(unaided.q_keep == m.jnt_qposadr[m.joint("root_yaw").id])[0])
    vxy = nkeep + np.array([m.jnt_dofadr[m.joint(j).id] for j in ("root_x", "root_y")])
    qpos, qvel = _start(unaided)
    z = unaided.z_of(qpos, qvel)

    def turn(z, psi):
        c, s = math.cos(psi), math.sin(psi)
        out = z.copy()
        out[yaw] += psi
        out[vxy] = [c * z[vxy[0]] - s * z[vxy[1]], s * z[vxy[0]] + c * z[vxy[1]]]
        return out

    psi = 0.7
    img, fell = unaided(np.stack([z, turn(z, psi)]))
    assert not fell.any()
    moved = np.linalg.norm((img[0] - z) / unaided.scale)
    assert moved > 0.1  # the stride does something
    err = np.linalg.norm((turn(img[0], psi) - img[1]) / unaided.scale)
    assert err < 1e-8 * moved
    # with the GRM yaw servo's gains back, the heading is held: no such symmetry
    held, _ = smap(np.stack([z, turn(z, psi)]))
    assert np.linalg.norm((turn(held[0], psi) - held[1]) / smap.scale) > 1e-3


class _Affine:
    """A linear stride map z -> A (z - z*) + z*, with a known fixed point and multipliers."""

    def __init__(self, mult: np.ndarray, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        n = len(mult)
        basis = rng.normal(size=(n, n))
        self.a = basis @ np.diag(mult) @ np.linalg.inv(basis)
        self.fixed = rng.normal(size=n)
        self.scale = np.linspace(1.0, 30.0, n)  # positions and rates, as the lizard's
        self.nz = n
        self.evaluations = 0

    def __call__(self, zs):
        zs = np.atleast_2d(zs)
        self.evaluations += len(zs)
        img = (zs / self.scale - self.fixed) @ self.a.T + self.fixed
        return img * self.scale, np.zeros(len(zs), dtype=bool)


def test_newton_finds_an_unstable_orbit_and_its_multipliers():
    """On a map whose orbit and multipliers are known, Newton closes it and floquet finds them."""
    mult = np.array([3.0, -1.8, 0.9, 0.5, 0.2, 0.05])
    f = _Affine(mult)
    z0 = (f.fixed + 0.05) * f.scale
    z, closure, jac = shooting.newton(f, z0, tol=1e-10, fd_step=1e-6, max_step=1.0)
    assert closure[-1] < 1e-10 < closure[0]
    assert np.allclose(z / f.scale, f.fixed, atol=1e-9)
    assert np.allclose(np.sort(np.abs(shooting.floquet(jac))), np.sort(np.abs(mult)), atol=1e-6)


def test_the_trust_region_takes_more_iterations_not_a_wrong_answer():
    f = _Affine(np.array([2.5, 0.7, 0.3]))
    z0 = (f.fixed + 1.0) * f.scale
    _, capped, _ = shooting.newton(f, z0, tol=1e-10, max_step=0.1, max_iter=60)
    _, free, _ = shooting.newton(f, z0, tol=1e-10, max_step=100.0)
    assert capped[-1] < 1e-10 and free[-1] < 1e-10
    assert len(capped) > len(free)


def test_smoothness_reads_a_smooth_map_s_gain_at_every_size():
    f = _Affine(np.array([2.0, 0.5, 0.1]))
    rows = shooting.smoothness(f, f.fixed * f.scale)
    gains = [r["gain_max"] for r in rows]
    assert max(gains) / min(gains) < 1 + 1e-6


@pytest.mark.parametrize("scale", [-0.1, 1.5, math.nan])
def test_a_residual_scale_outside_0_1_is_refused(smap, scale):
    with pytest.raises(LizardInputError, match="residual scale"):
        smap.at_scale(scale)


def test_by_period_s_last_period_is_the_measured_one(smap):
    sim = smap.sim
    run = sim.run(smap.params, residual_scale=1.0, periods=2)
    rows = free_study.by_period(sim, run)
    assert [r["period"] for r in rows] == [1, 2]
    gr = free_study.ground(sim, run)
    assert rows[-1]["feet_impulse_over_mgT"] == pytest.approx(gr["vertical_impulse_over_mgT"])
    assert rows[-1]["speed_m_s"] == pytest.approx(free_study.measure(sim, run)["speed_m_s"])
