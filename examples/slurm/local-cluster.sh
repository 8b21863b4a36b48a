#!/usr/bin/env bash
# A one-node SLURM cluster in a temporary folder, for trying the job scripts beside this file
# (and for CI, which runs tests/slurm.rs against it). Not for production: no accounting, no
# cgroups, every daemon as root.
#
#   eval "$(examples/slurm/local-cluster.sh start)"   # starts munged, slurmctld, slurmd
#   sbatch --array=1-4 examples/slurm/sweep.sbatch    # ... use it ...
#   examples/slurm/local-cluster.sh stop "$GRIDMAP_SLURM_DIR"
#
# `start` needs root and Debian's `slurm-wlm` and `munge` packages. It makes the folder
# (mktemp, or the one given as a second argument), writes slurm.conf and a munge key into it,
# starts the three daemons with their PID files, sockets, spool and logs inside it, waits until
# `sinfo` shows the node idle, and prints the two `export` lines the clients need (SLURM_CONF
# points sbatch, sinfo, ... at this cluster; GRIDMAP_SLURM_DIR is the folder) and, as a
# comment, how to stop it. Its own munged listens on a socket in the folder, so a munge
# service of the system, if any, is left alone.
#
# `stop DIR` ends exactly the daemons that `start DIR` recorded, by their PIDs (each checked
# to be a process started with this folder's files, so a PID reused by another program is
# never signalled), waits until they are gone and removes the folder.
#
# Ports: SLURMCTLD_PORT (6817) and SLURMD_PORT (6818) may be set to run beside another cluster.
set -euo pipefail

usage() {
  echo "usage: $0 start [DIR] | stop DIR" >&2
  exit 2
}

# Exits with a one-line error and the last lines of the logs, after stopping what started.
fail() {
  echo "local-cluster: error: $1" >&2
  for log in "$dir"/log/*.log; do
    [ -f "$log" ] && { echo "--- $log" >&2; tail -n 15 "$log" >&2; }
  done
  stop_daemons "$dir" >&2 || true
  exit 1
}

# The PID in FILE, if that process is alive and was started with a path inside DIR.
our_pid() {
  local file=$1 dir=$2 pid
  [ -f "$file" ] || return 1
  pid=$(tr -dc '0-9' <"$file")
  [ -n "$pid" ] && [ -r "/proc/$pid/cmdline" ] || return 1
  tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF -- "$dir/" || return 1
  echo "$pid"
}

stop_daemons() {
  local dir=$1 name pid left
  # slurmd first, so that no node outlives its controller; munged last, as both use it.
  for name in slurmd slurmctld munged; do
    pid=$(our_pid "$dir/run/$name.pid" "$dir") || continue
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 1 100); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
      echo "local-cluster: $name (pid $pid) ignored TERM for 10 s; sending KILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    echo "local-cluster: stopped $name (pid $pid)" >&2
  done
  left=""
  for name in slurmd slurmctld munged; do
    pid=$(our_pid "$dir/run/$name.pid" "$dir") && left="$left $name:$pid"
  done
  [ -z "$left" ] || { echo "local-cluster: still running:$left" >&2; return 1; }
}

write_conf() {
  local node=$1 cpus=$2
  cat >"$dir/slurm.conf" <<EOF
# Written by examples/slurm/local-cluster.sh: one node, this machine.
ClusterName=gridmap-local
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=${SLURMCTLD_PORT:-6817}
SlurmdPort=${SLURMD_PORT:-6818}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munged() {
  install -d -o munge -g munge -m 0755 "$dir/munge"
  # 1024 random bytes, the size mungekey makes by default.
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
  chown munge:munge "$dir/munge/munge.key"
  chmod 0400 "$dir/munge/munge.key"
  # munged keeps its PID file where it may write; it is copied beside the others below.
  runuser -u munge -- munged \
    --socket="$dir/munge/munge.socket" \
    --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" \
    --log-file="$dir/munge/munged.log" \
    --seed-file="$dir/munge/munged.seed" ||
    fail "munged did not start (see $dir/munge/munged.log)"
  for _ in $(seq 1 50); do
    [ -S "$dir/munge/munge.socket" ] && [ -s "$dir/munge/munged.pid" ] && break
    sleep 0.1
  done
  cp "$dir/munge/munged.pid" "$dir/run/munged.pid" || fail "munged wrote no PID file"
}

# Waits until sinfo shows the node idle (slurmd has registered).
wait_idle() {
  local state=""
  for _ in $(seq 1 100); do
    state=$(SLURM_CONF="$dir/slurm.conf" sinfo -h -N -o %T 2>/dev/null || true)
    [ "$state" = idle ] && return 0
    sleep 0.5
  done
  fail "the node is not idle after 50 s (sinfo says '${state:-nothing}')"
}

start() {
  [ "$(id -u)" -eq 0 ] || { echo "local-cluster: error: start needs root (slurmd runs jobs as their users)" >&2; exit 1; }
  for tool in munged slurmctld slurmd sinfo runuser; do
    command -v "$tool" >/dev/null || {
      echo "local-cluster: error: $tool not found (apt-get install slurm-wlm munge)" >&2
      exit 1
    }
  done
  dir=${1:-$(mktemp -d /tmp/gridmap-slurm.XXXXXX)}
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  chmod 0755 "$dir"
  mkdir -p "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
  local node
  node=$(hostname -s)
  write_conf "$node" "$(nproc)"
  start_munged
  slurmctld -f "$dir/slurm.conf" || fail "slurmctld did not start"
  slurmd -f "$dir/slurm.conf" || fail "slurmd did not start"
  wait_idle
  echo "export SLURM_CONF=$dir/slurm.conf"
  echo "export GRIDMAP_SLURM_DIR=$dir"
  echo "# one-node cluster '$node' ($(nproc) CPUs) is up; stop it with: $0 stop $dir"
}

case "${1:-}" in
  start)
    shift
    [ $# -le 1 ] || usage
    start "$@"
    ;;
  stop)
    [ $# -eq 2 ] || usage
    dir=$(cd "$2" && pwd)
    [ -f "$dir/slurm.conf" ] || { echo "local-cluster: error: $dir holds no slurm.conf of ours" >&2; exit 1; }
    stop_daemons "$dir"
    rm -rf "$dir"
    ;;
  *) usage ;;
esac
