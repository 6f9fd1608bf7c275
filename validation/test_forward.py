"""Forward agreement (docs/validation.md): the same initial state and the same actuator
forces over 0.5 s, in the analytic plant and in MuJoCo.

The analytic run is `upsps-twin simulate --scenario models/scenarios/open_loop.toml --trace
trace.csv` (the paper's trajectory and initial state, open-loop feedforward forces from the
analytic inverse dynamics, no friction, no disturbance). MuJoCo replays the trace's forces from
its first state (RK4, dt 1 ms, stiff connect constraints) and the platform motion is compared.

Hooks for the other plants (no pytest machinery, so they can be called from anywhere):
- `read_trace(path)`: a trace as arrays;
- `mujoco_divergence(trace, mjcf)`: per-axis max |x_trace - x_mujoco| of a MuJoCo replay;
- `trace_divergence(trace_a, trace_b)`: per-axis max |x_a - x_b| of two traces (e.g. the
  analytic and the rapier plant driven by the same feedforward forces);
- `divergence_table(pairs)`: report rows for any set of pairs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from paths import OPEN_LOOP_FAST_SCENARIO, OPEN_LOOP_SCENARIO
from mjchain import ClosedChain, replay
from trace_csv import read_trace
from report import REPORT

HORIZON = 0.5  # s
# Bounds on max |x_analytic - x_mujoco| (m for z, rad for the angles) and on MuJoCo's connect
# error over 0.5 s. Measured on this machine (MuJoCo 4.0.1, the committed MJCF): open_loop
# 2.4e-10 m in z, <= 4.2e-11 rad; open_loop_fast 1.1e-9 m, <= 1.0e-9 rad; connect errors 3.3e-9
# and 1.6e-8 m. The bounds leave a margin of about 10x over the worst of them.
BOUND_ANALYTIC_MUJOCO = np.array([1e-8, 1e-8, 1e-8, 1e-8])
BOUND_MUJOCO_CLOSURE = 1e-7
# rapier (impulse joints, 6 solver sub-steps) is first-order accurate; its divergence from the
# other two is set by its integrator, not by the model.
BOUND_RAPIER = np.array([2e-5, 2e-4, 2e-4, 2e-4])  # measured (open_loop_fast): 2.0e-6 m, <= 5.2e-5 rad
SCENARIOS = {"open_loop": OPEN_LOOP_SCENARIO, "open_loop_fast": OPEN_LOOP_FAST_SCENARIO}


def mujoco_divergence(trace_path: Path, mjcf_path: Path, horizon: float = HORIZON) -> dict:
    """Replays a trace's forces in MuJoCo from its first state; returns the per-axis max
    divergence of x over [0, horizon], the largest connect error and the MuJoCo states."""
    tr = read_trace(trace_path)
    n = int(round(horizon / tr.period))
    if n >= len(tr.t):
        raise ValueError(f"{trace_path}: {tr.t[-1]} s recorded; the comparison needs {horizon} s")
    chain = ClosedChain(mjcf_path)
    x, xd, closure = replay(chain, tr.x[0], tr.xd[0], tr.tau[:n], tr.period)
    return {
        "max_abs": np.max(np.abs(x - tr.x[: n + 1]), axis=0),
        "max_abs_rate": np.max(np.abs(xd - tr.xd[: n + 1]), axis=0),
        "closure": closure,
        "x": x,
        "xd": xd,
    }


def trace_divergence(trace_a: Path, trace_b: Path, horizon: float = HORIZON) -> np.ndarray:
    """Per-axis max |x_a - x_b| over [0, horizon] of two traces of the same scenario."""
    a, b = read_trace(trace_a), read_trace(trace_b)
    n = int(round(horizon / a.period)) + 1
    if abs(a.period - b.period) > 1e-12 or len(a.t) < n or len(b.t) < n:
        raise ValueError(f"{trace_a} and {trace_b} do not cover {horizon} s at the same period")
    if np.max(np.abs(a.tau[: n - 1] - b.tau[: n - 1])) > 0:
        raise ValueError(f"{trace_a} and {trace_b} were not driven by the same forces")
    return np.max(np.abs(a.x[:n] - b.x[:n]), axis=0)


def divergence_table(pairs: dict[str, np.ndarray], bounds: dict[str, np.ndarray]) -> list[list]:
    """Rows "pair, max |dz|, max |dphi_x|, ..., bound" for the report."""
    return [[name, *map(float, d), float(np.max(bounds[name]))] for name, d in pairs.items()]


@pytest.mark.parametrize("name", SCENARIOS)
def test_analytic_and_mujoco_agree_open_loop(name, twin, mjcf_path, tmp_path):
    trace = tmp_path / f"{name}.csv"
    twin("simulate", "--scenario", SCENARIOS[name], "--trace", trace, "--out", tmp_path / f"{name}.mcap")
    tr = read_trace(trace)
    AXES = tr.axes
    # The forces must actually move the robot for the comparison to mean something.
    travel = np.max(np.abs(tr.x - tr.x[0]), axis=0)
    assert np.all(travel > 1e-7), f"the open-loop run barely moves: travel {travel}"

    div = mujoco_divergence(trace, mjcf_path)
    # The rapier plant, driven by the very same feedforward forces (they depend on the
    # reference only), at its default solver settings.
    rtrace = tmp_path / f"{name}_rapier.csv"
    twin("simulate", "--scenario", SCENARIOS[name], "--plant", "rapier", "--trace", rtrace, "--out", tmp_path / f"{name}_rapier.mcap")
    n = int(round(HORIZON / tr.period)) + 1
    rx = read_trace(rtrace).x[:n]
    pairs = {
        "analytic-mujoco": div["max_abs"],
        "analytic-rapier": trace_divergence(trace, rtrace),
        "rapier-mujoco": np.max(np.abs(rx - div["x"][:n]), axis=0),
    }
    bounds = {"analytic-mujoco": BOUND_ANALYTIC_MUJOCO, "analytic-rapier": BOUND_RAPIER, "rapier-mujoco": BOUND_RAPIER}
    REPORT.table(
        f"forward divergence, {name}, over {HORIZON} s: max |x_a - x_b| (m, rad)",
        ["pair", *AXES, "bound"],
        divergence_table(pairs, bounds),
    )
    for pair in ("analytic-rapier", "rapier-mujoco"):
        for axis, v, b in zip(AXES, pairs[pair], BOUND_RAPIER):
            REPORT.figure(f"forward_{name}_{pair.replace('-', '_')}_max_abs_{axis}", v, b, "rad" if axis != "z" else "m")
        bad = [f"{a} {v:.3e} > {b:.0e}" for a, v, b in zip(AXES, pairs[pair], BOUND_RAPIER) if not v < b]
        assert not bad, f"{name}: {pair} diverge over {HORIZON} s: " + ", ".join(bad)
    for axis, v, b in zip(AXES, div["max_abs"], BOUND_ANALYTIC_MUJOCO):
        REPORT.figure(f"forward_{name}_analytic_mujoco_max_abs_{axis}", v, b, "rad" if axis != "z" else "m")
    REPORT.figure(f"forward_{name}_travel_min", np.min(travel), None, "", "smallest per-axis travel over 0.5 s")
    REPORT.figure(
        f"forward_{name}_mujoco_max_closure_error",
        div["closure"],
        BOUND_MUJOCO_CLOSURE,
        "m",
        "connect error in the MuJoCo replay",
    )
    assert div["closure"] < BOUND_MUJOCO_CLOSURE, f"MuJoCo's loops open by {div['closure']:.3e} m"
    bad = [f"{a} {v:.3e} > {b:.0e}" for a, v, b in zip(AXES, div["max_abs"], BOUND_ANALYTIC_MUJOCO) if not v < b]
    assert not bad, f"{name}: analytic and MuJoCo diverge over {HORIZON} s: " + ", ".join(bad)
