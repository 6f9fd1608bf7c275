"""Model files: MuJoCo loads the generated MJCF, its masses and inertias are robot.toml's (the
static base carries a zero inertial), and the connect residuals vanish at the assembled pose.
(Pinocchio's reading of the same file is in test_pinocchio.py.)"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mjchain import ACTUATORS, ClosedChain
from report import REPORT
from robot import euler_zyx, in_workspace

LINKS = [
    "base",
    "central_cylinder",
    "central_piston",
    "platform",
    *[f"leg{i}_{part}" for i in (1, 2, 3) for part in ("cylinder", "piston")],
]
RESIDUAL_BOUND = 1e-12  # m: rounding of the printed numbers and of MuJoCo's kinematics


@pytest.fixture(scope="module")
def model(mjcf_path):
    return mujoco.MjModel.from_xml_path(str(mjcf_path))


def body_inertia_world(m, b) -> np.ndarray:
    """The body's inertia about its centre of mass, in the body frame (undoing MuJoCo's
    principal-axis rotation body_iquat)."""
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, m.body_iquat[b])
    r = r.reshape(3, 3)
    return r @ np.diag(m.body_inertia[b]) @ r.T


def expected_inertials(p: dict) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """(mass, centre of mass in the body frame, inertia about it) of every body, from robot.toml.
    Body frames: cylinders at their base point, pistons at their tip, platform at A0."""
    c, lc, lp = p["central"], p["leg_cylinder"], p["leg_piston"]

    def axi(t, a):
        return np.diag([t, t, a])

    rc, lcc = c["cylinder_radius"], c["cylinder_length"]
    out = {
        "central_cylinder": (
            c["cylinder_mass"],
            np.array([0, 0, 0.5 * lcc]),
            axi(c["cylinder_mass"] * (3 * rc**2 + lcc**2) / 12, 0.5 * c["cylinder_mass"] * rc**2),
        ),
        "central_piston": (
            c["piston_mass"],
            np.array([0, 0, -c["piston_com_offset"]]),
            axi(c["piston_inertia_transverse"], c["piston_inertia_axial"]),
        ),
        "platform": (p["platform"]["mass"], np.array(p["platform"]["com"]), np.array(p["platform"]["inertia"])),
    }
    for i in (1, 2, 3):
        out[f"leg{i}_cylinder"] = (
            lc["mass"],
            np.array([0, 0, lc["com_offset"]]),
            axi(lc["inertia_transverse"], lc["inertia_axial"]),
        )
        out[f"leg{i}_piston"] = (
            lp["mass"],
            np.array([0, 0, -lp["com_offset"]]),
            axi(lp["inertia_transverse"], lp["inertia_axial"]),
        )
    return out


def test_mjcf_loads_with_the_stable_names(model):
    m = model
    for name in LINKS:
        assert m.body(name).id >= 0
    assert [m.actuator(k).name for k in range(m.nu)] == ACTUATORS
    assert m.neq == 3 and all(t == mujoco.mjtEq.mjEQ_CONNECT for t in m.eq_type)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT, "contact must be disabled"
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # Each actuator drives its slide with gear 1 and no force limit.
    for k, joint in enumerate(["central_slide", "leg1_slide", "leg2_slide", "leg3_slide"]):
        assert m.actuator_trnid[k, 0] == m.joint(joint).id
        assert m.actuator_gear[k, 0] == 1.0
        assert not m.actuator_ctrllimited[k] and not m.actuator_forcelimited[k]
    assert (m.nq, m.nv) == (14, 13)


def test_masses_and_inertias_equal_robot_toml(model, robot):
    m = model
    worst_mass = worst_com = worst_inertia = 0.0
    for name, (mass, com, inertia) in expected_inertials(robot.params).items():
        b = m.body(name).id
        worst_mass = max(worst_mass, abs(m.body_mass[b] - mass) / mass)
        worst_com = max(worst_com, float(np.max(np.abs(m.body_ipos[b] - com))))
        got = body_inertia_world(m, b)
        worst_inertia = max(worst_inertia, float(np.max(np.abs(got - inertia)) / np.max(np.abs(inertia))))
    assert m.body_mass[m.body("base").id] == 0.0
    REPORT.figure("mjcf_mass_max_rel_error", worst_mass, 1e-12, "", "MJCF body masses vs robot.toml")
    REPORT.figure("mjcf_com_max_abs_error", worst_com, 1e-12, "m", "MJCF centres of mass vs robot.toml")
    REPORT.figure("mjcf_inertia_max_rel_error", worst_inertia, 1e-12, "", "MJCF inertias vs robot.toml")
    assert worst_mass < 1e-12, f"body masses differ from robot.toml by {worst_mass:.3e} (relative)"
    assert worst_com < 1e-12, f"centres of mass differ from robot.toml by {worst_com:.3e} m"
    assert worst_inertia < 1e-12, f"inertias differ from robot.toml by {worst_inertia:.3e} (relative)"


def test_connect_residuals_vanish_at_the_assembled_pose(model, robot):
    m = model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("assembled").id)
    mujoco.mj_forward(m, d)
    eq_rows = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq_rows.sum() == 9, "three connect constraints, three rows each"
    residual = float(np.max(np.abs(d.efc_pos[: d.nefc][eq_rows])))
    REPORT.figure(
        "mjcf_connect_residual_assembled", residual, RESIDUAL_BOUND, "m", "keyframe `assembled`, after mj_forward"
    )
    assert residual < RESIDUAL_BOUND, f"connect residual {residual:.3e} m at the keyframe `assembled`"
    # The keyframe is the paper trajectory's start x = [0.313, 0, 0, -10 deg], inside the workspace.
    p = m.body("platform").id
    x = np.concatenate([[d.xpos[p][2]], euler_zyx(d.xmat[p].reshape(3, 3))])
    np.testing.assert_allclose(x, [0.313, 0, 0, np.radians(-10)], atol=1e-15)
    assert in_workspace(robot, x)[0], f"the assembled pose {x} is outside this robot's workspace (strokes, cond)"
    # Slides measure the limb lengths themselves.
    for i in (1, 2, 3):
        q = d.qpos[m.jnt_qposadr[m.joint(f"leg{i}_slide").id]]
        assert abs(q - robot.limb_lengths(x)[i]) < 1e-15


def test_newton_assembly_closes_the_loops_elsewhere(mjcf_path, robot):
    # A pose away from the keyframe: after assembly the loops close to rounding, and the leg
    # lengths agree with robot.toml's inverse kinematics computed in numpy.
    chain = ClosedChain(mjcf_path)
    x = np.array([0.33, np.radians(8), np.radians(-6), np.radians(12)])
    chain.assemble(x)
    mujoco.mj_forward(chain.m, chain.d)
    residual = chain.max_closure_error()
    lengths = chain.d.qpos[chain.q_dep][2::3]
    err = float(np.max(np.abs(lengths - robot.limb_lengths(x)[1:])))
    REPORT.figure("mjcf_connect_residual_newton", residual, RESIDUAL_BOUND, "m", "after Newton assembly at a pose")
    assert residual < RESIDUAL_BOUND
    assert err < 1e-13, f"leg lengths differ from the inverse kinematics by {err:.3e} m"
