"""The identification's proof against MuJoCo (docs/performance.md, Identification against known
plants): sysid_mujoco.py's two runs along the designed motions of identify_excite.toml and
identify_validate.toml, with their sensor noise, identified by `upsps-twin identify` with the
default options; each figure within the bound of the rapier proof, and every key of the report's
`robot_distribution` within 4 reported standard deviations of the truth. About 30 s."""

from __future__ import annotations

import numpy as np
import pytest

import sysid_mujoco as sysid
from paths import BIN
from report import REPORT


@pytest.fixture(scope="module")
def proof(tmp_path_factory) -> sysid.Proof:
    if not BIN.is_file():
        pytest.fail(f"{BIN}: no upsps-twin binary; build it (cargo build --release) or set UPSPS_BIN")
    p = sysid.check(BIN, tmp_path_factory.mktemp("sysid_mujoco"))
    for key, value in p.figures.items():
        REPORT.figure(f"sysid_mujoco_{key}", value, sysid.BOUNDS[key], "", "identification against MuJoCo")
    return p


@pytest.mark.parametrize("figure", list(sysid.BOUNDS))
def test_identified_figure_is_within_its_bound(proof, figure):
    value, bound = proof.figures[figure], sysid.BOUNDS[figure]
    assert value <= bound, f"{figure} = {value:.4g}, bound {bound:g}; z-scores {proof.z}"


def test_every_distribution_key_is_reported_and_near_the_truth(proof):
    # The default estimate set: the payload (mass, centre of mass) and the friction of each limb.
    keys = ["platform.mass", *(f"platform.com[{i}]" for i in range(3))]
    keys += [f"friction.{k}[{i}]" for k in ("coulomb", "viscous") for i in range(4)]
    assert sorted(proof.z) == sorted(keys)
    far = {k: round(z, 2) for k, z in proof.z.items() if not abs(z) <= sysid.BOUNDS["distribution_max_abs_z"]}
    assert not far, f"keys beyond 4 reported standard deviations of the truth: {far}"


def test_the_reference_is_the_scenarios_and_consistent(tmp_path):
    ref = sysid.reference(BIN, sysid.SCENARIOS[0], tmp_path)
    assert len(ref.t) == 20001 and ref.t[-1] == pytest.approx(20.0)
    # identify_excite.toml: centre (0.318 m, 0, 0, -25 deg), at rest at both ends (the window).
    np.testing.assert_allclose(ref.x[0], [0.318, 0.0, 0.0, np.radians(-25.0)], atol=1e-12)
    np.testing.assert_allclose(ref.xd[[0, -1]], 0.0, atol=1e-9)
    # Rates and accelerations are those of the positions: fourth-order central differences
    # (error O(dt^4), 3e-8 of the largest value on this motion).
    def rate(y):
        return (-y[4:] + 8 * y[3:-1] - 8 * y[1:-3] + y[:-4]) / (12 * sysid.PERIOD)

    for y, yd in [(ref.x, ref.xd), (ref.xd, ref.xdd)]:
        err = np.abs(rate(y) - yd[2:-2]).max(axis=0) / np.abs(yd).max(axis=0)
        assert np.all(err < 1e-6), f"relative difference {err} per axis"
    assert (ref.seed, ref.q_noise, ref.tau_noise) == (1, 1e-5, 0.2)


def test_a_rows_force_is_the_mean_of_the_forces_held_either_side():
    held = np.zeros((3, 9))
    held[:, 0] = [0.0, 1e-3, 2e-3]
    held[:, 1:5] = 0.3
    held[:, 5:9] = [[1.0] * 4, [3.0] * 4, [7.0] * 4]
    rows = sysid.record(held, 0.0, 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(rows[:, 5], [1.0, 2.0, 5.0])
    np.testing.assert_array_equal(rows[:, :5], held[:, :5])
