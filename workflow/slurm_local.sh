#!/usr/bin/env bash
# A one-node SLURM cluster on localhost, to try the workflow's cluster path on one machine
# (workflow/README.md, "On a SLURM cluster"; tests/test_slurm.py runs it in CI).
#
#   sudo workflow/slurm_local.sh start    # install (apt-get) if needed, start munged,
#                                         # slurmctld and slurmd, wait until the node is idle
#   sudo workflow/slurm_local.sh install  # only the install step of start (.ci/run runs it
#                                         # beside pip install, off the test suite's time)
#   workflow/slurm_local.sh status        # the daemons, sinfo and squeue; exit 0 only if all run
#   sudo workflow/slurm_local.sh stop     # cancel this cluster's jobs, stop every daemon that
#                                         # `start` started, by the PID it recorded, and
#                                         # remove the slurm.conf that `start` wrote
#
# Decisions (issue 22):
# - Debian's slurm-wlm (22.05) and munge, installed with apt-get only when a binary is missing.
# - slurm.conf must be at the default path /etc/slurm/slurm.conf: the executor plugin's job
#   step drops every SLURM_* variable (SLURM_CONF included) before its inner srun. `start`
#   writes it there and refuses to overwrite one it did not write (first line: MARKER below);
#   `stop` removes it again: while a slurm.conf names a controller that is down, every
#   scontrol call waits ~9 s before it fails, and the plugin runs `scontrol show config`
#   whenever snakemake starts (it is imported with snakemake's executor registry), so every
#   snakemake run, local ones too, would start 9-10 s late.
# - Everything else lives in one state directory, $HYBRIDNAV_SLURM_DIR (default
#   /run/hybridnav-slurm): its own munged on a private socket and key (AuthInfo=socket=...,
#   so a system munge, if any, is left alone), state, spool, logs and the daemons' PIDs.
# - No slurmdbd: `sacct` fails ("accounting storage is disabled"), so the executor plugin
#   must poll with `squeue` (workflow/profiles/slurm: slurm-status-command: squeue), which
#   sees a finished job only for MinJobAge seconds. MinJobAge=600 here (the plugin wants at
#   least 3 x its first polling interval; SLURM's default is 300): a whole test run's job
#   records stay readable with `scontrol show job` until the test has read them.
# - JobCompType=jobcomp/filetxt: slurmctld appends one line per finished job to
#   $HYBRIDNAV_SLURM_DIR/log/jobcomp.log, SLURM's own lasting record without slurmdbd.
# - The node is 127.0.0.1 only (NodeName=localhost, slurmd -N localhost), with the CPUs and
#   memory that `slurmd -C` reads off the machine; SelectTypeParameters=CR_CPU_Memory, so
#   one-CPU jobs run side by side; proctrack/linuxproc and task/none need no cgroups.
# - The daemons run in the foreground of their own session (setsid), started by this script,
#   their PIDs recorded in $HYBRIDNAV_SLURM_DIR/pids/; `stop` ends exactly those PIDs (after
#   checking each is still the program it started), SIGTERM, then SIGKILL after 15 s.
set -euo pipefail

PROG=slurm_local.sh
MARKER="# Written by workflow/slurm_local.sh (hybridnav): a one-node SLURM cluster on localhost."
CONF=/etc/slurm/slurm.conf
DIR=${HYBRIDNAV_SLURM_DIR:-/run/hybridnav-slurm}
NODE=localhost
PARTITION=local
CLUSTER=hybridnav-local
MIN_JOB_AGE=600
DAEMONS=(munged slurmctld slurmd)   # start order; stop goes the other way
WAIT_S=60                           # how long `start` waits for each step

die() { echo "$PROG: $*" >&2; exit 1; }
usage() {
  echo "usage: $PROG start|install|status|stop   (state in \$HYBRIDNAV_SLURM_DIR, default /run/hybridnav-slurm)"
}

pidfile() { echo "$DIR/pids/$1.pid"; }

