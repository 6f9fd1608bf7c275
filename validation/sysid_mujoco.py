"""Measured runs whose truth is known, from MuJoCo: the generated MJCF with a changed platform
(6.2 kg, centre of mass at (12, -8, 5) mm) and viscous `damping` (8 N s/m) and dry
`frictionloss` (2 N) on the four slides, driven in closed loop along a scenario's reference and
recorded as the CSV that `upsps-twin identify` reads: `t,q0,q1,q2,q3,tau0,tau1,tau2,tau3` (limb
lengths in m, actuator forces in N, one row per 1 ms control period).

- The reference is the twin's own: x_d, x_dot_d, x_ddot_d of `/state/desired` in the MCAP of
  `upsps-twin simulate --scenario S --plant analytic` (the reference does not depend on the
  plant), so that the Fourier series and its window (src/trajectory) are not restated here.
- The controller is deliberately simple and independent of the Rust code: PD on the limb lengths
  plus MuJoCo's closed-chain inverse dynamics along the reference as feed-forward (mjchain.py, on
  its own MjData: assembling the chain at the reference must not move the plant). The MJCF's
  RK4 at 1 ms is checked, one step per control period.
- The force of a row is the force at its time t: the mean of the forces held over the periods
  before and after t. `identify` reads a CSV's force as the force at its sample, the one the
  central second difference of the positions sees; writing the force held over [t, t + dt)
  instead shifts it by half a period, which alone cost 0.6 mm of COM and up to 19 % of viscous
  friction on noise-free runs.
- MuJoCo's dry friction is a soft constraint; at its default softness (solreffriction 0.02 s) it
  rises over several mm/s and stays below its bound (1.95 N of 2 above 10 mm/s), a law the
  twin's F_c tanh(v / 1 mm/s) does not describe. The plant uses the connect constraints' softness
  for it instead (`Truth.friction_solref`, `friction_solimp`): 2 N down to 0.5 mm/s.
- The record carries the scenario's `[sensor]` noise (limb lengths, forces), drawn from its
  `seed` + 10000.

    python validation/sysid_mujoco.py --scenario models/scenarios/identify_excite.toml --out run.csv \
        [--truth truth.json] [--no-noise]
    python validation/sysid_mujoco.py --check [--no-noise] [--bin target/release/upsps-twin]

`--check` is the proof (validation/test_sysid_mujoco.py runs it): a run along
models/scenarios/identify_excite.toml identified by `upsps-twin identify` with the default
options and validated on a run along identify_validate.toml; each figure against the rapier
proof's bound (platform mass 1 %, centre of mass 1 mm, Coulomb 10 %, viscous 5 % on every limb,
validation residual 3 % RMS) and every key of the report's `robot_distribution` within 4 reported
standard deviations of the truth; exit 1 when one is missed. Figures: docs/performance.md,
Identification against known plants.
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
import tomllib

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mcap_util  # noqa: E402
from mjchain import ClosedChain  # noqa: E402
from paths import BIN, MJCF, ROBOT, SCENARIOS as SCENARIO_DIR  # noqa: E402
from robot import Robot  # noqa: E402

SLIDES = ["central_slide", "leg1_slide", "leg2_slide", "leg3_slide"]
PERIOD = 1e-3  # s, the twin's control period and the MJCF's timestep
# The designed motions of the rapier proof: the first is identified, the second validates it.
SCENARIOS = [SCENARIO_DIR / "identify_excite.toml", SCENARIO_DIR / "identify_validate.toml"]


@dataclass
class Truth:
    """The plant's parameters that differ from robot.toml."""

    platform_mass_kg: float = 6.2
    platform_com_m: list[float] = field(default_factory=lambda: [0.012, -0.008, 0.005])
    limb_coulomb_n: float = 2.0  # MuJoCo frictionloss on each slide
    limb_viscous_ns_per_m: float = 8.0  # MuJoCo damping on each slide
    # MuJoCo's frictionloss is a soft constraint; its default softness (solreffriction 0.02 s,
    # solimpfriction 0.9) lets the dry friction rise over several mm/s, which the twin's
    # tanh(v / 1 mm/s) law does not describe. The connect constraints' softness instead: along
    # the proof's run the friction is at its bound from 0.5 mm/s up.
    friction_solref: str = "0.002 1"
    friction_solimp: str = "0.9999 0.9999 0.001 0.5 2"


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
        if truth.friction_solref:
            j.set("solreffriction", truth.friction_solref)
        if truth.friction_solimp:
            j.set("solimpfriction", truth.friction_solimp)
    # The platform's new centre of mass moves the model's keyframe nowhere: only inertials change.
    tree.write(dst)


