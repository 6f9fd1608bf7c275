"""The validation report: every figure with its bound, written to target/validation/report.json
(or $UPSPS_REPORT) at the end of the session and printed as tables in the terminal summary.

The report's top level maps each figure's key to its value (e.g.
`inverse_dynamics_exact_max_rel_error`), so that CI can read a number with one lookup;
`checks` holds value, bound, unit, pass/fail and a description for each; `tables` the
per-axis and per-term tables.
"""

from __future__ import annotations

import json
import math
from pathlib import Path


class Report:
    def __init__(self) -> None:
        self.checks: dict[str, dict] = {}
        self.tables: dict[str, dict] = {}
        self.inputs: dict[str, str] = {}

    def figure(self, key: str, value: float, bound: float | None, unit: str = "", what: str = "") -> bool:
        """Records a figure; returns whether it is within its bound (True when it has none)."""
        value = float(value)
        ok = bound is None or (math.isfinite(value) and value < bound)
        self.checks[key] = {"value": value, "bound": bound, "unit": unit, "passed": ok, "what": what}
        return ok

    def table(self, name: str, header: list[str], rows: list[list]) -> None:
        self.tables[name] = {"header": header, "rows": rows}

    def as_dict(self) -> dict:
        out: dict = {k: v["value"] for k, v in self.checks.items()}
        out["checks"] = self.checks
        out["tables"] = self.tables
        out["inputs"] = self.inputs
        return out

    def write(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.as_dict(), indent=2, default=_json_default) + "\n")

    def lines(self) -> list[str]:
        out = []
        if self.checks:
            out.append(f"{'figure':<52} {'value':>12} {'bound':>10}  ok")
            for k, c in self.checks.items():
                b = "info" if c["bound"] is None else f"{c['bound']:.1e}"
                out.append(f"{k:<52} {c['value']:>12.3e} {b:>10}  {'yes' if c['passed'] else 'NO'}")
        for name, t in self.tables.items():
            out.append("")
            out.append(name)
            out.append("  ".join(f"{h:>12}" for h in t["header"]))
            for row in t["rows"]:
                out.append("  ".join(f"{v:>12.3e}" if isinstance(v, float) else f"{v!s:>12}" for v in row))
        return out


def _json_default(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)


REPORT = Report()
