"""Smoke test of `upsps-twin bench` (issue 8): the quick mode runs end to end with this very
Python environment for the MuJoCo side and writes every figure. No timing assertions: the
figures of a loaded machine are not a test (docs/performance.md has a full run)."""

from __future__ import annotations

import json
import math
import sys

# Medians in microseconds and accuracy figures that must be positive numbers.
KEYS = [
    "model_eval_us",
    "mj_inverse_us",
    "analytic_period_us",
    "mj_step_rk4_us",
    "mj_step_implicitfast_us",
    "rapier_period_us",
    "ctc_step_us",
    "ga_ctc_period_us",
    "ga_tuning_event_us",
    "model_eval_cpu_us",
    "mj_inverse_cpu_us",
    "analytic_period_cpu_us",
    "mj_step_rk4_cpu_us",
    "mj_step_implicitfast_cpu_us",
    "rapier_period_cpu_us",
    "analytic_rk4_max_error",
    "rapier_max_error",
    "mj_rk4_max_error",
    "mj_implicitfast_max_error",
]


def test_bench_quick_writes_every_figure(twin, tmp_path, monkeypatch):
    out = tmp_path / "bench.json"
    monkeypatch.setenv("UPSPS_VENV", sys.prefix)  # the MuJoCo side runs in this environment
    table = twin("bench", "--quick", "--json", out)
    assert "mj_inverse" in table and "mj_step implicitfast" in table, table
    data = json.loads(out.read_text())
    bad = {
        k: data.get(k)
        for k in KEYS
        if not (isinstance(data.get(k), (int, float)) and math.isfinite(data[k]) and data[k] > 0)
    }
    assert not bad, f"missing, null or non-positive figures: {bad}"
    assert data["unavailable"] == {}, data["unavailable"]
    runs = {(r["plant"], r["controller"]): r for r in data["runs"]}
    assert set(runs) == {(p, c) for p in ("analytic", "rapier") for c in ("ctc", "ga-ctc")}
    assert all(r["real_time_factor"] > 0 for r in runs.values()), runs
    assert all(t["met"] in (True, False) for t in data["targets"]), data["targets"]