@dataclass
class Reference:
    """The reference of a scenario, one row per control period: x_d, x_dot_d, x_ddot_d (m, rad)."""

    t: np.ndarray  # n
    x: np.ndarray  # n x 4
    xd: np.ndarray  # n x 4
    xdd: np.ndarray  # n x 4
    seed: int  # the scenario's seed: that of the recorded noise
    q_noise: float  # m, the scenario's [sensor] limb_length_noise_std
    tau_noise: float  # N, the scenario's [sensor] force_noise_std


REFERENCE_FIELDS = ["z", "phi_x", "phi_y", "phi_z"]


def reference(binary: Path, scenario: Path, work: Path) -> Reference:
    """The twin's own reference along `scenario`: its MCAP's /state/desired (x_d, x_dot_d,
    x_ddot_d at every control period) from `simulate` on the analytic plant (the reference does
    not depend on the plant), so that the Fourier series and its window are not restated here."""
    out = work / (scenario.stem + "_reference.mcap")
    cmd = [str(binary), "simulate", "--scenario", str(scenario), "--plant", "analytic", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd)}` failed ({r.returncode}): {r.stderr.strip()}")
    msgs = mcap_util.decode(out).messages["/state/desired"]
    out.unlink()
    t = np.array([mcap_util.stamp_ns(m.timestamp) for m in msgs], dtype=np.int64)
    t = (t - t[0]) * 1e-9
    if len(t) < 2 or np.max(np.abs(np.diff(t) - PERIOD)) > 1e-9:
        raise ValueError(f"{scenario}: the reference is not one row per {PERIOD} s (record.decimation must be 1)")
    cols = [REFERENCE_FIELDS, [f + "_dot" for f in REFERENCE_FIELDS], [f + "_ddot" for f in REFERENCE_FIELDS]]
    x, xd, xdd = (mcap_util.fields(msgs, c) for c in cols)
    toml = tomllib.loads(scenario.read_text())
    sensor = toml.get("sensor", {})
    return Reference(
        t=t,
        x=x,
        xd=xd,
        xdd=xdd,
        seed=int(toml["seed"]),
        q_noise=float(sensor.get("limb_length_noise_std", 0.0)),
        tau_noise=float(sensor.get("force_noise_std", 0.0)),
    )


def simulate(
    mjcf: Path,
    robot: Robot,
    ref: Reference,
    kp: float = 4.0e4,
    kd: float = 800.0,
) -> np.ndarray:
    """Rows t, q0..q3, tau0..tau3 of a closed-loop run along `ref`: q at t, exact, and the force
    held over [t, t + dt) (`record` turns them into what a sensor records)."""
    plant = ClosedChain(mjcf)
    # The feed-forward's own copy: inverse_dynamics assembles the chain at the reference in its
    # MjData, which must not be the plant's.
    model = ClosedChain(mjcf)
    m, d = plant.m, plant.d
    if abs(m.opt.timestep - PERIOD) > 1e-15:
        raise ValueError(f"{mjcf}: timestep {m.opt.timestep}, expected {PERIOD}")
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        raise ValueError(f"{mjcf}: integrator {mujoco.mjtIntegrator(m.opt.integrator).name}, expected RK4")
    mujoco.mj_resetData(m, d)
    plant.set_state(ref.x[0], ref.xd[0])
    mujoco.mj_forward(m, d)
    qadr = [int(m.jnt_qposadr[m.joint(n).id]) for n in SLIDES]
    vadr = [int(m.jnt_dofadr[m.joint(n).id]) for n in SLIDES]
    h = 1e-6
    n = len(ref.t) - 1  # the last row is the end state: no force is held after it
    rows = np.empty((n, 9))
    for k in range(n):
        x_d, xd_d, xdd_d = ref.x[k], ref.xd[k], ref.xdd[k]
        q_d = robot.limb_lengths(x_d)
        qd_d = (robot.limb_lengths(x_d + h * xd_d) - robot.limb_lengths(x_d - h * xd_d)) / (2 * h)
        q, qd = d.qpos[qadr].copy(), d.qvel[vadr].copy()
        # The plant's inverse dynamics as feed-forward: the limb-length PD alone cannot hold
        # the yaw, which the limb lengths see poorly near its singularity at 0.
        tau = model.inverse_dynamics(x_d, xd_d, xdd_d) + kp * (q_d - q) + kd * (qd_d - qd)
        d.ctrl[plant.actuators] = tau
        rows[k, 0] = ref.t[k]
        rows[k, 1:5] = q
        rows[k, 5:9] = tau
        mujoco.mj_step(m, d)
        if not np.all(np.isfinite(d.qpos)):
            raise RuntimeError(f"MuJoCo diverged at t = {ref.t[k]:.3f} s")
    closure = plant.max_closure_error()
    if closure > 1e-4:
        raise RuntimeError(f"loop-closure error {closure:.2e} m at the end of the run")
    return rows


def record(held: np.ndarray, q_noise: float, tau_noise: float, rng: np.random.Generator) -> np.ndarray:
    """The CSV rows of a run whose rows hold t, q(t) and the force held over [t, t + dt): the
    force at t becomes the mean of the forces held either side of it (the first row keeps its
    own), since `identify` reads a CSV's force as the force at its sample, the one its central
    second difference of the positions sees; then the sensor noise."""
    rows = held.copy()
    rows[1:, 5:9] = 0.5 * (held[1:, 5:9] + held[:-1, 5:9])
    for k in range(len(rows)):  # per row, q then tau: the order the draws always had
        rows[k, 1:5] += q_noise * rng.standard_normal(4)
        rows[k, 5:9] += tau_noise * rng.standard_normal(4)
    return rows


def write_csv(rows: np.ndarray, path: Path) -> None:
    header = "t,q0,q1,q2,q3,tau0,tau1,tau2,tau3"
    with open(path, "w") as f:
        f.write(header + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def make_run(
    out: Path, ref: Reference, truth: Truth, noise: bool = True, mjcf: Path = MJCF, robot_path: Path = ROBOT
) -> None:
    """Writes the run's CSV along `ref` on the truth's plant, with the scenario's sensor noise
    on the record unless `noise` is False."""
    robot = Robot.load(robot_path)
    q_noise, tau_noise = (ref.q_noise, ref.tau_noise) if noise else (0.0, 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "truth.xml"
        truth_mjcf(mjcf, xml, truth)
        held = simulate(xml, robot, ref)
    write_csv(record(held, q_noise, tau_noise, np.random.default_rng(ref.seed + 10_000)), out)


BOUNDS = {
    "mass_rel_error": 0.01,
    "com_error_m": 1e-3,
    "coulomb_max_rel_error": 0.10,
    "viscous_max_rel_error": 0.05,
    "validation_rms_rel_residual": 0.03,
    # Every key of the report's robot_distribution: |mean - truth| in its reported deviations.
    "distribution_max_abs_z": 4.0,
}


def truth_of(key: str, truth: Truth) -> float:
    """The truth of a robot_distribution key (platform.mass, platform.com[i],
    friction.coulomb[i], friction.viscous[i])."""
    if key == "platform.mass":
        return truth.platform_mass_kg
    if key.startswith("platform.com["):
        return truth.platform_com_m[int(key[len("platform.com[") : -1])]
    if key.startswith("friction.coulomb["):
        return truth.limb_coulomb_n
    if key.startswith("friction.viscous["):
        return truth.limb_viscous_ns_per_m
    raise ValueError(f"robot_distribution key {key!r}: no truth for it")


@dataclass
class Proof:
    figures: dict  # key of BOUNDS -> value
    report: dict  # the identification's JSON report
    z: dict  # robot_distribution key -> (mean - truth) / std

    def missed(self) -> list[str]:
        return [k for k, v in self.figures.items() if not v <= BOUNDS[k]]


def check(
    binary: Path, work: Path, noise: bool = True, scenarios: list[Path] = SCENARIOS, truth: Truth = Truth()
) -> Proof:
    """The proof: a run along each of `scenarios` (the first identified, the second its
    validation), `upsps-twin identify` with the default options, the figures against the truth."""
    runs = [work / "excite.csv", work / "validate.csv"]
    for scenario, run in zip(scenarios, runs):
        print(f"MuJoCo run along {scenario.name} -> {run.name}", file=sys.stderr, flush=True)
        make_run(run, reference(binary, scenario, work), truth, noise=noise)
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
    dist = rep["robot_distribution"]
    cov = np.array(dist["covariance"], dtype=float)
    z = {
        key: (float(mean) - truth_of(key, truth)) / float(np.sqrt(cov[i, i]))
        for i, (key, mean) in enumerate(zip(dist["keys"], dist["mean"]))
    }
    figures = {
        "mass_rel_error": abs(float(rep["platform_mass_kg"]) / truth.platform_mass_kg - 1),
        "com_error_m": float(np.max(np.abs(com - truth.platform_com_m))),
        "coulomb_max_rel_error": float(np.max(np.abs(coulomb / truth.limb_coulomb_n - 1))),
        "viscous_max_rel_error": float(np.max(np.abs(viscous / truth.limb_viscous_ns_per_m - 1))),
        "validation_rms_rel_residual": float(rep["validation_rms_rel_residual"]),
        "distribution_max_abs_z": max(abs(v) for v in z.values()),
    }
    return Proof(figures, rep, z)


def print_proof(p: Proof) -> None:
    rep, missed = p.report, p.missed()
    print(f"platform mass {rep['platform_mass_kg']:.5g} kg, COM {[round(1e3 * c, 3) for c in rep['platform_com_m']]} mm")
    print(f"Coulomb {[round(c, 4) for c in rep['limb_coulomb_n']]} N")
    print(f"viscous {[round(c, 4) for c in rep['limb_viscous_ns_per_m']]} N s/m")
    print(f"cutoff_hz {rep.get('cutoff_hz')}, own-run residual {rep['rms_rel_residual']:.4g}")
    for key, z in p.z.items():
        print(f"  {key:<22} z = {z:+.2f}")
    for k, v in p.figures.items():
        print(f"{k:<32} {v:>10.4g}  bound {BOUNDS[k]:g}  {'NO' if k in missed else 'ok'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, help="the scenario whose reference the run follows")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--truth", type=Path, help="write the truth as JSON here")
    ap.add_argument("--no-noise", action="store_true", help="record without the scenario's sensor noise")
    ap.add_argument("--check", action="store_true", help="the proof: identify and compare with the truth")
    ap.add_argument("--bin", type=Path, default=BIN)
    a = ap.parse_args()
    if a.check:
        with tempfile.TemporaryDirectory() as tmp:
            proof = check(a.bin, Path(tmp), noise=not a.no_noise)
        print_proof(proof)
        sys.exit(1 if proof.missed() else 0)
    if a.out is None or a.scenario is None:
        ap.error("--scenario and --out are required (or --check)")
    truth = Truth()
    with tempfile.TemporaryDirectory() as tmp:
        make_run(a.out, reference(a.bin, a.scenario, Path(tmp)), truth, noise=not a.no_noise)
    if a.truth:
        a.truth.write_text(json.dumps(asdict(truth), indent=2) + "\n")


if __name__ == "__main__":
    main()
