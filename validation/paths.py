"""Inputs of the validation, from environment variables so that `upsps-twin validate` can point
the same tests at a user's robot; each defaults to the repository's own file:

- UPSPS_BIN        the upsps-twin binary (target/release/upsps-twin, built by scripts/test-all.sh)
- UPSPS_ROBOT      the robot parameters (models/robot.toml)
- UPSPS_MJCF       the MJCF generated from them (models/upsps.xml)
- UPSPS_URDF       the URDF generated from them (models/upsps.urdf)
- UPSPS_SCENARIOS  the directory of the open-loop scenarios (models/scenarios)
- UPSPS_REPORT     where the report goes (target/validation/report.json)

`upsps-twin validate` sets every one of them (to files it writes into a temporary directory).
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _path(var: str, default: Path) -> Path:
    v = os.environ.get(var)
    return Path(v) if v else default


BIN = _path("UPSPS_BIN", REPO / "target/release/upsps-twin")
ROBOT = _path("UPSPS_ROBOT", REPO / "models/robot.toml")
MJCF = _path("UPSPS_MJCF", REPO / "models/upsps.xml")
URDF = _path("UPSPS_URDF", REPO / "models/upsps.urdf")
SCENARIOS = _path("UPSPS_SCENARIOS", REPO / "models/scenarios")
REPORT_PATH = _path("UPSPS_REPORT", REPO / "target/validation/report.json")
# The open-loop scenarios of the forward-agreement check (part of the validation, not the robot).
OPEN_LOOP_SCENARIO = SCENARIOS / "open_loop.toml"
OPEN_LOOP_FAST_SCENARIO = SCENARIOS / "open_loop_fast.toml"
