"""Measured runs whose truth is known, from MuJoCo: the generated MJCF with a changed platform
(mass, centre of mass) and viscous `damping` and dry `frictionloss` on the four slides, driven in
closed loop along an excitation path, recorded as the CSV that `upsps-twin identify` reads:
`t,q0,q1,q2,q3,tau0,tau1,tau2,tau3` (limb lengths in m, actuator forces in N, one row per 1 ms
control period, the force held over that period).

The controller is deliberately simple and independent of the Rust code: PD on the limb lengths
plus MuJoCo's closed-chain inverse dynamics along the path as feedforward (mjchain.py; without
it nothing holds the yaw, which the limb lengths barely see, and the plant crosses the yaw
singularity). The path is a multi-sine of the platform coordinates (seeded: each seed
gives other frequencies and phases), faded in from rest over the first second, turned into limb
lengths by robot.py's inverse kinematics.

    python validation/sysid_mujoco.py --seed 1 --out run.csv [--truth truth.json] [--seconds 20]
    python validation/sysid_mujoco.py --check [--bin target/release/upsps-twin]

`--check` is the proof: two runs (seeds 1 and 2), `upsps-twin identify` on the first validated on
the second, each figure against its bound (platform mass 1 %, centre of mass 1 mm, Coulomb 10 %,
viscous 5 %, validation residual 3 % RMS); exit 1 when one is missed. It is not yet a pytest
because the bounds are not met yet (docs/performance.md, Identification against known plants).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mjchain import ClosedChain  # noqa: E402
from paths import MJCF, ROBOT  # noqa: E402
from robot import Robot  # noqa: E402

SLIDES = ["central_slide", "leg1_slide", "leg2_slide", "leg3_slide"]
PERIOD = 1e-3  # s, the twin's control period and the MJCF's timestep
FADE_IN = 1.0  # s


@dataclass
class Truth:
    """The plant's parameters that differ from robot.toml."""

    platform_mass_kg: float = 6.2
    platform_com_m: list[float] = field(default_factory=lambda: [0.012, -0.008, 0.005])
    limb_coulomb_n: float = 2.0  # MuJoCo frictionloss on each slide
    limb_viscous_ns_per_m: float = 8.0  # MuJoCo damping on each slide


@dataclass
class Excitation:
    """Multi-sine of x = [z, phi_x, phi_y, phi_z] about `centre` (m, rad)."""

    centre: tuple = (0.318, 0.0, 0.0, np.radians(-12.0))  # yaw away from the singular 0
    amplitude: tuple = (0.012, np.radians(8.0), np.radians(8.0), np.radians(4.0))
    # Up to 4 Hz: z accelerations of about 1 m/s^2 tell the platform's mass from a constant
    # force offset, which gravity alone cannot.
    harmonics: int = 8
    f_low: float = 0.5  # Hz
    f_high: float = 4.0  # Hz


def truth_mjcf(src: Path, dst: Path, truth: Truth) -> None:
    """The MJCF with the truth's platform inertial and slide damping/frictionloss."""
    tree = ET.parse(src)
    root = tree.getroot()
    platform = root.find(".//body[@name='platform']/inertial")
    if platform is None:
        raise ValueError(f"{src}: no platform inertial")
    platform.set("mass", repr(truth.platform_mass_kg))
    platform.set("pos", " ".join(repr(v) for v in truth.platform_com_m))
    for name in SLIDES:
        j = root.find(f".//joint[@name='{name}']")
        if j is None:
            raise ValueError(f"{src}: no joint {name}")
        j.set("damping", repr(truth.limb_viscous_ns_per_m))
        j.set("frictionloss", repr(truth.limb_coulomb_n))
    # The platform's new centre of mass moves the model's keyframe nowhere: only inertials change.
    tree.write(dst)


class Path4:
    """The excitation path x_d(t) and its rate (analytic), seeded."""

    def __init__(self, exc: Excitation, seed: int):
        rng = np.random.default_rng(seed)
        self.exc = exc
        self.f = rng.uniform(exc.f_low, exc.f_high, size=(4, exc.harmonics))
        self.phase = rng.uniform(0, 2 * np.pi, size=(4, exc.harmonics))
        # Equal share per harmonic, scaled so that the sum never exceeds the amplitude.
        self.a = np.array(exc.amplitude)[:, None] / exc.harmonics

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        w = 2 * np.pi * self.f
        s = np.sum(self.a * np.sin(w * t + self.phase), axis=1)
        sd = np.sum(self.a * w * np.cos(w * t + self.phase), axis=1)
        # Smooth fade-in from rest: 3 u^2 - 2 u^3.
        u = min(t / FADE_IN, 1.0)
        g, gd = 3 * u**2 - 2 * u**3, (6 * u - 6 * u**2) / FADE_IN if t < FADE_IN else 0.0
        return np.array(self.exc.centre) + g * s, g * sd + gd * s


