#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for tests: munged, slurmctld and
# slurmd with their configuration, state, logs, pid files and munge socket
# all inside DIR, so nothing under /etc, /run or /var is read or written and
# no system munged or Slurm is needed.
#
#   cluster.sh start DIR   start the daemons; wait (30 s at most) until the
#                          node is idle; write DIR/env, which sets SLURM_CONF
#   cluster.sh stop DIR    cancel the cluster's jobs, stop the daemons
#
# Run as root (the daemons and the jobs run as root; no systemd, no cgroups).
# start exits 77 when the daemons cannot run here (Slurm or munge missing,
# or a daemon that does not come up), printing the daemon's own error on
# stderr, and 1 on any other failure.
set -u

usage() {
  echo "usage: $0 start|stop DIR" >&2
  exit 2
}
[ $# -eq 2 ] || usage
action=$1
dir=$2
case $action in start | stop) ;; *) usage ;; esac

conf=$dir/slurm.conf
export SLURM_CONF=$conf
munge_socket=$dir/munge/munge.socket

# A failed start stops what it started.
cannot_run() { # the daemons cannot run on this machine: the test skips
  echo "cluster.sh: $*" >&2
  [ "$action" = start ] && stop
  exit 77
}
fail() {
  echo "cluster.sh: $*" >&2
  [ "$action" = start ] && stop
  exit 1
}

# The pid in FILE, if that process is still the daemon NAME started for this
# DIR (a pid file left by a crashed run may name a recycled pid).
live_pid() { # file name
  local pid
  [ -s "$1" ] || return 1
  pid=$(tr -dc 0-9 < "$1")
  [ -n "$pid" ] && [ -r "/proc/$pid/cmdline" ] || return 1
  tr '\0' ' ' < "/proc/$pid/cmdline" | grep -qF -- "$2" || return 1
  tr '\0' ' ' < "/proc/$pid/cmdline" | grep -qF -- "$dir" || return 1
  echo "$pid"
}

# A daemon that has exited stays a zombie until init reaps it, which may
# take seconds.
running() { # pid
  [ -r "/proc/$1/stat" ] && [ "$(sed 's/.*) //; s/ .*//' "/proc/$1/stat" 2> /dev/null)" != Z ]
}

stop_daemon() { # pid-file name
  local pid
  pid=$(live_pid "$1" "$2") || return 0
  kill "$pid" 2> /dev/null
  for _ in $(seq 1 50); do # 5 s, then SIGKILL
    running "$pid" || return 0
    sleep 0.1
  done
  kill -9 "$pid" 2> /dev/null
}

stop() {
  local ids
  if live_pid "$dir/slurmctld.pid" slurmctld > /dev/null; then
    # Batch steps outlive slurmd: cancel them while the controller runs.
    ids=$(squeue -h -o %A 2> /dev/null)
    if [ -n "$ids" ]; then
      # shellcheck disable=SC2086 # one job id a word
      scancel $ids 2> /dev/null
      for _ in $(seq 1 100); do
        [ -z "$(squeue -h -o %A 2> /dev/null)" ] && break
        sleep 0.1
      done
    fi
  fi
  stop_daemon "$dir/slurmd.pid" slurmd
  stop_daemon "$dir/slurmctld.pid" slurmctld
  stop_daemon "$dir/munge/munged.pid" munged
}

if [ "$action" = stop ]; then
  stop
  exit 0
fi

# --- start -------------------------------------------------------------------
for tool in munged mungekey slurmctld slurmd sinfo sbatch squeue scontrol scancel; do
  command -v "$tool" > /dev/null ||
    cannot_run "$tool is not installed (Debian: apt-get install slurm-wlm munge)"
done
[ "$(id -u)" -eq 0 ] || cannot_run "the daemons must run as root (uid $(id -u))"
mkdir -p "$dir" || fail "cannot create $dir"
dir=$(cd "$dir" && pwd) || fail "cannot enter $dir"
conf=$dir/slurm.conf
export SLURM_CONF=$conf
munge_socket=$dir/munge/munge.socket
stop # the daemons of a previous run in this DIR, if it crashed

