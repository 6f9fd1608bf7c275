#!/usr/bin/env bash
# A throw-away single-node Slurm cluster, for testing the batch scripts in deploy/slurm/.
#
#   scripts/slurm-cluster.sh install      # Debian's slurm-wlm and munge, when sbatch is missing (root)
#   scripts/slurm-cluster.sh start DIR    # munged, slurmctld, slurmd as root; config, state, logs in DIR
#                                         # (the node offers UPSPS_SLURM_CPUS CPUs, default all)
#   scripts/slurm-cluster.sh stop DIR     # stops the three daemons by the pids recorded in DIR
#
# `start` prints `SLURM_CONF=DIR/slurm.conf`: the clients (sbatch, squeue) need it in their
# environment. Everything lives in DIR (own munge key and socket, random ports), so it touches no
# system configuration and two clusters on one machine do not meet. It fails loudly, with the
# daemons' logs, when the node does not come up.
set -euo pipefail

die() { echo "slurm-cluster: $*" >&2; exit 1; }

install() {
  if command -v sbatch >/dev/null && command -v slurmctld >/dev/null && command -v munged >/dev/null; then
    return 0
  fi
  [ "$(id -u)" = 0 ] || die "slurm-wlm and munge are missing and installing them needs root"
  export DEBIAN_FRONTEND=noninteractive
  # The package lists may be stale or absent on a fresh machine: refresh them only if needed.
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null \
    || { apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; } \
    || die "apt-get could not install slurm-wlm and munge"
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

start() {
  local dir=$1
  [ "$(id -u)" = 0 ] || die "the daemons run as root here (SlurmUser=root)"
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  chmod 700 "$dir"
  mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
  chmod 700 "$dir/munge"
  local host cpus ctld_port d_port
  host=$(hostname -s)
  cpus=${UPSPS_SLURM_CPUS:-$(nproc)}
  ctld_port=$(free_port)
  d_port=$(free_port)
  [ "$ctld_port" != "$d_port" ] || d_port=$(free_port)

  head -c 1024 /dev/urandom >"$dir/munge/munge.key"
  chmod 400 "$dir/munge/munge.key"
  cat >"$dir/slurm.conf" <<EOF
ClusterName=upsps-test
SlurmctldHost=$host
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$dir/slurm.conf

  # Foreground daemons started in the background, so their pids are known exactly.
  munged -F --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
    --seed-file="$dir/munge/munged.seed" >"$dir/munged.out" 2>&1 &
  echo $! >"$dir/munged.daemon-pid"
  wait_for "munged socket" test -S "$dir/munge/munge.socket"
  slurmctld -D -i -f "$dir/slurm.conf" >"$dir/slurmctld.out" 2>&1 &
  echo $! >"$dir/slurmctld.daemon-pid"
  slurmd -D -f "$dir/slurm.conf" -N "$host" >"$dir/slurmd.out" 2>&1 &
  echo $! >"$dir/slurmd.daemon-pid"
  wait_for "node $host idle" node_idle "$host"
  echo "SLURM_CONF=$dir/slurm.conf"
}

node_idle() {
  sinfo -h -n "$1" -o %T 2>/dev/null | grep -qx idle
}

wait_for() {
  local what=$1
  shift
  for _ in $(seq 1 150); do
    if "$@"; then return 0; fi
    for d in munged slurmctld slurmd; do
      local f="$dir/$d.daemon-pid"
      if [ -f "$f" ] && ! kill -0 "$(cat "$f")" 2>/dev/null; then
        logs
        die "$d exited while waiting for $what (logs above)"
      fi
    done
    sleep 0.1
  done
  logs
  die "timed out after 15 s waiting for $what (logs above)"
}

logs() {
  for f in "$dir"/*.out "$dir"/*.log "$dir"/munge/munged.log; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
  done
  return 0
}

stop() {
  local dir=$1 status=0
  for d in slurmd slurmctld munged; do
    local f="$dir/$d.daemon-pid"
    [ -f "$f" ] || continue
    local pid
    pid=$(cat "$f")
    if kill -0 "$pid" 2>/dev/null; then
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      if kill -0 "$pid" 2>/dev/null; then
        kill -9 "$pid" 2>/dev/null || true
        echo "slurm-cluster: $d (pid $pid) needed SIGKILL" >&2
        status=1
      fi
    fi
    rm -f "$f"
  done
  return $status
}

case "${1:-}" in
  install) install ;;
  start) [ $# = 2 ] || die "usage: $0 start DIR"; install; dir=$2; start "$2" ;;
  stop) [ $# = 2 ] || die "usage: $0 stop DIR"; stop "$2" ;;
  *) die "usage: $0 install | start DIR | stop DIR" ;;
esac
