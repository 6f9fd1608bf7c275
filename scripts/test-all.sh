#!/usr/bin/env bash
# Every test of the project, from a fresh clone: the Rust tests (release profile: the rapier
# and closed-loop tests are slow in debug) and the Python validation (MuJoCo cross-check,
# MCAP read-back, Rerun conversion) in a virtual environment under target/venv.
# Fails if any step fails; the MuJoCo checks never skip.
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
"$VENV/bin/python" -c "import mujoco; print('mujoco', mujoco.__version__)"

echo "==> cargo build --release"
cargo build --release --all-targets --locked

echo "==> cargo test --release"
cargo test --release --locked

echo "==> python validation"
export UPSPS_BIN="$PWD/target/release/upsps-twin"
"$VENV/bin/python" -m pytest -q validation