def simulate(
    mjcf: Path,
    robot: Robot,
    seed: int,
    seconds: float,
    kp: float = 4.0e4,
    kd: float = 800.0,
    q_noise: float = 0.0,
    tau_noise: float = 0.0,
    exc: Excitation = Excitation(),
    feedforward: bool = True,
) -> np.ndarray:
    """Rows t, q0..q3, tau0..tau3 of a closed-loop run (q measured at t, tau held over [t, t + dt))."""
    chain = ClosedChain(mjcf)
    m, d = chain.m, chain.d
    if abs(m.opt.timestep - PERIOD) > 1e-15:
        raise ValueError(f"{mjcf}: timestep {m.opt.timestep}, expected {PERIOD}")
    path = Path4(exc, seed)
    x_c = np.array(exc.centre)
    tau_g = chain.inverse_dynamics(x_c, np.zeros(4), np.zeros(4))
    mujoco.mj_resetData(m, d)
    chain.set_state(x_c, np.zeros(4))
    mujoco.mj_forward(m, d)
    qadr = [int(m.jnt_qposadr[m.joint(n).id]) for n in SLIDES]
    vadr = [int(m.jnt_dofadr[m.joint(n).id]) for n in SLIDES]
    noise = np.random.default_rng(seed + 10_000)
    h = 1e-6
    n = round(seconds / PERIOD)
    rows = np.empty((n, 9))
    for k in range(n):
        t = k * PERIOD
        x_d, xd_d = path(t)
        q_d = robot.limb_lengths(x_d)
        qd_d = (robot.limb_lengths(x_d + h * xd_d) - robot.limb_lengths(x_d - h * xd_d)) / (2 * h)
        q, qd = d.qpos[qadr].copy(), d.qvel[vadr].copy()
        # The plant's inverse dynamics as feed-forward: the limb-length PD alone cannot hold
        # the yaw, which the limb lengths barely see near its singularity at 0.
        xdd_d = (path(t + h)[1] - path(t - h)[1]) / (2 * h) if feedforward else np.zeros(4)
        tau_ff = chain.inverse_dynamics(x_d, xd_d, xdd_d) if feedforward else tau_g
        tau = tau_ff + kp * (q_d - q) + kd * (qd_d - qd)
        d.ctrl[chain.actuators] = tau
        rows[k, 0] = t
        rows[k, 1:5] = q + q_noise * noise.standard_normal(4)
        rows[k, 5:9] = tau + tau_noise * noise.standard_normal(4)
        mujoco.mj_step(m, d)
        if not np.all(np.isfinite(d.qpos)):
            raise RuntimeError(f"MuJoCo diverged at t = {t:.3f} s")
    closure = chain.max_closure_error()
    if closure > 1e-4:
        raise RuntimeError(f"loop-closure error {closure:.2e} m at the end of the run")
    return rows


def write_csv(rows: np.ndarray, path: Path) -> None:
    header = "t,q0,q1,q2,q3,tau0,tau1,tau2,tau3"
    with open(path, "w") as f:
        f.write(header + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def make_run(
    out: Path, seed: int, seconds: float, truth: Truth, mjcf: Path = MJCF, robot_path: Path = ROBOT, **kw
) -> None:
    """Writes the truth's MJCF beside `out` (as out.with_suffix('.xml')) and the run's CSV."""
    robot = Robot.load(robot_path)
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "truth.xml"
        truth_mjcf(mjcf, xml, truth)
        rows = simulate(xml, robot, seed, seconds, **kw)
    write_csv(rows, out)


BOUNDS = {
    "mass_rel_error": 0.01,
    "com_error_m": 1e-3,
    "coulomb_max_rel_error": 0.10,
    "viscous_max_rel_error": 0.05,
    "validation_rms_rel_residual": 0.03,
}


def check(binary: Path, work: Path, seconds: float = 20.0) -> dict[str, float]:
    """The proof's figures (keys of BOUNDS) from two runs identified with `binary`."""
    truth = Truth()
    runs = [work / "excite.csv", work / "validate.csv"]
    for seed, run in enumerate(runs, start=1):
        make_run(run, seed=seed, seconds=seconds, truth=truth)
    report = work / "report.json"
    cmd = [str(binary), "identify", "--input", str(runs[0]), "--validate", str(runs[1])]
    cmd += ["--out", str(work / "identified.toml"), "--json", str(report)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd)}` failed ({r.returncode}): {r.stderr.strip()}")
    rep = json.loads(report.read_text())
    com = np.array(rep["platform_com_m"], dtype=float)
    coulomb = np.array(rep["limb_coulomb_n"], dtype=float)
    viscous = np.array(rep["limb_viscous_ns_per_m"], dtype=float)
    return {
        "mass_rel_error": abs(float(rep["platform_mass_kg"]) / truth.platform_mass_kg - 1),
        "com_error_m": float(np.max(np.abs(com - truth.platform_com_m))),
        "coulomb_max_rel_error": float(np.max(np.abs(coulomb / truth.limb_coulomb_n - 1))),
        "viscous_max_rel_error": float(np.max(np.abs(viscous / truth.limb_viscous_ns_per_m - 1))),
        "validation_rms_rel_residual": float(rep["validation_rms_rel_residual"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--truth", type=Path, help="write the truth as JSON here")
    ap.add_argument("--q-noise", type=float, default=0.0, help="std of the recorded limb lengths (m)")
    ap.add_argument("--tau-noise", type=float, default=0.0, help="std of the recorded forces (N)")
    ap.add_argument("--check", action="store_true", help="the proof: identify and compare with the truth")
    ap.add_argument("--bin", type=Path, default=Path(__file__).resolve().parent.parent / "target/release/upsps-twin")
    a = ap.parse_args()
    if a.check:
        with tempfile.TemporaryDirectory() as tmp:
            figures = check(a.bin, Path(tmp), a.seconds)
        missed = [k for k, v in figures.items() if not v <= BOUNDS[k]]
        for k, v in figures.items():
            print(f"{k:<32} {v:>10.4g}  bound {BOUNDS[k]:g}  {'NO' if k in missed else 'ok'}")
        sys.exit(1 if missed else 0)
    if a.out is None:
        ap.error("--out is required (or --check)")
    truth = Truth()
    make_run(a.out, a.seed, a.seconds, truth, q_noise=a.q_noise, tau_noise=a.tau_noise)
    if a.truth:
        a.truth.write_text(json.dumps(asdict(truth), indent=2) + "\n")


if __name__ == "__main__":
    main()
