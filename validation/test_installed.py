"""The installed binary needs no source tree: `cargo install` from a copy of this repository,
the copy removed, then the installed `upsps-twin validate` and `upsps-twin bench --quick` run
from an empty directory with this environment as UPSPS_VENV, and pass (every check ran: none
skipped, none unavailable).

Cheap on the warm release build: the install uses this repository's target directory, so only
the binary crate is compiled again, from the copy (its sources are touched for that): whatever
path it bakes in is the copy's, which is gone when it runs. The library is reused as built here,
so the installed binary, debug information stripped, must not hold the path of this repository
(or of the copy) at all.

A repository test (not part of `upsps-twin validate`): it needs cargo and this checkout.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from report import REPORT

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix).absolute()  # the environment running these tests


def repository_files() -> list[Path]:
    """The checkout's files as a clone would have them (tracked or new, not ignored); outside
    git, every file but target/ and .git/."""
    git = shutil.which("git")
    r = None
    if git is not None:
        r = subprocess.run(
            [git, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=REPO,
            capture_output=True,
            text=True,
        )
    if r is not None and r.returncode == 0:
        return [Path(p) for p in r.stdout.split("\0") if p and (REPO / p).is_file()]
    skip = {"target", ".git"}
    return [
        p.relative_to(REPO)
        for p in REPO.rglob("*")
        if p.is_file() and p.relative_to(REPO).parts[0] not in skip and "__pycache__" not in p.parts
    ]


def clean_env(**extra: str) -> dict:
    """This process's environment without the inputs of the validation (cargo's settings stay:
    the install must see those of the warm build)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("UPSPS_")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    cargo = shutil.which("cargo")
    if cargo is None or not (REPO / "Cargo.toml").is_file():
        pytest.fail(f"needs cargo and the repository (cargo: {cargo}, repository: {REPO})")
    meta = subprocess.run(
        [cargo, "metadata", "--format-version", "1", "--no-deps", "--offline"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    target = json.loads(meta.stdout)["target_directory"]
    base = tmp_path_factory.mktemp("installed")
    copy, root = base / "source-copy", base / "root"
    for rel in repository_files():
        (copy / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, copy / rel)  # modification times kept: the library stays fresh
    now = time.time()
    for f in (copy / "src/bin").rglob("*"):
        os.utime(f, (now, now))  # ... and the binary is compiled from the copy
    t0 = time.monotonic()
    r = subprocess.run(
        [cargo, "install", "--path", str(copy), "--root", str(root), "--locked", "--offline", "--target-dir", target],
        capture_output=True,
        text=True,
        env=clean_env(),
    )
    if r.returncode != 0:
        pytest.fail(f"cargo install failed ({r.returncode}):\n{r.stderr}")
    REPORT.figure("installed_build_s", time.monotonic() - t0, None, "s", "cargo install on the warm release build")
    shutil.rmtree(copy)
    binary = root / "bin" / "upsps-twin"
    assert binary.is_file(), r.stderr
    empty = base / "empty"
    empty.mkdir()
    return {"binary": binary, "copy": copy, "empty": empty, "base": base}


def run(inst, *args, **env):
    return subprocess.run(
        [str(inst["binary"]), *map(str, args)],
        cwd=inst["empty"],
        capture_output=True,
        text=True,
        env=clean_env(**env),
        timeout=900,
    )


def test_installed_validate_passes_from_an_empty_directory(installed):
    report = installed["base"] / "validate.json"
    r = run(installed, "validate", "--report", report, UPSPS_VENV=str(VENV))
    assert r.returncode == 0, f"installed `validate` failed ({r.returncode}):\n{r.stdout[-4000:]}\n{r.stderr}"
    assert "validation passed" in r.stdout, r.stdout[-2000:]
    summary = r.stdout.strip().splitlines()[-2]  # pytest's "N passed in T s"; then our line
    m = re.fullmatch(r"(\d+) passed(, \d+ warnings?)? in [\d.]+s( \(.*\))?", summary)
    assert m and int(m.group(1)) >= 20, f"not every check passed, or some did not run: {summary!r}"
    data = json.loads(report.read_text())
    failed = [k for k, c in data["checks"].items() if not c["passed"]]
    assert not failed, failed
    for key in [
        "mjcf_connect_residual_assembled",
        "inverse_dynamics_exact_max_rel_error",
        "forward_open_loop_fast_analytic_mujoco_max_abs_z",
        "pinocchio_mjcf_fk_max_abs_error",
        "pinocchio_urdf_fk_max_abs_error",
    ]:
        assert key in data["checks"], f"{key} missing: that check did not run"
    # Its inputs were the installed binary and models it wrote itself, outside this repository.
    assert Path(data["inputs"]["binary"]) == installed["binary"]
    for k in ("robot", "mjcf", "urdf"):
        assert not Path(data["inputs"][k]).is_relative_to(REPO), data["inputs"]
    assert list(installed["empty"].iterdir()) == [], "validate wrote into the current directory"


def test_installed_bench_quick_runs_both_sides_from_an_empty_directory(installed):
    out = installed["base"] / "bench.json"
    r = run(installed, "bench", "--quick", "--json", out, UPSPS_VENV=str(VENV))
    assert r.returncode == 0, f"installed `bench --quick` failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr}"
    data = json.loads(out.read_text())
    assert data["unavailable"] == {}, data["unavailable"]
    assert isinstance(data.get("mj_inverse_us"), (int, float)) and data["mj_inverse_us"] > 0, data.get("mj_inverse_us")
    assert list(installed["empty"].iterdir()) == [], "bench wrote into the current directory"


def test_installed_without_a_venv_says_how_to_make_one(installed):
    r = run(installed, "validate")
    assert r.returncode == 1 and r.stdout == "", (r.returncode, r.stdout)
    err = r.stderr.strip()
    assert "\n" not in err and "--print-requirements" in err and "UPSPS_VENV" in err, err
    r = run(installed, "validate", "--print-requirements")
    assert r.returncode == 0 and r.stdout == (REPO / "validation/requirements.txt").read_text(), r.stdout


def test_installed_binary_holds_no_source_path(installed):
    strip = shutil.which("strip")
    assert strip, "needs `strip` (binutils) to drop the debug information, which names the sources"
    stripped = installed["base"] / "stripped"
    subprocess.run([strip, "-o", str(stripped), str(installed["binary"])], check=True)
    data = stripped.read_bytes()
    for path in (REPO, installed["copy"]):
        assert str(path).encode() not in data, f"the installed binary holds {path}"
    stripped.unlink()
    # The command line's sources do not ask cargo where they are.
    for f in (REPO / "src/bin").rglob("*.rs"):
        assert "CARGO_MANIFEST_DIR" not in f.read_text(), f
