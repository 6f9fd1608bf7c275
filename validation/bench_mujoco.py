"""MuJoCo's side of `upsps-twin bench` (issue 8): speed and accuracy on the generated MJCF.

    python validation/bench_mujoco.py --model upsps.xml --exact trace.csv [--repeats 15] [--calls 5000]

Prints one JSON object:
- `mj_inverse`, `mj_step_rk4`, `mj_step_implicitfast`: median wall and CPU microseconds per call,
  timed like validation/mj_bench.py (its model state and its C loop compiled against the wheel's
  libmujoco, so there is no per-call Python overhead), after one warm-up sample; CPU time is this
  thread's (time.thread_time around the C loop), which a loaded machine inflates far less than
  wall time. mj_step also through mujoco.rollout, for reference.
- `accuracy`: for RK4 and implicitfast at the MJCF's 1-ms step, the per-axis max |x - x_exact|
  and |x_dot - x_dot_exact| over the trace's horizon, replaying the exact trace's forces from its
  first state (mjchain.replay, the forward-agreement check's replay); `exact` is the analytic model
  integrated at a tiny step, written by the bench.
The C compiler is required (a Python-loop fallback would not measure the same thing).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mj_bench import c_loop_library, holding_state  # noqa: E402
from mjchain import ClosedChain, replay  # noqa: E402

INTEGRATORS = {
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
TRACE_HEADER = "t,z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,tau0,tau1,tau2,tau3"


def stats(wall: list[float], cpu: list[float], n: int, method: str) -> dict:
    """Medians per call in microseconds of samples of n calls each."""
    return {
        "wall_us": statistics.median(wall) / n * 1e6,
        "cpu_us": statistics.median(cpu) / n * 1e6,
        "samples": len(wall),
        "calls_per_sample": n,
        "method": method,
    }


def c_timed(loop, m, d, n: int, repeats: int, reset=None) -> dict:
    wall, cpu = [], []
    for k in range(repeats + 1):  # sample 0 warms up
        if reset is not None:
            reset()
        c0 = time.thread_time()
        w = loop(m._address, d._address, n)
        c = time.thread_time() - c0
        if k > 0:
            wall.append(w)
            cpu.append(c)
    return stats(wall, cpu, n, "C loop")


def bench_step(m, d, integrator, lib, repeats: int, n: int) -> dict:
    m.opt.integrator = integrator
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    work = mujoco.MjData(m)

    def reset():
        mujoco.mj_setState(m, work, state, spec)
        work.ctrl[:] = d.ctrl

    out = c_timed(lib.loop_step, m, work, n, repeats, reset)
    ctrl = np.tile(d.ctrl, (n, 1))
    with rollout.Rollout(nthread=0) as r:
        wall = []
        for k in range(repeats + 1):
            t0 = time.perf_counter()
            r.rollout(m, d, state[None], ctrl[None], nstep=n)
            if k > 0:
                wall.append(time.perf_counter() - t0)
    out["rollout_wall_us"] = statistics.median(wall) / n * 1e6
    return out


def read_trace(path: Path):
    with open(path) as f:
        header = f.readline().strip()
    if header != TRACE_HEADER:
        raise SystemExit(f"{path}: header is {header!r}; expected {TRACE_HEADER!r}")
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return a[:, 0], a[:, 1:5], a[:, 5:9], a[:, 9:13]


def accuracy(model: Path, exact: Path) -> dict:
    t, x, xd, tau = read_trace(exact)
    period = float(t[1] - t[0])
    out = {"horizon_s": float(t[-1] - t[0]), "periods": len(t) - 1}
    for name, integ in INTEGRATORS.items():
        chain = ClosedChain(model)
        chain.m.opt.integrator = integ
        xm, xdm, closure = replay(chain, x[0], xd[0], tau[:-1], period)
        out[name] = {
            "max_abs_x": np.max(np.abs(xm - x), axis=0).tolist(),
            "max_abs_xd": np.max(np.abs(xdm - xd), axis=0).tolist(),
            "max_closure_error": closure,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--exact", type=Path, required=True, help="trace of the exact solution")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000, help="calls per timing sample")
    args = ap.parse_args()

    m, d = holding_state(args.model)
    if abs(m.opt.timestep - 1e-3) > 1e-15:
        raise SystemExit(f"{args.model}: timestep {m.opt.timestep}; the bench compares at 1 ms")
    with tempfile.TemporaryDirectory() as tmp:
        lib = c_loop_library(Path(tmp))
        if lib is None:
            raise SystemExit("no C compiler (cc, gcc or clang) or no libmujoco.so: cannot time MuJoCo without Python overhead")
        result = {
            "mujoco": mujoco.__version__,
            "nq": m.nq,
            "nv": m.nv,
            "timestep": m.opt.timestep,
            "mj_inverse": c_timed(lib.loop_inverse, m, d, args.calls, args.repeats),
            "mj_step_rk4": bench_step(m, d, INTEGRATORS["rk4"], lib, args.repeats, args.calls),
            "mj_step_implicitfast": bench_step(m, d, INTEGRATORS["implicitfast"], lib, args.repeats, args.calls),
        }
    result["accuracy"] = accuracy(args.model, args.exact)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
