"""The generated MJCF as a closed chain: MuJoCo's own answer to "which forces move the platform
this way", computed without any of the Rust model's formulas (docs/validation.md).

Independent coordinates are the platform's: the central slide (q0 = z) and the ball joint at A0
(quaternion w, x, y, z; its qvel/qacc are the angular velocity/acceleration in the platform's
LOCAL frame). The nine leg coordinates (two U-joint hinges and a slide per leg) are dependent:
the three `connect` constraints (piston tip = platform point A_i) fix them.

For a state (x, x_dot, x_ddot) of the model (ZYX Euler angles, omega = E(phi) phi_dot in the
world frame):
1. platform coordinates from x; leg coordinates by Newton on the connect residual;
2. constraint Jacobian J_c (9 x nv) from `mj_jacSite` differences tip - anchor;
3. v = N_x x_dot with N_x = d v / d x_dot (dependent part from J_c v = 0);
4. qacc from x_ddot: J_c qacc = -J_c_dot v, J_c_dot v from `mj_jacDot`;
5. tree forces f = M qacc + bias from `mj_inverse` with equality constraints disabled;
6. tau from (N^T B) tau = N^T f, N a null-space basis of J_c, B the actuator map: the constraint
   forces J_c^T lambda drop out because N^T J_c^T = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from robot import euler_rate_map, euler_rate_map_dot, euler_zyx, rotation

ACTUATORS = ["central_motor", "leg1_motor", "leg2_motor", "leg3_motor"]
NEWTON_TOL = 1e-14  # m, max |connect residual|
NEWTON_MAX_ITER = 50


class AssemblyError(RuntimeError):
    pass


@dataclass
class Terms:
    """Actuator-force images of the dynamics terms at one state (compared term by term):
    tau = tau_m @ x_ddot + tau_c + tau_g, with tau_m = (N_x^T B)^-1 N_x^T M N_x etc."""

    tau_m: np.ndarray  # 4 x 4
    tau_c: np.ndarray  # 4
    tau_g: np.ndarray  # 4


class ClosedChain:
    def __init__(self, xml_path: Path):
        self.m = mujoco.MjModel.from_xml_path(str(xml_path))
        self.d = mujoco.MjData(self.m)
        m = self.m
        central, ball = m.joint("central_slide"), m.joint("platform_ball")
        if m.jnt_type[ball.id] != mujoco.mjtJoint.mjJNT_BALL:
            raise ValueError("platform_ball is not a ball joint")
        self.q_central = int(m.jnt_qposadr[central.id])
        self.q_ball = int(m.jnt_qposadr[ball.id])
        self.v_ind = np.array([m.jnt_dofadr[central.id]] + [m.jnt_dofadr[ball.id] + k for k in range(3)])
        leg_joints = [m.joint(f"leg{i}_{j}") for i in (1, 2, 3) for j in ("u1", "u2", "slide")]
        self.q_dep = np.array([m.jnt_qposadr[j.id] for j in leg_joints])
        self.v_dep = np.array([m.jnt_dofadr[j.id] for j in leg_joints])
        if sorted(np.concatenate([self.v_ind, self.v_dep])) != list(range(m.nv)):
            raise ValueError(f"unexpected degrees of freedom: nv = {m.nv}")
        self.tips = [m.site(f"leg{i}_tip").id for i in (1, 2, 3)]
        self.anchors = [m.site(f"leg{i}_anchor").id for i in (1, 2, 3)]
        self.platform = m.body("platform").id
        self.actuators = [m.actuator(n).id for n in ACTUATORS]
        self.key = m.key("assembled").id
        self._jp = np.zeros((3, m.nv))
        self._jp2 = np.zeros((3, m.nv))

    # --- positions -------------------------------------------------------------------------
    def set_platform(self, x: np.ndarray) -> None:
        d = self.d
        d.qpos[self.q_central] = x[0]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rotation(x[1:4]).flatten())
        d.qpos[self.q_ball : self.q_ball + 4] = quat

    def _positions(self) -> None:
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)

    def residual(self) -> np.ndarray:
        """Connect residuals tip - anchor of the three legs (9), after _positions()."""
        x = self.d.site_xpos
        return np.concatenate([x[t] - x[a] for t, a in zip(self.tips, self.anchors)])

    def constraint_jacobian(self) -> np.ndarray:
        """J_c (9 x nv): d(tip - anchor)/d v, from mj_jacSite differences."""
        rows = []
        for t, a in zip(self.tips, self.anchors):
            mujoco.mj_jacSite(self.m, self.d, self._jp, None, t)
            mujoco.mj_jacSite(self.m, self.d, self._jp2, None, a)
            rows.append(self._jp - self._jp2)
        return np.vstack(rows)

    def assemble(self, x: np.ndarray) -> int:
        """Platform coordinates from x, leg coordinates by Newton from the assembled keyframe.
        Returns the iterations used; raises AssemblyError when it does not converge."""
        self.d.qpos[:] = self.m.key_qpos[self.key]
        self.set_platform(x)
        for it in range(NEWTON_MAX_ITER):
            self._positions()
            r = self.residual()
            if np.max(np.abs(r)) < NEWTON_TOL:
                return it
            jc = self.constraint_jacobian()
            # Hinge and slide coordinates: qpos and qvel share their indices' meaning.
            self.d.qpos[self.q_dep] -= np.linalg.solve(jc[:, self.v_dep], r)
        self._positions()
        raise AssemblyError(
            f"no assembly at x = {x.tolist()}: connect residual {np.max(np.abs(self.residual())):.3e} m "
            f"after {NEWTON_MAX_ITER} Newton iterations"
        )

    # --- velocities and accelerations --------------------------------------------------------
    def independent_map(self, x: np.ndarray) -> np.ndarray:
        """T (4 x 4): [z_dot, omega_local] = T x_dot, omega_local = R^T E(phi) phi_dot."""
        t = np.zeros((4, 4))
        t[0, 0] = 1.0
        t[1:, 1:] = rotation(x[1:4]).T @ euler_rate_map(x[1:4])
        return t

    def velocity_map(self, x: np.ndarray, jc: np.ndarray) -> np.ndarray:
        """N_x = d v / d x_dot (nv x 4), a null-space basis of J_c."""
        n = np.zeros((self.m.nv, 4))
        t = self.independent_map(x)
        n[self.v_ind] = t
        n[self.v_dep] = -np.linalg.solve(jc[:, self.v_dep], jc[:, self.v_ind] @ t)
        return n

    def jc_dot_v(self) -> np.ndarray:
        """J_c_dot v (9) from mj_jacDot, after qvel is set and velocities are computed."""
        out = []
        v = self.d.qvel
        for t, a in zip(self.tips, self.anchors):
            mujoco.mj_jacDot(self.m, self.d, self._jp, None, self.d.site_xpos[t], self.m.site_bodyid[t])
            mujoco.mj_jacDot(self.m, self.d, self._jp2, None, self.d.site_xpos[a], self.m.site_bodyid[a])
            out.append((self._jp - self._jp2) @ v)
        return np.concatenate(out)

    def set_state(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Assembles at x and sets qvel = N_x x_dot; returns (J_c, N_x)."""
        self.assemble(x)
        jc = self.constraint_jacobian()
        nx = self.velocity_map(x, jc)
        self.d.qvel[:] = nx @ xd
        mujoco.mj_comVel(self.m, self.d)
        return jc, nx

    def accelerations(self, x, xd, xdd, jc) -> np.ndarray:
        """qacc for x_ddot at the state set by set_state: independent part from
        omega_dot_local = R^T (E phi_ddot + E_dot phi_dot), dependent part from
        J_c qacc + J_c_dot v = 0."""
        r = rotation(x[1:4])
        a_ind = np.concatenate(
            [[xdd[0]], r.T @ (euler_rate_map(x[1:4]) @ xdd[1:] + euler_rate_map_dot(x[1:4], xd[1:]) @ xd[1:])]
        )
        qacc = np.zeros(self.m.nv)
        qacc[self.v_ind] = a_ind
        qacc[self.v_dep] = -np.linalg.solve(jc[:, self.v_dep], jc[:, self.v_ind] @ a_ind + self.jc_dot_v())
        return qacc

    # --- forces -----------------------------------------------------------------------------
    def tree_forces(self, qacc: np.ndarray) -> np.ndarray:
        """f = M qacc + bias - passive of the open tree: mj_inverse with equality disabled."""
        m, d = self.m, self.d
        saved = m.opt.disableflags
        m.opt.disableflags = saved | mujoco.mjtDisableBit.mjDSBL_EQUALITY
        try:
            d.qacc[:] = qacc
            mujoco.mj_inverse(m, d)
            return d.qfrc_inverse.copy()
        finally:
            m.opt.disableflags = saved

    def actuator_map(self) -> np.ndarray:
        """B (nv x 4): generalised force of a unit force of each actuator."""
        b = np.zeros((self.m.nv, 4))
        d = self.d
        saved = d.ctrl.copy()
        mujoco.mj_transmission(self.m, d)
        for k, a in enumerate(self.actuators):
            d.ctrl[:] = 0
            d.ctrl[a] = 1.0
            mujoco.mj_fwdActuation(self.m, d)
            b[:, k] = d.qfrc_actuator
        d.ctrl[:] = saved
        return b

    def inverse_dynamics(self, x, xd, xdd) -> np.ndarray:
        """tau with (N^T B) tau = N^T f, N the SVD null-space basis of J_c."""
        jc, _ = self.set_state(x, xd)
        qacc = self.accelerations(x, xd, xdd, jc)
        f = self.tree_forces(qacc)
        b = self.actuator_map()
        _, s, vt = np.linalg.svd(jc)
        if s[-1] < 1e-9 * s[0]:
            raise AssemblyError(f"constraint Jacobian rank-deficient at x = {x.tolist()}")
        n = vt[jc.shape[0] :].T  # nv x 4
        return np.linalg.solve(n.T @ b, n.T @ f)

    def terms(self, x, xd) -> Terms:
        """M, C, G in actuator-force form: M_x = N_x^T M N_x, G from zero velocity and
        acceleration, C + G at zero acceleration; all mapped through (N_x^T B)^-1."""
        m, d = self.m, self.d
        zero = np.zeros(4)
        jc, nx = self.set_state(x, zero)
        b = self.actuator_map()
        a = nx.T @ b  # = J^T of the Rust model
        g = nx.T @ self.tree_forces(np.zeros(m.nv))
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        mx = nx.T @ full @ nx
        jc, nx = self.set_state(x, xd)
        cg = nx.T @ self.tree_forces(self.accelerations(x, xd, zero, jc))
        return Terms(tau_m=np.linalg.solve(a, mx), tau_c=np.linalg.solve(a, cg - g), tau_g=np.linalg.solve(a, g))

    # --- measurement and replay ---------------------------------------------------------------
    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """x, x_dot of the platform body: z, ZYX Euler angles and their rates."""
        d = self.d
        r = d.xmat[self.platform].reshape(3, 3)
        phi = euler_zyx(r)
        x = np.concatenate([[d.xpos[self.platform][2]], phi])
        omega_world = r @ d.qvel[self.v_ind[1:]]
        phid = np.linalg.solve(euler_rate_map(phi), omega_world)
        zd = d.qvel[self.v_ind[0]]
        return x, np.concatenate([[zd], phid])

    def max_closure_error(self) -> float:
        x = self.d.site_xpos
        return max(float(np.linalg.norm(x[t] - x[a])) for t, a in zip(self.tips, self.anchors))


def replay(chain: ClosedChain, x0: np.ndarray, xd0: np.ndarray, tau: np.ndarray, period: float):
    """Integrates MuJoCo (the model's integrator and timestep: RK4, 1 ms) from (x0, xd0) with the
    actuator forces tau[k] held over period k (zero-order hold). Returns x, x_dot (n+1 x 4, the
    initial state first) measured from the platform body, and the largest connect error (m)."""
    m, d = chain.m, chain.d
    nsub = round(period / m.opt.timestep)
    if nsub < 1 or abs(nsub * m.opt.timestep - period) > 1e-12:
        raise ValueError(f"control period {period} is not a multiple of the MJCF timestep {m.opt.timestep}")
    mujoco.mj_resetData(m, d)
    chain.set_state(x0, xd0)
    mujoco.mj_forward(m, d)
    xs, xds = [x0.copy()], [xd0.copy()]
    closure = 0.0
    for k in range(len(tau)):
        d.ctrl[chain.actuators] = tau[k]
        for _ in range(nsub):
            mujoco.mj_step(m, d)
        x, xd = chain.measure()
        xs.append(x)
        xds.append(xd)
        closure = max(closure, chain.max_closure_error())
    return np.array(xs), np.array(xds), closure
