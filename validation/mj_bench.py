"""MuJoCo timings on the generated MJCF, for the benchmark tables (not a test).

    target/venv/bin/python validation/mj_bench.py [--model models/upsps.xml] [--repeats 15]

Prints JSON with the median microseconds per call of
- mj_inverse (equality constraints on, at the assembled pose, qacc from mj_forward),
- mj_step with RK4 and with implicitfast (timestep 1 ms, the forces that hold the robot still),
measured without per-call Python overhead: mj_step through mujoco.rollout (a C++ loop) and,
like mj_inverse, through a three-line C loop compiled here with the system C compiler against
the very libmujoco the Python package loads. Without a C compiler mj_inverse falls back to a
Python loop; the JSON then gives the loop's time and the overhead of an empty binding call
measured the same way, and says so in "method".
"""

from __future__ import annotations

import argparse
import ctypes
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mjchain import ClosedChain  # noqa: E402

C_LOOP = r"""
#include <time.h>
void mj_inverse(const void* m, void* d);
void mj_step(const void* m, void* d);
static double now(void) {
  struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
double loop_inverse(const void* m, void* d, long n) {
  double t0 = now(); for (long i = 0; i < n; i++) mj_inverse(m, d); return now() - t0;
}
double loop_step(const void* m, void* d, long n) {
  double t0 = now(); for (long i = 0; i < n; i++) mj_step(m, d); return now() - t0;
}
"""


def c_loop_library(workdir: Path):
    """The C loop as a ctypes library, or None without a compiler."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        return None
    pkg = Path(mujoco.__file__).parent
    libs = sorted(pkg.glob("libmujoco.so*"))
    if not libs:
        return None
    src, out = workdir / "loop.c", workdir / "libloop.so"
    src.write_text(C_LOOP)
    cmd = [cc, "-O2", "-shared", "-fPIC", str(src), "-o", str(out), str(libs[0]), f"-Wl,-rpath,{pkg}"]
    if subprocess.run(cmd, capture_output=True).returncode != 0:
        return None
    lib = ctypes.CDLL(str(out))
    for f in (lib.loop_inverse, lib.loop_step):
        f.restype = ctypes.c_double
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long]
    return lib


def median_us(samples: list[float]) -> float:
    return statistics.median(samples) * 1e6


def holding_state(model_path: Path):
    """Model and data at the assembled keyframe, ctrl = the forces that hold it still."""
    chain = ClosedChain(model_path)
    x0 = np.array([0.313, 0.0, 0.0, np.radians(-10.0)])
    tau = chain.inverse_dynamics(x0, np.zeros(4), np.zeros(4))
    m, d = chain.m, chain.d
    mujoco.mj_resetDataKeyframe(m, d, chain.key)
    d.ctrl[chain.actuators] = tau
    mujoco.mj_forward(m, d)
    return m, d


def bench_inverse(m, d, lib, repeats: int, n: int) -> dict:
    if lib is not None:
        per_call = [lib.loop_inverse(m._address, d._address, n) / n for _ in range(repeats)]
        return {"median_us": median_us(per_call), "method": "C loop", "calls_per_sample": n}
    loop, empty = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_inverse(m, d)
        loop.append((time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_isDual(m)  # an (almost) empty binding call: the Python overhead
        empty.append((time.perf_counter() - t0) / n)
    return {
        "median_us": median_us(loop) - median_us(empty),
        "method": "Python loop minus the overhead of an empty binding call (no C compiler found)",
        "python_loop_us": median_us(loop),
        "python_overhead_us": median_us(empty),
        "calls_per_sample": n,
    }


def bench_step(m, d, integrator, lib, repeats: int, n: int) -> dict:
    m.opt.integrator = integrator
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    ctrl = np.tile(d.ctrl, (n, 1))
    out = {}
    with rollout.Rollout(nthread=0) as r:
        samples = []
        for _ in range(repeats + 1):  # the first run warms up
            t0 = time.perf_counter()
            r.rollout(m, d, state[None], ctrl[None], nstep=n)
            samples.append((time.perf_counter() - t0) / n)
        out["rollout_median_us"] = median_us(samples[1:])
    if lib is not None:
        work = mujoco.MjData(m)
        samples = []
        for _ in range(repeats):
            mujoco.mj_setState(m, work, state, spec)
            work.ctrl[:] = d.ctrl
            samples.append(lib.loop_step(m._address, work._address, n) / n)
        out["c_loop_median_us"] = median_us(samples)
    out["steps_per_sample"] = n
    return out


def main() -> None:
    default = Path(__file__).resolve().parent.parent / "models/upsps.xml"
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, default=default)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000, help="calls per timing sample")
    args = ap.parse_args()

    m, d = holding_state(args.model)
    with tempfile.TemporaryDirectory() as tmp:
        lib = c_loop_library(Path(tmp))
        result = {
            "model": str(args.model),
            "mujoco": mujoco.__version__,
            "nq": m.nq,
            "nv": m.nv,
            "timestep": m.opt.timestep,
            "repeats": args.repeats,
            "mj_inverse": bench_inverse(m, d, lib, args.repeats, args.calls),
            "mj_step_rk4": bench_step(m, d, mujoco.mjtIntegrator.mjINT_RK4, lib, args.repeats, args.calls),
            "mj_step_implicitfast": bench_step(
                m, d, mujoco.mjtIntegrator.mjINT_IMPLICITFAST, lib, args.repeats, args.calls
            ),
        }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
