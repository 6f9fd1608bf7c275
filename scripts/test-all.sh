#!/usr/bin/env bash
# Every test of the project, from a fresh clone: the Rust tests (release profile: the rapier
# and closed-loop tests are slow in debug) and the Python validation (MuJoCo cross-check,
# Pinocchio and yourdfpy model checks, MCAP read-back, Rerun conversion, and the installed
# binary: `cargo install` from a copy of the repository, then `validate` and `bench --quick`
# without it; the Slurm batch script on a single-node cluster) in a virtual environment under
# target/venv. Slurm (Debian's slurm-wlm and munge) is installed when missing, which needs root.
# Fails if any step fails; no check skips (a skipped test fails the run).
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${UPSPS_VENV:-target/venv}
REQ=validation/requirements.txt
if [ ! -x "$VENV/bin/python" ] || ! cmp -s "$REQ" "$VENV/.requirements.txt"; then
  echo "==> creating the Python environment in $VENV"
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --upgrade pip
  "$VENV/bin/pip" install --quiet -r "$REQ"
  cp "$REQ" "$VENV/.requirements.txt"
fi
"$VENV/bin/python" -c "import mujoco, pinocchio; print('mujoco', mujoco.__version__, 'pinocchio', pinocchio.__version__)"

echo "==> Slurm, for validation/test_slurm.py"
bash scripts/slurm-cluster.sh install
command -v sbatch

echo "==> cargo build --release"
cargo build --release --all-targets --locked

echo "==> cargo test --release"
cargo test --release --locked

echo "==> python validation"
export UPSPS_BIN="$PWD/target/release/upsps-twin"
"$VENV/bin/python" -m pytest -q validation
