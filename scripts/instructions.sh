#!/usr/bin/env bash
# Instructions per call (valgrind --tool=callgrind), the load-independent complement of
# `upsps-twin bench`: the analytic model vs mj_inverse, one plant period vs mj_step (RK4 and
# implicitfast), a CTC step; the table "Instruction counts" of docs/performance.md. Counts only
# the workload loops (--toggle-collect), divided by the number of calls; the whole-run row
# counts the whole process, start-up included. Needs valgrind, a C compiler and the tests'
# Python environment (MuJoCo).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${UPSPS_VENV:-target/venv}
[ -x "$VENV/bin/python" ] || { echo "$VENV/bin/python: no Python environment; run scripts/test-all.sh or set UPSPS_VENV" >&2; exit 1; }
# Absolute: the MuJoCo reference below runs from validation/.
PY="$(cd "$VENV" && pwd)/bin/python"
command -v valgrind >/dev/null || { echo "valgrind not found" >&2; exit 1; }

MJ=$("$PY" -c "import mujoco, pathlib; print(pathlib.Path(mujoco.__file__).parent)")
LIB=$(ls "$MJ"/libmujoco.so* | head -1)
mkdir -p target/instructions
cc -O2 validation/mj_instructions.c -I"$MJ/include" "$LIB" -Wl,-rpath,"$MJ" -o target/instructions/mj_instructions
cargo build --release --quiet --example bench_instructions --example profile_step
TAU=$(cd validation && "$PY" -c "
import numpy as np
from mjchain import ClosedChain
c = ClosedChain('../models/upsps.xml')
print(*c.inverse_dynamics(np.array([0.313, 0, 0, np.radians(-10.0)]), np.zeros(4), np.zeros(4)))")

# count PATTERN N CMD... : instructions per call
count() {
  local pat=$1 n=$2; shift 2
  local ir
  local toggle=(--toggle-collect="$pat")
  [ "$pat" = all ] && toggle=()
  ir=$(valgrind --tool=callgrind "${toggle[@]}" --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null \
       | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
  echo $(( ir / n ))
}
row() { printf '%-34s %12s\n' "$1" "$2"; }
row "workload" "instr/call"
row "model M,C,G,J (evaluate)" "$(count '*workload_*' 20000 target/release/examples/bench_instructions eval 20000)"
row "mj_inverse" "$(count 'workload_*' 2000 target/instructions/mj_instructions models/upsps.xml inverse 2000 $TAU)"
row "analytic period (RK4 x1)" "$(count '*workload_*' 5000 target/release/examples/bench_instructions analytic 5000)"
row "mj_step RK4" "$(count 'workload_*' 1000 target/instructions/mj_instructions models/upsps.xml rk4 1000 $TAU)"
row "mj_step implicitfast" "$(count 'workload_*' 2000 target/instructions/mj_instructions models/upsps.xml implicitfast 2000 $TAU)"
row "rapier period (default)" "$(count '*workload_*' 1000 target/release/examples/bench_instructions rapier 1000)"
row "rapier period (multibody 1x3x2)" "$(count '*workload_*' 1000 target/release/examples/bench_instructions rapier-multibody 1000)"
row "CTC step" "$(count '*workload_*' 10000 target/release/examples/bench_instructions ctc 10000)"
row "10-s CTC run, analytic (process)" "$(count all 1 target/release/examples/profile_step run)"
