"""Pinocchio reads the generated files as MuJoCo and yourdfpy do.

- MJCF (`pinocchio.buildModelFromMJCF`): MuJoCo's joints (each U joint as one 2-dof joint),
  the robot's total mass, MuJoCo's keyframe `assembled`; at the keyframe, at qpos0 and at
  seeded random configurations every body and site is where MuJoCo puts it, and the open tree's
  mass matrix and inverse dynamics (RNEA) are MuJoCo's (`mj_fullM`, `mj_inverse` with the loop
  closures off); the loops close at the keyframe.
- URDF (`pinocchio.buildModelFromUrdf`): the URDF's 13 movable joints by name, the robot's total
  mass; every link where yourdfpy puts it at zero and at random configurations; the loops close
  at the zero configuration, where every link of the robot is where the MJCF's keyframe puts it.

Pinocchio is not optional: without it this module fails to import and the run fails.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
import yourdfpy

try:
    import pinocchio as pin
except ImportError as e:  # a missing Pinocchio must fail the run, not skip the checks
    raise ImportError(
        f"the Pinocchio check needs the `pin` package ({e}); install validation/requirements.txt "
        "(bash scripts/test-all.sh does) and run pytest with that environment's python"
    ) from e

from paths import MJCF, URDF
from report import REPORT

# The robot's links: bodies of the MJCF, links of the URDF.
LINKS = [
    "base",
    "central_cylinder",
    "central_piston",
    "platform",
    *[f"leg{i}_{part}" for i in (1, 2, 3) for part in ("cylinder", "piston")],
]
SITES = [f"leg{i}_{s}" for i in (1, 2, 3) for s in ("tip", "anchor")]
URDF_JOINTS = ["central_prismatic", "central_s_z", "central_s_y", "central_s_x"] + [
    f"leg{i}_{j}" for i in (1, 2, 3) for j in ("u_alpha", "u_beta", "prismatic")
]
SEED = 7
BOUND_FK = 1e-12  # m (and rotation-matrix entries): rounding only
BOUND_DYNAMICS = 1e-12  # relative, on M and on the RNEA forces: rounding only


def robot_mass(p: dict) -> float:
    c, legs = p["central"], len(p["legs"])
    return (
        c["cylinder_mass"]
        + c["piston_mass"]
        + p["platform"]["mass"]
        + legs * (p["leg_cylinder"]["mass"] + p["leg_piston"]["mass"])
    )


def model_mass(model) -> float:
    return float(sum(i.mass for i in model.inertias))


# --- MJCF -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    return m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def pin_mjcf():
    model = pin.buildModelFromMJCF(str(MJCF))
    return model, model.createData()


def to_pinocchio(m, qpos: np.ndarray) -> np.ndarray:
    """MuJoCo's qpos in Pinocchio's order: the same joints, quaternions x y z w (not w x y z)."""
    q = np.array(qpos, dtype=float)
    for j in range(m.njnt):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            a = m.jnt_qposadr[j]
            q[a : a + 4] = [qpos[a + 1], qpos[a + 2], qpos[a + 3], qpos[a]]
        elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            raise AssertionError("the robot has no free joint")
    return q


def random_qpos(m, rng) -> np.ndarray:
    """A configuration of the open tree near qpos0 (slides +-5 cm, hinges +-0.4 rad, any
    platform orientation within 0.5 rad)."""
    q = m.qpos0.copy()
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        t = m.jnt_type[j]
        if t == mujoco.mjtJoint.mjJNT_SLIDE:
            q[a] += rng.uniform(-0.05, 0.05)
        elif t == mujoco.mjtJoint.mjJNT_HINGE:
            q[a] += rng.uniform(-0.4, 0.4)
        elif t == mujoco.mjtJoint.mjJNT_BALL:
            axis = rng.normal(size=3)
            half = 0.5 * rng.uniform(0, 0.5)
            q[a : a + 4] = [np.cos(half), *(np.sin(half) * axis / np.linalg.norm(axis))]
    return q


def mjcf_fk_error(mj, pin_mjcf, qpos) -> float:
    """max |placement_pinocchio - placement_mujoco| over every body and site at qpos."""
    (m, d), (model, data) = mj, pin_mjcf
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    pin.framesForwardKinematics(model, data, to_pinocchio(m, qpos))
    worst = 0.0
    for name in LINKS:
        f = data.oMf[model.getFrameId(name, pin.BODY)]
        b = m.body(name).id
        worst = max(worst, np.max(np.abs(f.translation - d.xpos[b])), np.max(np.abs(f.rotation - d.xmat[b].reshape(3, 3))))
    for name in SITES:
        f = data.oMf[model.getFrameId(name, pin.OP_FRAME)]
        s = m.site(name).id
        worst = max(worst, np.max(np.abs(f.translation - d.site_xpos[s])), np.max(np.abs(f.rotation - d.site_xmat[s].reshape(3, 3))))
    return float(worst)


def test_mjcf_loads_in_pinocchio_with_mujoco_s_joints_and_mass(mj, pin_mjcf, robot):
    (m, _), (model, _) = mj, pin_mjcf
    assert (model.nq, model.nv) == (m.nq, m.nv) == (14, 13)
    names = list(model.names)
    # Pinocchio merges each U joint's two hinges into one 2-dof joint; the others keep their names.
    for name in ["central_slide", "platform_ball", "leg1_slide", "leg2_slide", "leg3_slide"]:
        assert name in names, f"{name} missing from {names}"
    assert model.joints[model.getJointId("platform_ball")].nq == 4
    nv = sorted(model.joints[j].nv for j in range(1, model.njoints))
    assert nv == [1, 1, 1, 1, 2, 2, 2, 3], f"joint dofs {nv}: four slides, three U joints, one ball"
    mass = model_mass(model)
    expected = robot_mass(robot.params)
    REPORT.figure("pinocchio_mjcf_mass_rel_error", abs(mass - expected) / expected, 1e-12, "", "total mass vs robot.toml")
    assert abs(mass - expected) < 1e-12 * expected, f"Pinocchio's MJCF mass {mass} != robot.toml's {expected}"
    assert abs(float(np.sum(m.body_mass)) - expected) < 1e-12 * expected
    # MuJoCo's keyframe is Pinocchio's reference configuration (quaternion order converted).
    key = m.key("assembled").id
    np.testing.assert_array_equal(model.referenceConfigurations["assembled"], to_pinocchio(m, m.key_qpos[key]))


def test_pinocchio_puts_every_mjcf_body_where_mujoco_does(mj, pin_mjcf):
    m, _ = mj
    rng = np.random.default_rng(SEED)
    configs = {"assembled": m.key_qpos[m.key("assembled").id], "qpos0": m.qpos0}
    configs.update({f"random{k}": random_qpos(m, rng) for k in range(20)})
    errors = {name: mjcf_fk_error(mj, pin_mjcf, q) for name, q in configs.items()}
    worst = max(errors.values())
    REPORT.figure("pinocchio_mjcf_fk_max_abs_error", worst, BOUND_FK, "m", "bodies and sites vs MuJoCo, 22 configurations")
    assert worst < BOUND_FK, f"Pinocchio's and MuJoCo's kinematics of the MJCF differ: {errors}"


def test_mjcf_loops_close_in_pinocchio_at_the_keyframe(mj, pin_mjcf):
    (m, _), (model, data) = mj, pin_mjcf
    pin.framesForwardKinematics(model, data, model.referenceConfigurations["assembled"])
    for i in (1, 2, 3):
        tip = data.oMf[model.getFrameId(f"leg{i}_tip", pin.OP_FRAME)].translation
        anchor = data.oMf[model.getFrameId(f"leg{i}_anchor", pin.OP_FRAME)].translation
        gap = float(np.linalg.norm(tip - anchor))
        assert gap < BOUND_FK, f"leg {i}: the loop is open by {gap:.3e} m at the keyframe in Pinocchio"


def test_pinocchio_open_tree_dynamics_of_the_mjcf_are_mujoco_s(mj, pin_mjcf):
    (m0, _), (model, data) = mj, pin_mjcf
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EQUALITY  # the open tree: no loop closures
    d = mujoco.MjData(m)
    np.testing.assert_array_equal(model.gravity.linear, m.opt.gravity)
    rng = np.random.default_rng(SEED + 1)
    worst_m = worst_tau = 0.0
    for _ in range(20):
        qpos = random_qpos(m, rng)
        v, a = rng.normal(size=m.nv), rng.normal(size=m.nv)
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos, v, a
        mujoco.mj_inverse(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        q = to_pinocchio(m, qpos)
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        tau = pin.rnea(model, data, q, v, a)
        worst_m = max(worst_m, float(np.max(np.abs(mass - full)) / np.max(np.abs(full))))
        worst_tau = max(worst_tau, float(np.max(np.abs(tau - d.qfrc_inverse)) / np.max(np.abs(d.qfrc_inverse))))
    REPORT.figure("pinocchio_mjcf_mass_matrix_max_rel_error", worst_m, BOUND_DYNAMICS, "", "CRBA vs mj_fullM, open tree")
    REPORT.figure("pinocchio_mjcf_rnea_max_rel_error", worst_tau, BOUND_DYNAMICS, "", "RNEA vs mj_inverse, open tree")
    assert worst_m < BOUND_DYNAMICS, f"mass matrices differ by {worst_m:.3e} (relative)"
    assert worst_tau < BOUND_DYNAMICS, f"inverse dynamics differ by {worst_tau:.3e} (relative)"


# --- URDF -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pin_urdf():
    model = pin.buildModelFromUrdf(str(URDF))
    return model, model.createData()


@pytest.fixture(scope="module")
def yourdf():
    return yourdfpy.URDF.load(str(URDF), build_scene_graph=True, load_meshes=False)


def urdf_q(model, names: list[str], values: np.ndarray) -> np.ndarray:
    q = pin.neutral(model)
    for name, v in zip(names, values):
        q[model.joints[model.getJointId(name)].idx_q] = v
    return q


def test_urdf_loads_in_pinocchio_with_its_joints_and_mass(pin_urdf, yourdf, robot):
    model, _ = pin_urdf
    assert list(model.names)[1:] == URDF_JOINTS
    assert (model.nq, model.nv) == (13, 13)
    assert all(model.joints[j].nq == 1 for j in range(1, model.njoints))
    assert set(yourdf.actuated_joint_names) == set(URDF_JOINTS)
    mass = model_mass(model)
    expected = robot_mass(robot.params)
    REPORT.figure("pinocchio_urdf_mass_rel_error", abs(mass - expected) / expected, 1e-12, "", "total mass vs robot.toml")
    assert abs(mass - expected) < 1e-12 * expected, f"Pinocchio's URDF mass {mass} != robot.toml's {expected}"


def test_pinocchio_puts_every_urdf_link_where_yourdfpy_does(pin_urdf, yourdf):
    model, data = pin_urdf
    u = yourdf
    names = list(u.actuated_joint_names)
    rng = np.random.default_rng(SEED + 2)
    configs = [np.zeros(len(names))] + [rng.uniform(-0.3, 0.3, len(names)) for _ in range(20)]
    links = [link.name for link in u.robot.links]
    worst = 0.0
    for cfg in configs:
        u.update_cfg(cfg)
        pin.framesForwardKinematics(model, data, urdf_q(model, names, cfg))
        for link in links:
            t = u.get_transform(frame_to=link, frame_from=u.base_link)
            f = data.oMf[model.getFrameId(link, pin.BODY)]
            worst = max(worst, np.max(np.abs(f.translation - t[:3, 3])), np.max(np.abs(f.rotation - t[:3, :3])))
    REPORT.figure("pinocchio_urdf_fk_max_abs_error", worst, BOUND_FK, "m", f"{len(links)} links vs yourdfpy, 21 configurations")
    assert worst < BOUND_FK, f"Pinocchio's and yourdfpy's kinematics of the URDF differ by {worst:.3e}"


def test_urdf_zero_configuration_is_the_mjcf_keyframe_in_pinocchio(pin_urdf, mj):
    model, data = pin_urdf
    m, d = mj
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    # The loops (<loop_joint>, which Pinocchio ignores) close at the zero configuration.
    for lj in ET.parse(URDF).getroot().findall("loop_joint"):
        points = []
        for tag in ("link1", "link2"):
            e = lj.find(tag)
            xyz = np.array([float(v) for v in e.get("xyz", "0 0 0").split()])
            points.append(data.oMf[model.getFrameId(e.get("link"), pin.BODY)].act(xyz))
        gap = float(np.linalg.norm(points[0] - points[1]))
        assert gap < BOUND_FK, f"{lj.get('name')}: open by {gap:.3e} m in Pinocchio at the zero configuration"
    # The two files describe the same robot: the same link frames at the assembled pose.
    mujoco.mj_resetDataKeyframe(m, d, m.key("assembled").id)
    mujoco.mj_kinematics(m, d)
    worst = 0.0
    for name in LINKS:
        f = data.oMf[model.getFrameId(name, pin.BODY)]
        b = m.body(name).id
        worst = max(worst, np.max(np.abs(f.translation - d.xpos[b])), np.max(np.abs(f.rotation - d.xmat[b].reshape(3, 3))))
    REPORT.figure("urdf_mjcf_assembled_links_max_abs_error", worst, BOUND_FK, "m", "URDF (Pinocchio) vs MJCF (MuJoCo) link frames")
    assert worst < BOUND_FK, f"the URDF's zero configuration and the MJCF's keyframe differ by {worst:.3e}"
