"""MuJoCo timings on the generated MJCF, on their own (not a test; `upsps-twin bench` puts them
beside the twin's).

    python validation/mj_bench.py [--model models/upsps.xml] [--repeats 15] [--calls 5000]

Prints JSON with the median wall and CPU microseconds per call of mj_inverse (equality
constraints on, at the assembled pose) and of mj_step with RK4 and with implicitfast (1 ms, the
forces that hold the robot still), through bench_mujoco.py's C loop (no Python per call), and
mj_step through mujoco.rollout for reference.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_mujoco import Bench, c_loop_library  # noqa: E402


def median_us(samples: list[dict], key: str) -> float:
    return statistics.median(s[key] / s["calls"] for s in samples) * 1e6


def main() -> None:
    default = Path(__file__).resolve().parent.parent / "models/upsps.xml"
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, default=default)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000, help="calls per timing sample")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        lib = c_loop_library(Path(tmp))
        if lib is None:
            raise SystemExit("no C compiler (cc, gcc or clang) or no libmujoco.so")
        bench = Bench(args.model, lib)
        result = {"model": str(args.model), **bench.info(), "repeats": args.repeats}
        for what in ("inverse", "rk4", "implicitfast"):
            samples = [bench.time(what, args.calls) for _ in range(args.repeats + 1)][1:]  # 1 warm-up
            key = "mj_inverse" if what == "inverse" else f"mj_step_{what}"
            result[key] = {
                "wall_us": median_us(samples, "wall_s"),
                "cpu_us": median_us(samples, "cpu_s"),
                "calls_per_sample": args.calls,
            }
            if what != "inverse":
                rolls = [bench.time_rollout(what, args.calls) for _ in range(args.repeats + 1)][1:]
                result[key]["rollout_wall_us"] = median_us(rolls, "wall_s")
        bench.rollout.close()
    del result["ready"]
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
