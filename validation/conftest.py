"""Shared setup of the MuJoCo cross-check (issue 4). Inputs come from environment variables so
that `upsps-twin validate` can point the same tests at a user's robot; each defaults to the
repository's own file:

- UPSPS_BIN     the upsps-twin binary (target/release/upsps-twin, built by scripts/test-all.sh)
- UPSPS_ROBOT   the robot parameters (models/robot.toml)
- UPSPS_MJCF    the MJCF generated from them (models/upsps.xml)
- UPSPS_URDF    the URDF generated from them (models/upsps.urdf)
- UPSPS_REPORT  where the report goes (target/validation/report.json)

MuJoCo is not optional: if it cannot be imported the session fails (never skips).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

try:
    import mujoco  # noqa: F401
except ImportError as e:  # a missing MuJoCo must fail the run, not skip the checks
    raise ImportError(
        f"the MuJoCo cross-check needs the `mujoco` package ({e}); install validation/requirements.txt "
        "(bash scripts/test-all.sh does) and run pytest with that environment's python"
    ) from e

from report import REPORT
from robot import Robot

REPO = Path(__file__).resolve().parent.parent


def _path(var: str, default: Path) -> Path:
    v = os.environ.get(var)
    return Path(v) if v else default


BIN = _path("UPSPS_BIN", REPO / "target/release/upsps-twin")
ROBOT = _path("UPSPS_ROBOT", REPO / "models/robot.toml")
MJCF = _path("UPSPS_MJCF", REPO / "models/upsps.xml")
URDF = _path("UPSPS_URDF", REPO / "models/upsps.urdf")
REPORT_PATH = _path("UPSPS_REPORT", REPO / "target/validation/report.json")
OPEN_LOOP_SCENARIO = REPO / "models/scenarios/open_loop.toml"


class Twin:
    """Runs the upsps-twin binary on the session's robot file."""

    def __init__(self, binary: Path, robot: Path):
        if not binary.is_file():
            pytest.fail(f"{binary}: no upsps-twin binary; build it (cargo build --release) or set UPSPS_BIN")
        self.binary, self.robot = binary, robot

    def __call__(self, *args: str) -> str:
        cmd = [str(self.binary), "--robot", str(self.robot), *map(str, args)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            pytest.fail(f"`{' '.join(cmd)}` failed ({r.returncode}): {r.stderr.strip()}")
        return r.stdout


@pytest.fixture(scope="session")
def twin() -> Twin:
    return Twin(BIN, ROBOT)


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot.load(ROBOT)


@pytest.fixture(scope="session")
def mjcf_path() -> Path:
    if not MJCF.is_file():
        pytest.fail(f"{MJCF}: no MJCF; run `upsps-twin models` or set UPSPS_MJCF")
    return MJCF


def pytest_sessionstart(session):
    REPORT.inputs.update(
        {"binary": str(BIN), "robot": str(ROBOT), "mjcf": str(MJCF), "urdf": str(URDF), "mujoco": mujoco.__version__}
    )


def pytest_sessionfinish(session, exitstatus):
    REPORT.write(REPORT_PATH)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    tr = terminalreporter
    tr.section("upsps-twin validation figures")
    for line in REPORT.lines():
        tr.write_line(line)
    tr.write_line(f"report: {REPORT_PATH}")
