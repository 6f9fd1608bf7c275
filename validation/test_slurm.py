"""The Slurm batch script, for real: a single-node Slurm cluster (munged, slurmctld, slurmd started
by scripts/slurm-cluster.sh in a temporary directory) runs a small study as an array job with
deploy/slurm/study.sbatch as it is in the repository; `study merge` of the shards must give a
table byte-identical to the same study run unsharded.

The script takes its study file (`study.toml`) from the submission directory and `upsps-twin` from
PATH, and each task picks its shard from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT; the node
offers one CPU (the smallest a cluster has), and the test overrides only `--array` (three tasks)
on the sbatch command line. No Slurm means failure, never a skip: scripts/test-all.sh
installs it (Debian's slurm-wlm and munge) when missing.

A repository test (not part of `upsps-twin validate`): it needs root and this checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from paths import BIN

REPO = Path(__file__).resolve().parent.parent
CLUSTER = REPO / "scripts" / "slurm-cluster.sh"
SBATCH = REPO / "deploy" / "slurm" / "study.sbatch"
TASKS = 3
TIMEOUT_S = 180.0

# 6 short runs, every one completing: 3 platform-mass scales x 2 Coulomb levels.
STUDY = """name = "slurm-array"
seed = 7
controllers = ["ctc"]
plants = ["analytic"]

[scenario]
duration = 1.5

[[factors]]
key = "mismatch.platform_mass_scale"
grid = [1.0, 1.05, 1.1]

[[factors]]
key = "friction.coulomb"
grid = [0.0, 2.0]
"""


def run(cmd: list[str], env: dict[str, str], cwd: Path | None = None) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if r.returncode != 0:
        pytest.fail(f"`{' '.join(map(str, cmd))}` failed ({r.returncode}): {r.stdout.strip()} {r.stderr.strip()}")
    return r.stdout


def wait_for_job(job: str, env: dict[str, str], work: Path) -> None:
    """Polls squeue until the array has left the queue (no accounting here, so no sacct)."""
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        left = run(["squeue", "-h", "-j", job, "-o", "%i %T"], env)
        if not left.strip():
            return
        time.sleep(0.2)
    logs = "\n".join(f"--- {p.name}\n{p.read_text()}" for p in sorted(work.glob("slurm-*.out")))
    pytest.fail(f"array job {job} still queued after {TIMEOUT_S} s:\n{left}\n{logs}")


def test_study_array_on_a_real_slurm_cluster_merges_to_the_unsharded_table(tmp_path: Path):
    for tool in ("sbatch", "squeue", "slurmctld", "slurmd", "munged"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} not found: install Slurm (`bash scripts/slurm-cluster.sh install`, as root)")
    if not BIN.is_file():
        pytest.fail(f"{BIN}: no upsps-twin binary; build it (cargo build --release) or set UPSPS_BIN")

    work = tmp_path / "work"
    work.mkdir()
    (work / "study.toml").write_text(STUDY)
    bindir = tmp_path / "bin"
    bindir.mkdir()
    (bindir / "upsps-twin").symlink_to(BIN.resolve())
    cluster = tmp_path / "cluster"

    env = dict(os.environ)
    env["SLURM_CONF"] = str(cluster / "slurm.conf")
    env["PATH"] = f"{bindir}{os.pathsep}{env['PATH']}"
    for k in [k for k in env if k.startswith(("SLURM_", "SBATCH_")) and k != "SLURM_CONF"]:
        del env[k]  # a test run inside a Slurm job must not inherit that job's array

    started = subprocess.run(
        ["bash", str(CLUSTER), "start", str(cluster)],
        capture_output=True,
        text=True,
        env={**env, "UPSPS_SLURM_CPUS": "1"},
    )
    try:
        if started.returncode != 0:
            pytest.fail(f"the Slurm cluster did not start: {started.stderr.strip()}")
        cpus = run(["sinfo", "-h", "-o", "%c"], env).strip()
        assert cpus == "1", f"the test node should offer one CPU, offers {cpus}"
        out = run(
            [
                "sbatch",
                "--parsable",
                f"--array=0-{TASKS - 1}",
                f"--chdir={work}",
                str(SBATCH),
            ],
            env,
        )
        job = out.strip().split(";")[0]
        wait_for_job(job, env, work)
    finally:
        stopped = subprocess.run(["bash", str(CLUSTER), "stop", str(cluster)], capture_output=True, text=True)
    assert stopped.returncode == 0, f"the Slurm daemons did not stop cleanly: {stopped.stderr.strip()}"

    logs = {p.name: p.read_text() for p in sorted(work.glob("slurm-*.out"))}
    assert len(logs) == TASKS, f"expected {TASKS} task logs, found {sorted(logs)}"
    shards = sorted((work / "out").glob("shard-*"))
    assert [s.name for s in shards] == [f"shard-{i}" for i in range(TASKS)], f"shards: {shards}\n{logs}"
    for s in shards:
        assert (s / "results.csv").is_file(), f"{s}: no results.csv\n{logs}"
    # Each task ran its own slice, not the whole study.
    rows = [len((s / "results.csv").read_text().splitlines()) - 1 for s in shards]
    assert sum(rows) == 6 and max(rows) < 6, f"rows per shard: {rows}"

    run([str(BIN), "study", "merge", *map(str, shards), "--out", str(work / "merged")], env)
    run([str(BIN), "study", "--config", str(work / "study.toml"), "--out", str(work / "single")], env)
    merged = (work / "merged" / "results.csv").read_bytes()
    single = (work / "single" / "results.csv").read_bytes()
    assert merged == single, "the merged shards differ from the unsharded study"
    assert b"completed" in single.splitlines()[0]
