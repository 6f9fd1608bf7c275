"""The robot as robot.toml describes it, computed here in numpy independently of the Rust code.

Frames and conventions (docs/model.md, Frames and coordinates, Variants): x = [z, phi_x, phi_y,
phi_z], R = Rz Ry Rx (ZYX Euler angles), omega = E(phi) phi_dot in the world frame with
E = [Rz Ry e_x, Rz e_y, e_z].
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Robot:
    params: dict
    b: np.ndarray  # base points B_i (3 x 3, rows)
    a: np.ndarray  # platform points A_i in the platform frame (3 x 3, rows)
    strokes: np.ndarray  # 4 x 2: [min, max] of q0..q3

    @staticmethod
    def load(path: Path) -> "Robot":
        with open(path, "rb") as f:
            p = tomllib.load(f)
        legs = p["legs"]
        return Robot(
            params=p,
            b=np.array([leg["base"] for leg in legs], dtype=float),
            a=np.array([leg["platform"] for leg in legs], dtype=float),
            strokes=np.array([p["central"]["stroke"]] + [leg["stroke"] for leg in legs], dtype=float),
        )

    def limb_lengths(self, x: np.ndarray) -> np.ndarray:
        """q = [z, |l_1|, |l_2|, |l_3|] with l_i = p + R a_i - b_i (Eqs. 5-6)."""
        r = rotation(x[1:4])
        p = np.array([0.0, 0.0, x[0]])
        legs = p + self.a @ r.T - self.b
        return np.concatenate([[x[0]], np.linalg.norm(legs, axis=1)])

    def limb_jacobian(self, x: np.ndarray, h: float = 1e-7) -> np.ndarray:
        """dq/dx by central differences (only for workspace checks: condition numbers)."""
        jac = np.empty((4, 4))
        for k in range(4):
            dx = np.zeros(4)
            dx[k] = h
            jac[:, k] = (self.limb_lengths(x + dx) - self.limb_lengths(x - dx)) / (2 * h)
        return jac

    def u_joint_cosines(self, x: np.ndarray) -> np.ndarray:
        """u1 . w for each leg (1 at the U-joint singularity)."""
        r = rotation(x[1:4])
        legs = np.array([0.0, 0.0, x[0]]) + self.a @ r.T - self.b
        w = legs / np.linalg.norm(legs, axis=1, keepdims=True)
        u = np.array([leg["u_axis"] for leg in self.params["legs"]], dtype=float)
        return np.einsum("ij,ij->i", u, w)


def rotation(phi: np.ndarray) -> np.ndarray:
    """R = Rz(phi_z) Ry(phi_y) Rx(phi_x) (Eq. 1)."""
    (sx, sy, sz), (cx, cy, cz) = np.sin(phi), np.cos(phi)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def euler_zyx(r: np.ndarray) -> np.ndarray:
    """[phi_x, phi_y, phi_z] with r = Rz Ry Rx (|phi_y| < 90 deg)."""
    return np.array(
        [np.arctan2(r[2, 1], r[2, 2]), np.arcsin(np.clip(-r[2, 0], -1, 1)), np.arctan2(r[1, 0], r[0, 0])]
    )


def euler_rate_map(phi: np.ndarray) -> np.ndarray:
    """E(phi): omega_world = E phi_dot, columns Rz Ry e_x, Rz e_y, e_z."""
    _, py, pz = phi
    cy, sy, cz, sz = np.cos(py), np.sin(py), np.cos(pz), np.sin(pz)
    return np.array([[cz * cy, -sz, 0.0], [sz * cy, cz, 0.0], [-sy, 0.0, 1.0]])


def euler_rate_map_dot(phi: np.ndarray, phid: np.ndarray) -> np.ndarray:
    """dE/dt (by differentiating the columns of E entry by entry)."""
    _, py, pz = phi
    _, dy, dz = phid
    cy, sy, cz, sz = np.cos(py), np.sin(py), np.cos(pz), np.sin(pz)
    return np.array(
        [
            [-sz * cy * dz - cz * sy * dy, -cz * dz, 0.0],
            [cz * cy * dz - sz * sy * dy, -sz * dz, 0.0],
            [-cy * dy, 0.0, 0.0],
        ]
    )


@dataclass(frozen=True)
class Workspace:
    """Where random states are drawn: a box around the paper's trajectory, then filtered."""

    z: tuple[float, float] = (0.29, 0.35)
    tilt_deg: float = 12.0  # |phi_x|, |phi_y|
    yaw_deg: tuple[float, float] = (-15.0, 15.0)
    max_cond: float = 1.0e4  # cond(dq/dx); the paper's trajectory reaches 2.65e3
    stroke_margin: float = 1e-3  # m inside every stroke
    max_u_cos: float = 0.9  # |u1 . w|, far from the U-joint singularity
    rate: tuple[float, float] = (0.2, 2.0)  # |z_dot| m/s, |phi_dot| rad/s
    accel: tuple[float, float] = (2.0, 20.0)  # |z_ddot| m/s^2, |phi_ddot| rad/s^2


def sample_states(robot: Robot, n: int, seed: int, ws: Workspace = Workspace()):
    """n seeded random states (x, x_dot, x_ddot) inside the workspace, each checked: within the
    strokes, cond(dq/dx) <= ws.max_cond, U joints regular. Returns arrays (n x 4) and the
    condition numbers."""
    rng = np.random.default_rng(seed)
    xs, conds = [], []
    tilt, tries = np.radians(ws.tilt_deg), 0
    while len(xs) < n:
        tries += 1
        if tries > 100 * n:
            raise RuntimeError(f"only {len(xs)} of {n} random states fall in the workspace {ws}")
        x = np.array(
            [
                rng.uniform(*ws.z),
                rng.uniform(-tilt, tilt),
                rng.uniform(-tilt, tilt),
                rng.uniform(*np.radians(ws.yaw_deg)),
            ]
        )
        ok, cond = in_workspace(robot, x, ws)
        if ok:
            xs.append(x)
            conds.append(cond)
    scale_v = np.array([ws.rate[0]] + [ws.rate[1]] * 3)
    scale_a = np.array([ws.accel[0]] + [ws.accel[1]] * 3)
    xd = rng.uniform(-1, 1, (n, 4)) * scale_v
    xdd = rng.uniform(-1, 1, (n, 4)) * scale_a
    return np.array(xs), xd, xdd, np.array(conds)


def in_workspace(robot: Robot, x: np.ndarray, ws: Workspace = Workspace()) -> tuple[bool, float]:
    q = robot.limb_lengths(x)
    if np.any(q < robot.strokes[:, 0] + ws.stroke_margin) or np.any(q > robot.strokes[:, 1] - ws.stroke_margin):
        return False, np.inf
    if np.any(np.abs(robot.u_joint_cosines(x)) > ws.max_u_cos):
        return False, np.inf
    cond = np.linalg.cond(robot.limb_jacobian(x))
    return bool(cond <= ws.max_cond), float(cond)