# The PID that `start` recorded for daemon $1, if that process is still that daemon.
live_pid() {
  local f pid
  f=$(pidfile "$1")
  [[ -f $f ]] || return 1
  pid=$(<"$f")
  [[ $pid =~ ^[0-9]+$ ]] || return 1
  [[ -r /proc/$pid/comm && $(</proc/$pid/comm) == "$1" ]] || return 1
  echo "$pid"
}

# Any process of program $1 that this script did not start (pgrep -x matches the exact name).
foreign_pids() {
  local mine others
  mine=$(live_pid "$1" || true)
  others=$(pgrep -x "$1" || true)
  for p in $others; do [[ $p == "$mine" ]] || echo "$p"; done
}

require_root() { [[ $(id -u) == 0 ]] || die "$1 must run as root (it starts and stops system daemons)"; }

install_if_missing() {
  local missing=()
  for b in munged mungekey slurmctld slurmd sinfo squeue scontrol sbatch srun; do
    command -v "$b" >/dev/null || missing+=("$b")
  done
  ((${#missing[@]} == 0)) && return 0
  command -v apt-get >/dev/null || die "missing ${missing[*]} and no apt-get to install slurm-wlm and munge"
  echo "$PROG: installing slurm-wlm and munge (missing: ${missing[*]})"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
  for b in "${missing[@]}"; do command -v "$b" >/dev/null || die "apt-get installed no $b"; done
}

write_conf() {
  local hw cpus mem
  if [[ -e $CONF ]] && [[ $(head -n1 "$CONF") != "$MARKER" ]]; then
    die "$CONF exists and was not written by this script: not overwriting it (move it away first)"
  fi
  hw=$(slurmd -C | head -n1)
  cpus=$(sed -n 's/.* CPUs=\([0-9]*\).*/\1/p' <<<"$hw")
  mem=$(sed -n 's/.* RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
  [[ -n $cpus && -n $mem ]] || die "cannot read CPUs and RealMemory from 'slurmd -C': $hw"
  # the hardware line without its NodeName (Boards, Sockets, Cores, Threads as slurmd sees them)
  hw=${hw#NodeName=* }
  mkdir -p "$(dirname "$CONF")"
  cat >"$CONF" <<EOF
$MARKER
# Started and stopped by that script; its state, logs and PIDs are in $DIR.
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/munge/munge.socket.2
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/builtin
ReturnToService=2
# squeue (the plugin's status command here) sees a finished job for MinJobAge seconds
MinJobAge=$MIN_JOB_AGE
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
KillWait=5
NodeName=$NODE NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
}

# Start daemon $1 (the rest: its command line) in its own session; record its PID.
spawn() {
  local name=$1 pid
  shift
  setsid "$@" </dev/null >>"$DIR/log/$name.out" 2>&1 &
  pid=$!
  echo "$pid" >"$(pidfile "$name")"
  sleep 0.2
  live_pid "$name" >/dev/null || die "$name did not start: see $DIR/log/$name.out"
}

wait_for() {  # daemon, what, command...: until the command succeeds, while the daemon lives
  local daemon=$1 what=$2 t0=$SECONDS
  shift 2
  until "$@" >/dev/null 2>&1; do
    live_pid "$daemon" >/dev/null || die "$daemon exited while waiting for $what: see $DIR/log/$daemon.out and $DIR/log/"
    ((SECONDS - t0 < WAIT_S)) || die "timed out after ${WAIT_S} s waiting for $what (logs: $DIR/log/)"
    sleep 0.5
  done
}

node_idle() { [[ $(sinfo -h -n "$NODE" -o %t 2>/dev/null) == idle ]]; }

cmd_start() {
  require_root start
  for d in "${DAEMONS[@]}"; do
    if live_pid "$d" >/dev/null; then die "already running ($d pid $(live_pid "$d")): '$PROG stop' first"; fi
  done
  install_if_missing
  for d in slurmctld slurmd; do
    [[ -z $(foreign_pids "$d") ]] || die "a $d not started by this script is running (pid $(foreign_pids "$d" | xargs)): not starting another"
  done
  write_conf
  # from here on, a failed start stops whatever it had started
  trap 'echo "$PROG: start failed: stopping what it started" >&2; cmd_stop >&2' EXIT
  rm -rf "$DIR/state" "$DIR/spool" "$DIR/munge" "$DIR/pids" "$DIR/log"   # a new cluster: job ids from 1
  mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log" "$DIR/pids" "$DIR/munge" "$DIR/key"
  chmod 755 "$DIR" "$DIR/munge"   # munged wants its socket's directory reachable by all
  chmod 700 "$DIR/key"
  [[ -f $DIR/key/munge.key ]] || mungekey --create --keyfile="$DIR/key/munge.key"

  spawn munged munged --foreground --socket="$DIR/munge/munge.socket.2" --key-file="$DIR/key/munge.key" \
    --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/log/munged.log" --seed-file="$DIR/key/munged.seed"
  wait_for munged "munged" bash -c "munge -n -S '$DIR/munge/munge.socket.2' | unmunge -S '$DIR/munge/munge.socket.2'"
  spawn slurmctld slurmctld -D -c     # -c: no job state from an earlier start
  wait_for slurmctld "slurmctld" scontrol ping
  spawn slurmd slurmd -D -c -N "$NODE"
  wait_for slurmd "node $NODE to be idle" node_idle
  trap - EXIT
  echo "$PROG: cluster $CLUSTER up: node $NODE idle in partition $PARTITION"
  cmd_status
}

cmd_status() {
  local up=0 pid
  for d in "${DAEMONS[@]}"; do
    if pid=$(live_pid "$d"); then
      echo "$d: running (pid $pid)"
      up=$((up + 1))
    else
      echo "$d: not running"
    fi
  done
  if live_pid slurmctld >/dev/null; then
    sinfo -N -o "%N %P %t %c %m" 2>&1 || true
    squeue -o "%i %T %j %k" 2>&1 || true
  fi
  echo "config: $CONF; state, logs and PIDs: $DIR; jobs finished: $DIR/log/jobcomp.log"
  ((up == ${#DAEMONS[@]}))
}

cmd_stop() {
  require_root stop
  local pid t0 i
  if live_pid slurmctld >/dev/null; then
    # this cluster's jobs (it runs nobody else's): cancel them so no job step outlives slurmd
    scancel --full --quiet --state=PENDING,RUNNING,SUSPENDED -u root 2>/dev/null || true
    t0=$SECONDS
    while [[ -n $(squeue -h -t RUNNING,COMPLETING,PENDING -o %i 2>/dev/null) ]] && ((SECONDS - t0 < 15)); do
      sleep 0.5
    done
  fi
  for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
    local d=${DAEMONS[i]}
    if ! pid=$(live_pid "$d"); then
      echo "$d: not running"
      rm -f "$(pidfile "$d")"
      continue
    fi
    kill -TERM "$pid"
    t0=$SECONDS
    while live_pid "$d" >/dev/null && ((SECONDS - t0 < 15)); do sleep 0.2; done
    if live_pid "$d" >/dev/null; then
      kill -KILL "$pid"
      sleep 0.5
      echo "$d: stopped (pid $pid, SIGKILL after 15 s)"
    else
      echo "$d: stopped (pid $pid)"
    fi
    rm -f "$(pidfile "$d")"
  done
  if [[ -f $CONF ]] && [[ $(head -n1 "$CONF") == "$MARKER" ]]; then
    rm -f "$CONF"
    echo "removed $CONF"
  fi
  [[ -z $(pgrep -x slurmstepd || true) ]] || echo "$PROG: warning: slurmstepd still running (pid $(pgrep -x slurmstepd | xargs))" >&2
}

(($# > 0)) || { echo "$PROG: no command given (expected start, install, status or stop)" >&2; exit 2; }
(($# == 1)) || { echo "$PROG: one command only, got $# arguments: $*" >&2; exit 2; }
case $1 in
  start) cmd_start ;;
  install) require_root install; install_if_missing ;;
  status) cmd_status ;;
  stop) cmd_stop ;;
  -h | --help) usage ;;
  *) echo "$PROG: unknown command '$1' (expected start, install, status or stop)" >&2; exit 2 ;;
esac
