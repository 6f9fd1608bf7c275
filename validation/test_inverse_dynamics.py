"""Exact inverse dynamics vs MuJoCo (docs/validation.md).

For N seeded random states in the workspace, `upsps-twin inverse-dynamics` gives tau; MuJoCo
gives tau from the generated MJCF by the exact closed-chain method of mjchain.py. The two must
agree to max |tau_rust - tau_mujoco| / max |tau| < 1e-6 for the `exact` variant.

The same comparison is made term by term (M, C, G in actuator-force form), so that a failure
names the wrong term. The Rust side gets its terms from the same CLI, with extra rows per state:
G from (x, 0, 0), C + G from (x, x_dot, 0), and the k-th column of the M term from
(x, 0, e_k) minus G (the forces are affine in x_ddot).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from mjchain import ClosedChain
from report import REPORT
from robot import Workspace, sample_states

N_STATES = 200
SEED = 20240601
BOUND = 1e-6  # on tau: the acceptance bound of docs/validation.md
# Each term alone must agree far more closely: the method's own floor is about 2e-13 here, and
# small physical terms hide under the 1e-6 bound on tau. Dropping the U-joint spin (axial
# inertia 2.4e-5 kg m^2) moves tau by only ~1e-8 relative but M and C by 2e-8 to 7e-8.
TERM_BOUND = 1e-9
TERMS = ("M", "C", "G")
TERM_NAMES = {
    "M": "the mass matrix M (inertia: x_ddot terms)",
    "C": "the velocity-product term C (Coriolis/centrifugal, E_dot, U-joint spin rates)",
    "G": "the gravity term G",
}
COLUMNS = "z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,ddz,ddphi_x,ddphi_y,ddphi_z".split(",")
ROWS_PER_STATE = 7  # full, G, C + G, M e_0..M e_3


@pytest.fixture(scope="module")
def states(robot):
    return sample_states(robot, N_STATES, SEED)


def rust_forces(twin, states, variant: str, tmp: Path) -> dict[str, np.ndarray]:
    """tau and its terms from `upsps-twin inverse-dynamics --variant <variant>`."""
    x, xd, xdd, _ = states
    zero = np.zeros(4)
    rows = []
    for k in range(len(x)):
        rows.append([x[k], xd[k], xdd[k]])
        rows.append([x[k], zero, zero])
        rows.append([x[k], xd[k], zero])
        rows.extend([x[k], zero, e] for e in np.eye(4))
    path_in, path_out = tmp / f"states_{variant}.csv", tmp / f"tau_{variant}.csv"
    with open(path_in, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([repr(float(v)) for v in np.concatenate(r)])  # repr: exact round trip
    twin("inverse-dynamics", "--input", path_in, "--output", path_out, "--variant", variant)
    tau = np.loadtxt(path_out, delimiter=",", skiprows=1).reshape(len(x), ROWS_PER_STATE, 4)
    g = tau[:, 1]
    return {
        "tau": tau[:, 0],
        "G": g,
        "C": tau[:, 2] - g,
        "M": np.transpose(tau[:, 3:] - g[:, None, :], (0, 2, 1)),  # [state, tau_i, x_j]
    }


@pytest.fixture(scope="module")
def mujoco_forces(mjcf_path, states) -> dict[str, np.ndarray]:
    chain = ClosedChain(mjcf_path)
    x, xd, xdd, _ = states
    out = {"tau": [], "M": [], "C": [], "G": [], "sum": []}
    for k in range(len(x)):
        out["tau"].append(chain.inverse_dynamics(x[k], xd[k], xdd[k]))
        t = chain.terms(x[k], xd[k])
        out["M"].append(t.tau_m)
        out["C"].append(t.tau_c)
        out["G"].append(t.tau_g)
        out["sum"].append(t.tau_m @ xdd[k] + t.tau_c + t.tau_g)
    return {k: np.array(v) for k, v in out.items()}


def rel_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def compare(rust: dict, mj: dict) -> dict[str, float]:
    return {key: rel_error(rust[key], mj[key]) for key in ("tau", *TERMS)}


def diagnose(errors: dict[str, float], bound: float) -> str:
    """One line naming the terms beyond the bound (or saying that none is)."""
    bad = [t for t in TERMS if not errors[t] < bound]
    parts = ", ".join(f"{t} {errors[t]:.2e} ({'WRONG' if t in bad else 'ok'})" for t in TERMS)
    if not bad:
        return f"every term within {bound:.0e}: {parts}"
    return f"by term (bound {bound:.0e}): {parts} -> wrong: " + "; ".join(TERM_NAMES[t] for t in bad)


@pytest.fixture(scope="module")
def rust_exact(twin, states, tmp_path_factory):
    return rust_forces(twin, states, "exact", tmp_path_factory.mktemp("id_exact"))


@pytest.fixture(scope="module")
def rust_paper(twin, states, tmp_path_factory):
    return rust_forces(twin, states, "paper", tmp_path_factory.mktemp("id_paper"))


def test_states_are_in_the_workspace(robot, states):
    x, _, _, cond = states
    ws = Workspace()
    q = np.array([robot.limb_lengths(s) for s in x])
    margin = np.min(np.minimum(q - robot.strokes[:, 0], robot.strokes[:, 1] - q))
    assert len(x) >= 100
    assert margin >= ws.stroke_margin, f"a state is {margin:.3e} m from a stroke end"
    assert np.max(cond) <= ws.max_cond
    REPORT.figure("inverse_dynamics_states", len(x), None, "", f"seeded random states (seed {SEED})")
    REPORT.figure("inverse_dynamics_states_max_cond", np.max(cond), ws.max_cond, "", "cond(dq/dx) over the states")


def test_mujoco_method_is_self_consistent(mujoco_forces):
    # tau from the SVD null space and from the M, C, G terms (through N_x) are two routes.
    err = rel_error(mujoco_forces["sum"], mujoco_forces["tau"])
    REPORT.figure("mujoco_method_consistency", err, 1e-10, "", "SVD null space vs N_x terms, within MuJoCo")
    assert err < 1e-10


def test_exact_inverse_dynamics_matches_mujoco(rust_exact, mujoco_forces):
    errors = compare(rust_exact, mujoco_forces)
    ok = REPORT.figure(
        "inverse_dynamics_exact_max_rel_error",
        errors["tau"],
        BOUND,
        "",
        "max|tau_rust - tau_mujoco| / max|tau_mujoco|, exact variant",
    )
    for t in TERMS:
        ok &= REPORT.figure(
            f"inverse_dynamics_exact_{t}_max_rel_error", errors[t], TERM_BOUND, "", f"{t} term alone"
        )
    _term_table("inverse dynamics vs MuJoCo, exact variant", errors)
    assert ok, (
        f"exact inverse dynamics differs from MuJoCo: max rel error {errors['tau']:.3e} "
        f"(bound {BOUND:.0e}); {diagnose(errors, TERM_BOUND)}"
    )


def test_paper_variant_figure(rust_paper, mujoco_forces):
    # Information: how far the paper's simplifications (omega = phi_dot, no leg spin) are.
    errors = compare(rust_paper, mujoco_forces)
    REPORT.figure(
        "inverse_dynamics_paper_max_rel_error", errors["tau"], None, "", "as above, paper variant (information)"
    )
    for t in TERMS:
        REPORT.figure(f"inverse_dynamics_paper_{t}_max_rel_error", errors[t], None, "", f"{t} term, paper variant")
    _term_table("inverse dynamics vs MuJoCo, paper variant (information)", errors)
    assert all(np.isfinite(v) for v in errors.values())


def test_diagnosis_names_the_wrong_terms(rust_paper, mujoco_forces):
    # The paper variant is a known error: omega = phi_dot and no spin change M and C; gravity
    # forces depend on the pose only, so G in force form is the same. The diagnosis must say so.
    errors = compare(rust_paper, mujoco_forces)
    message = diagnose(errors, TERM_BOUND)
    assert errors["M"] > BOUND and errors["C"] > BOUND, message
    assert errors["G"] < TERM_BOUND, message
    assert "the mass matrix M" in message and "velocity-product term C" in message
    assert "gravity" not in message.split("->")[1]


def _term_table(name: str, errors: dict[str, float]) -> None:
    REPORT.table(
        name,
        ["tau", "M", "C", "G", "tau bound", "term bound"],
        [[errors["tau"], errors["M"], errors["C"], errors["G"], BOUND, TERM_BOUND]],
    )
