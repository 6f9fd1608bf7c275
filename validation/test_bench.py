"""Smoke test of `upsps-twin bench`: the quick mode runs end to end with this very Python
environment for the MuJoCo server and writes every figure, the rows compared with MuJoCo with
the median and spread of their interleaved pair ratios. No timing assertions: the figures of a
loaded machine are not a test (docs/performance.md has a full run)."""

from __future__ import annotations

import json
import math
import re
import sys

import pytest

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
# The rows timed against MuJoCo in interleaved pairs, and their labels in the table.
COMPARED = {
    "model_eval_vs_mj_inverse": "1 model M,C,G,J vs mj_inverse",
    "analytic_period_vs_mj_step_rk4": "2 analytic period (RK4) vs mj_step RK4",
    "analytic_period_vs_mj_step_implicitfast": "analytic period vs mj_step implicitfast",
    "rapier_period_vs_mj_step_implicitfast": "3 rapier period vs mj_step implicitfast",
    "rapier_multibody_period_vs_mj_step_implicitfast": "rapier period, multibody 1x3x2",
}


def positive(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def check_pair_ratio(r: dict, pairs: int, where: str) -> None:
    """A pair ratio: its order statistics in order, over the configured number of pairs."""
    assert r["pairs"] == pairs, (where, r)
    assert all(positive(r[k]) for k in ("min", "q1", "median", "q3", "max")), (where, r)
    assert r["min"] <= r["q1"] <= r["median"] <= r["q3"] <= r["max"], (where, r)
    assert math.isclose(r["relative_iqr"], (r["q3"] - r["q1"]) / r["median"], rel_tol=1e-9, abs_tol=1e-12), (where, r)


def speed_word(ratio: float) -> str:
    """The table's words for MuJoCo's time over the twin's."""
    return f"{ratio:.1f}x faster" if ratio >= 1 else f"{1 / ratio:.1f}x slower"


@pytest.fixture(scope="module")
def quick_bench(twin, tmp_path_factory):
    """(table, JSON) of one `bench --quick`."""
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UPSPS_VENV", sys.prefix)  # the MuJoCo server runs in this environment
        table = twin("bench", "--quick", "--json", out)
    return table, json.loads(out.read_text())


def test_bench_quick_writes_every_figure(quick_bench):
    table, data = quick_bench
    assert "mj_inverse" in table and "mj_step implicitfast" in table, table
    bad = {k: data.get(k) for k in KEYS if not positive(data.get(k))}
    assert not bad, f"missing, null or non-positive figures: {bad}"
    assert data["unavailable"] == {}, data["unavailable"]
    runs = {(r["plant"], r["controller"]): r for r in data["runs"]}
    assert set(runs) == {(p, c) for p in ("analytic", "rapier") for c in ("ctc", "ga-ctc")}
    assert all(r["real_time_factor"] > 0 for r in runs.values()), runs
    assert all(t["met"] in (True, False) for t in data["targets"]), data["targets"]


def test_bench_quick_reports_pair_ratios_with_their_spread(quick_bench):
    table, data = quick_bench
    samples, repeats = data["config"]["samples"], data["config"]["runs"]
    assert set(data["comparisons"]) == set(COMPARED), data["comparisons"].keys()
    lines = table.splitlines()
    for key, label in COMPARED.items():
        c = data["comparisons"][key]
        assert c is not None, key
        for side in ("twin", "mujoco"):
            assert c[side]["samples"] == samples and positive(c[side]["cpu_us"]), (key, c)
        check_pair_ratio(c["ratio_cpu"], samples, key)
        check_pair_ratio(c["ratio_wall"], samples, key)
        # The table's row gives the median pair ratio and its interquartile range.
        row = next(line for line in lines if line.strip().startswith(label))
        assert speed_word(c["ratio_cpu"]["median"]) in row, row
        assert re.search(r"\[\d+\.\d\d, \d+\.\d\d\]", row), row
    for r in data["runs"]:
        where = f"run {r['plant']} + {r['controller']}"
        check_pair_ratio(r["ratio_cpu"], repeats, where)
        assert r["mj_steps"] == round(r["duration_s"] * 1000) and positive(r["mj_cpu_ms"]), r
