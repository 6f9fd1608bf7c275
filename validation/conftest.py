"""Shared setup of the MuJoCo cross-check (docs/validation.md). Inputs come from environment variables
(paths.py), so that `upsps-twin validate` can point the same tests at a user's robot.

MuJoCo is not optional: if it cannot be imported the session fails. No check may skip: a
skipped (or xfailed) test fails the session, so "passed" means every check ran and passed.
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

from paths import BIN, MJCF, REPORT_PATH, ROBOT, URDF
from report import REPORT
from robot import Robot

SKIPPED: list[str] = []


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


def pytest_runtest_logreport(report):
    if report.skipped:
        SKIPPED.append(report.nodeid)


def pytest_collectreport(report):
    if report.skipped:
        SKIPPED.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    REPORT.write(REPORT_PATH)
    if SKIPPED and session.exitstatus == 0:
        session.exitstatus = 1


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    tr = terminalreporter
    tr.section("upsps-twin validation figures")
    for line in REPORT.lines():
        tr.write_line(line)
    # `upsps-twin validate` stages the report and moves it: it names the final path.
    tr.write_line(f"report: {os.environ.get('UPSPS_REPORT_NAME', REPORT_PATH)}")
    if SKIPPED:
        tr.write_line(f"FAILED: {len(SKIPPED)} skipped check(s) (none may skip): {', '.join(SKIPPED)}", red=True)