# munged checks that its key is private and its socket's directory is not
# writable by others.
mkdir -p "$dir/munge/key" "$dir/state" "$dir/spool" || fail "cannot write in $dir"
chmod 755 "$dir" "$dir/munge"
chmod 700 "$dir/munge/key"
rm -f "$munge_socket" "$munge_socket.lock"
if [ ! -s "$dir/munge/key/munge.key" ]; then
  mungekey --create --keyfile="$dir/munge/key/munge.key" 2> "$dir/mungekey.err" ||
    cannot_run "mungekey failed: $(cat "$dir/mungekey.err")"
fi
if ! munged --force --socket="$munge_socket" --pid-file="$dir/munge/munged.pid" \
  --key-file="$dir/munge/key/munge.key" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed" 2> "$dir/munged.err"; then
  cannot_run "munged did not start: $(cat "$dir/munged.err") $(grep -i error "$dir/munge/munged.log" | tail -3)"
fi

# Ports away from the defaults, and past any a crashed run still holds.
port_in_use() { (exec 3<> "/dev/tcp/127.0.0.1/$1") 2> /dev/null; }
ctld_port=16817
while port_in_use "$ctld_port" || port_in_use $((ctld_port + 1)); do
  ctld_port=$((ctld_port + 2))
  [ "$ctld_port" -lt 16917 ] || fail "no free port pair in 16817-16917"
done

node=$(hostname -s)
# At least 4 CPUs, whatever this machine has (config_overrides below makes
# slurmd take the configuration's word), so that a throttle of 2 tasks at a
# time is what limits an array, not the CPUs.
cpus=$(nproc)
[ "$cpus" -ge 4 ] || cpus=4
# Slurm drains a node that has less memory than its RealMemory says.
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024 / 2) }' /proc/meminfo)
cat > "$conf" << EOF
ClusterName=crumbletest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$((ctld_port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# A requeued job waits cred_expire + 1 s (120 s by default) before it may
# start again, then for the scheduler's next pass (60 s by default): here
# 6 s and 2 s, so a test can requeue a task and see it run again. A job
# killed gets SIGKILL 5 s after SIGTERM, not 30 s.
AuthInfo=socket=$munge_socket,cred_expire=5
SchedulerParameters=sched_interval=2
KillWait=5
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdParameters=config_overrides
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
echo "export SLURM_CONF='$conf'" > "$dir/env"

daemon_error() { # log: its last errors, or its last lines
  local errors
  errors=$(grep -iE 'error|fatal' "$1" 2> /dev/null | tail -3)
  [ -n "$errors" ] || errors=$(tail -3 "$1" 2> /dev/null)
  echo "$errors"
}

start_daemon() { # name
  if ! "$1" -f "$conf" 2> "$dir/$1.err"; then
    cannot_run "$1 did not start: $(cat "$dir/$1.err") $(daemon_error "$dir/$1.log")"
  fi
  for _ in $(seq 1 50); do # the daemon writes its pid file once it runs
    live_pid "$dir/$1.pid" "$1" > /dev/null && return 0
    sleep 0.1
  done
  cannot_run "$1 exited: $(cat "$dir/$1.err") $(daemon_error "$dir/$1.log")"
}

start_daemon slurmctld
start_daemon slurmd

for _ in $(seq 1 300); do # 30 s
  state=$(sinfo -h -N -n "$node" -o %T 2> /dev/null)
  [ "$state" = idle ] && exit 0
  for daemon in slurmctld slurmd; do
    live_pid "$dir/$daemon.pid" "$daemon" > /dev/null ||
      cannot_run "$daemon exited: $(daemon_error "$dir/$daemon.log")"
  done
  sleep 0.1
done
fail "node $node is '${state:-unknown}' after 30 s, not idle: $(daemon_error "$dir/slurmctld.log") $(daemon_error "$dir/slurmd.log")"
