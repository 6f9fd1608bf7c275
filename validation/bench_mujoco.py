"""MuJoCo's side of `upsps-twin bench`: a long-lived server with the model loaded.

    python validation/bench_mujoco.py --model upsps.xml

Loads the MJCF, puts it in the bench's holding state (the assembled keyframe, ctrl = the forces
that hold it still), compiles the C loop, prints one JSON line `{"ready": true, "mujoco": ...}`
and then answers each request line on stdin with one JSON line on stdout:

    time inverse|rk4|implicitfast N   one sample: N calls of mj_inverse, or N mj_step from the
                                      holding state with that integrator, in the C loop
                                      -> {"calls": N, "wall_s": ..., "cpu_s": ...}
    rollout rk4|implicitfast N        N mj_step through mujoco.rollout -> {"calls": N, "wall_s": ...}
    pin CPU                           run this process on that CPU only -> {"cpu": CPU}
    accuracy TRACE                    replay the trace's forces with RK4 and implicitfast
                                      -> {"rk4": {"max_abs_x": [4], "max_abs_xd": [4],
                                          "max_closure_error": ...}, "implicitfast": {...}}
    quit

A request that fails answers `{"error": "..."}` and the server goes on. The C loop (compiled with
the system C compiler against the very libmujoco the Python package loads) means no Python per
call; CPU time is this thread's (time.thread_time around the loop). The bench interleaves these
samples with its own, both pinned to one CPU (`pin`), so both sides of a ratio see the same
machine load.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mjchain import ClosedChain, replay  # noqa: E402
from trace_csv import read_trace  # noqa: E402

INTEGRATORS = {
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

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
    """The C loop as a ctypes library, or None without a compiler or libmujoco.so."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    pkg = Path(mujoco.__file__).parent
    libs = sorted(pkg.glob("libmujoco.so*"))
    if cc is None or not libs:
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


def keyframe_pose(chain: ClosedChain) -> np.ndarray:
    """x = [z, phi_x, phi_y, phi_z] of the MJCF's keyframe `assembled` (the trajectory's start,
    which the generator writes): the central slide's qpos is z, the platform ball's quaternion
    is R = Rz Ry Rx of Eq. 1."""
    q = chain.m.key_qpos[chain.key]
    w, x, y, z = q[1:5]
    return np.array([
        q[0],
        np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
        np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
        np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
    ])


def holding_state(model_path: Path):
    """Model and data at the assembled keyframe (the bench's plant state: the trajectory's
    start pose at rest), ctrl = the forces that hold it still."""
    chain = ClosedChain(model_path)
    tau = chain.inverse_dynamics(keyframe_pose(chain), np.zeros(4), np.zeros(4))
    m, d = chain.m, chain.d
    mujoco.mj_resetDataKeyframe(m, d, chain.key)
    d.ctrl[chain.actuators] = tau
    mujoco.mj_forward(m, d)
    return m, d


class Bench:
    """The model in its holding state and the C loop; one method per request."""

    def __init__(self, model: Path, lib):
        self.model, self.lib = model, lib
        self.m, self.d = holding_state(model)
        if abs(self.m.opt.timestep - 1e-3) > 1e-15:
            raise ValueError(f"{model}: timestep {self.m.opt.timestep}; the bench compares at 1 ms")
        self.own_integrator = self.m.opt.integrator
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state = np.zeros(mujoco.mj_stateSize(self.m, self.spec))
        mujoco.mj_getState(self.m, self.d, self.state, self.spec)
        self.work = mujoco.MjData(self.m)
        self.rollout = rollout.Rollout(nthread=0)

    def info(self) -> dict:
        m = self.m
        return {"ready": True, "mujoco": mujoco.__version__, "nq": m.nq, "nv": m.nv, "timestep": m.opt.timestep}

    def _reset(self, integrator: str) -> None:
        self.m.opt.integrator = INTEGRATORS[integrator]
        mujoco.mj_setState(self.m, self.work, self.state, self.spec)
        self.work.ctrl[:] = self.d.ctrl

    def time(self, what: str, n: int) -> dict:
        m = self.m
        if what == "inverse":
            m.opt.integrator = self.own_integrator
            loop, data = self.lib.loop_inverse, self.d
        elif what in INTEGRATORS:
            self._reset(what)
            loop, data = self.lib.loop_step, self.work
        else:
            raise ValueError(f"time {what!r}: expected inverse, rk4 or implicitfast")
        c0 = time.thread_time()
        wall = loop(m._address, data._address, n)
        return {"calls": n, "wall_s": wall, "cpu_s": time.thread_time() - c0}

    def time_rollout(self, integrator: str, n: int) -> dict:
        if integrator not in INTEGRATORS:
            raise ValueError(f"rollout {integrator!r}: expected rk4 or implicitfast")
        self.m.opt.integrator = INTEGRATORS[integrator]
        ctrl = np.tile(self.d.ctrl, (n, 1))
        t0 = time.perf_counter()
        self.rollout.rollout(self.m, self.d, self.state[None], ctrl[None], nstep=n)
        return {"calls": n, "wall_s": time.perf_counter() - t0}

    def accuracy(self, exact: Path) -> dict:
        """Per integrator at the MJCF's 1-ms step: max |x - x_exact| and |x_dot - x_dot_exact|
        per axis, replaying the exact trace's forces from its first state (mjchain.replay)."""
        tr = read_trace(exact)
        t, x, xd, tau = tr.t, tr.x, tr.xd, tr.tau
        period = float(t[1] - t[0])
        out = {"horizon_s": float(t[-1] - t[0]), "periods": len(t) - 1}
        for name, integ in INTEGRATORS.items():
            chain = ClosedChain(self.model)
            chain.m.opt.integrator = integ
            xm, xdm, closure = replay(chain, x[0], xd[0], tau[:-1], period)
            out[name] = {
                "max_abs_x": np.max(np.abs(xm - x), axis=0).tolist(),
                "max_abs_xd": np.max(np.abs(xdm - xd), axis=0).tolist(),
                "max_closure_error": closure,
            }
        return out

    def answer(self, line: str) -> dict | None:
        """The answer to one request line; None for `quit`."""
        words = line.split(maxsplit=1)
        if not words:
            raise ValueError("empty request")
        cmd, rest = words[0], (words[1] if len(words) > 1 else "")
        if cmd == "quit":
            return None
        if cmd == "pin":
            cpu = int(rest)
            os.sched_setaffinity(0, {cpu})
            return {"cpu": cpu}
        if cmd == "accuracy":
            return self.accuracy(Path(rest.strip()))
        if cmd in ("time", "rollout"):
            what, n = rest.split()
            n = int(n)
            if n < 1:
                raise ValueError(f"{cmd}: {n} calls")
            return self.time(what, n) if cmd == "time" else self.time_rollout(what, n)
        raise ValueError(f"unknown request {cmd!r}: expected time, rollout, accuracy or quit")


def send(obj: dict) -> None:
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def serve(bench: Bench, stdin) -> None:
    send(bench.info())
    for line in iter(stdin.readline, ""):
        try:
            reply = bench.answer(line)
        except Exception as e:  # a bad request is answered, not fatal
            reply = {"error": f"{type(e).__name__}: {e}"}
        if reply is None:
            return
        send(reply)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, required=True)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        lib = c_loop_library(Path(tmp))
        if lib is None:
            raise SystemExit("no C compiler (cc, gcc or clang) or no libmujoco.so: cannot time MuJoCo without Python overhead")
        bench = Bench(args.model, lib)
        try:
            serve(bench, sys.stdin)
        finally:
            bench.rollout.close()


if __name__ == "__main__":
    main()
