#!/bin/bash
# A sweep of xsq-experiment as a Slurm job array on a real single-node Slurm (ctest label slurm).
#
#   check_slurm.sh RUNNER SLURM_ARRAY_SH WORK_DIR
#   check_slurm.sh PYTHON TUNE_ARRAY_SH WORK_DIR tune
#
# Starts munged, slurmctld and slurmd on this machine (everything in a temporary folder, on free
# non-default ports; process tracking and task plugins that need neither systemd nor cgroups),
# then:
#   1. submits a small sweep with the shipped slurm_array.sh (3 array tasks and the merge job),
#      waits for the merge job and checks that every output is byte-identical to a single local
#      run of xsq-experiment with the same options, and that the logs show each shard's progress;
#   2. submits it again, cancels task 2 with scancel while it runs, checks that Slurm cancelled
#      the merge job, that `xsq-experiment status` names shard 2 missing and `merge` refuses the
#      incomplete set, then submits the same sweep once more: tasks 1 and 3 keep their parts
#      (--resume), task 2 runs, and the merged outputs are byte-identical to the local run.
# With "tune", it runs check_slurm_tune.sh (beside this file) on that cluster instead: an xsq.tune
# study as a job array of workers and its report job, through the shipped tune_array.sh.
# Every daemon it started, and every process of its jobs, is stopped on exit, also on failure.
# Exit 77 (ctest: skipped) when the Slurm or MUNGE programs are not installed
# (apt-get install slurm-wlm munge); any other failure exits 1 with the daemons' logs.
set -euo pipefail

RUNNER=$(readlink -f "$1")
SCRIPT=$(readlink -f "$2")
WORK=$3
MODE=${4:-sweep}
PATH=$PATH:/usr/sbin:/sbin

missing=()
for prog in munged munge slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$prog" >/dev/null || missing+=("$prog")
done
if ((${#missing[@]} > 0)); then
  echo "SKIP: the Slurm test needs Slurm and MUNGE (apt-get install slurm-wlm munge);" \
    "not found: ${missing[*]}"
  exit 77
fi
if [[ "$MODE" == tune ]] && ! "$RUNNER" -c "import optuna" 2>/dev/null; then
  echo "SKIP: the Slurm tuning test needs Optuna for $RUNNER (apt-get install python3-optuna)"
  exit 77
fi

# The experiment: 96 runs, about 2 s of one core per shard of 3, so that a running task can be
# caught and cancelled; small enough for the whole test to take well under a minute on 2 cores.
ARGS=(--algorithms q,qs,xsq --env grid:scenario=2 --env grid:scenario=3 --seeds 16 --steps 80000)
SHARDS=3
DEADLINE=$((SECONDS + 200)) # every wait gives up before ctest's timeout (240 s)

rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(readlink -f "$WORK")
# The daemons' folder: short, for the socket paths (108 bytes at most), and readable by all, as
# munged requires of its socket's folder.
T=$(mktemp -d /tmp/xsq-slurm.XXXXXX)
chmod 755 "$T"
export SLURM_CONF=$T/slurm.conf
PIDS=()
NAMES=()

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
note() { printf '[%3d s] %s\n' "$SECONDS" "$*"; }

# True when process $1 is this shell or one of its descendants.
ours() {
  local p=$1
  while [[ -n "$p" ]] && ((p > 1)); do
    ((p == $$)) && return 0
    p=$(ps -o ppid= -p "$p" 2>/dev/null | tr -d ' ')
  done
  return 1
}
# Processes of this cluster that are not this shell's: the job step managers (slurmstepd, which
# slurmd detaches) and the jobs' programs carry our SLURM_CONF in their environment.
cluster_processes() {
  local f p
  for f in $(grep -lzxF "SLURM_CONF=$SLURM_CONF" /proc/[0-9]*/environ 2>/dev/null); do
    p=${f#/proc/}
    p=${p%/environ}
    ours "$p" || echo "$p"
  done
}

alive() { kill -0 "$1" 2>/dev/null && [[ "$(ps -o stat= -p "$1" 2>/dev/null)" != Z* ]]; }

cleanup() {
  local rc=$? i pid left steps
  set +e
  trap - EXIT INT TERM
  steps=$(cluster_processes)
  if ((${#PIDS[@]} > 0)) && [[ -S "$T/munge.socket" ]]; then
    # Cancel what is left of our jobs (a failed check), so that slurmd ends their steps.
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u)
    if [[ -n "$jobs" ]]; then
      scancel $jobs 2>/dev/null
      for _ in $(seq 100); do [[ -z "$(squeue -h -o %A 2>/dev/null)" ]] && break; sleep 0.1; done
    fi
  fi
  # The daemons, slurmd first, by their pids.
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    pid=${PIDS[$i]}
    kill "$pid" 2>/dev/null
    for _ in $(seq 100); do alive "$pid" || break; sleep 0.1; done
    if alive "$pid"; then
      echo "warning: ${NAMES[$i]} (pid $pid) did not stop on SIGTERM; killed" >&2
      kill -9 "$pid" 2>/dev/null
    fi
    wait "$pid" 2>/dev/null
    note "stopped ${NAMES[$i]}"
  done
  # The step managers and programs of cancelled jobs: gone, and reaped (by init, their parent).
  for _ in $(seq 50); do
    left=
    for pid in $steps; do kill -0 "$pid" 2>/dev/null && left+=" $pid"; done
    [[ -z "$left" ]] && break
    sleep 0.1
  done
  [[ -z "$left" ]] || echo "note: processes of cancelled jobs not yet reaped:" $left >&2
  # Step managers that ended before are zombies until init reaps them: give it a few seconds, so
  # that `pgrep slurm` after the test shows nothing.
  for _ in $(seq 50); do
    ps -eo stat=,comm= | grep -q '^Z.* slurmstepd$' || break
    sleep 0.1
  done
  left=$(cluster_processes)
  if [[ -n "$left" ]]; then
    echo "warning: processes of the test cluster left, killed:" >&2
    ps -o pid,args -p $left >&2
    kill -9 $left 2>/dev/null
    rc=1
  fi
  for ((i = 0; i < ${#PIDS[@]}; i++)); do
    if alive "${PIDS[$i]}"; then
      echo "FAIL: ${NAMES[$i]} (pid ${PIDS[$i]}) is still running" >&2
      rc=1
    fi
  done
  if ((rc != 0 && rc != 77)); then
    for f in "$T"/*.log "$WORK"/*/logs/*.log; do
      [[ -f "$f" ]] || continue
      echo "---- $f (last 25 lines)"
      tail -n 25 "$f"
    done
  fi
  rm -rf "$T"
  note "daemons stopped, nothing of the test cluster left running"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

start() { # NAME COMMAND...: a daemon in the foreground, in the background of this shell
  local name=$1
  shift
  "$@" >"$T/$name.out" 2>&1 &
  PIDS+=($!)
  NAMES+=("$name")
}

# Two free ports (nothing listens there) below Linux's ephemeral range (32768-60999), so that no
# outgoing connection holds them either.
free_port() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
port=$((20000 + RANDOM % 12000))
while ! free_port "$port" || ! free_port $((port + 1)); do port=$((port + 2)); done
host=$(hostname -s)
cpus=$(nproc)
user=$(id -un)

# ---- the cluster
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
start munged munged --foreground --key-file="$T/munge.key" --socket="$T/munge.socket" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge.seed"
mkdir -p "$T/state" "$T/spool"
cat >"$SLURM_CONF" <<EOF
ClusterName=xsqtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.socket
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
KillWait=5
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=xsq Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
for _ in $(seq 50); do [[ -S "$T/munge.socket" ]] && break; sleep 0.1; done
munge -S "$T/munge.socket" -n </dev/null | unmunge -S "$T/munge.socket" >/dev/null ||
  fail "munged does not answer on $T/munge.socket"
start slurmctld slurmctld -D
for _ in $(seq 100); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.1; done
scontrol ping | grep -q UP || fail "slurmctld does not answer: $(scontrol ping 2>&1)"
start slurmd slurmd -D -N "$host"
state=
for _ in $(seq 300); do
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [[ "$state" == idle ]] && break
  sleep 0.1
done
[[ "$state" == idle ]] || fail "node $host is '$state', not idle: $(scontrol show node "$host")"
note "Slurm $(sinfo -V | cut -d' ' -f2) up: node $host with $cpus CPU(s), ports $port and" \
  "$((port + 1)), daemons in $T"

# ---- helpers over scontrol
# "TASK STATE" per job record of ID (TASK "-" for a job that is not an array's).
states() {
  scontrol -o show job "$1" 2>/dev/null | sed -n \
    -e 's/.*ArrayTaskId=\([^ ]*\).* JobState=\([A-Z_]*\).*/\1 \2/p;t' \
    -e 's/.* JobState=\([A-Z_]*\).*/- \1/p'
}
wait_finished() { # ID...: until every record of the jobs is in a final state
  local id
  while ((SECONDS < DEADLINE)); do
    local busy=0
    for id in "$@"; do
      if states "$id" | grep -qvE ' (COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY)$'; then
        busy=1
      fi
      [[ -n "$(states "$id")" ]] || busy=1
    done
    ((busy)) || return 0
    sleep 0.2
  done
  fail "jobs $* did not finish in time: $(for id in "$@"; do states "$id"; done | tr '\n' ' ')"
}
expect_states() { # ID "TASK STATE" lines expected
  local got
  got=$(states "$1" | sort)
  [[ "$got" == "$(printf '%s\n' "${@:2}" | sort)" ]] ||
    fail "job $1: states '$(echo $got)', expected '${*:2}'"
}
if [[ "$MODE" == tune ]]; then
  # shellcheck source=check_slurm_tune.sh
  source "$(dirname "$(readlink -f "$0")")/check_slurm_tune.sh"
  exit 0
fi

submit() { # DIR: the sweep with PARTS, RESULTS and LOGS in DIR; sets ARRAY and MERGE
  local out
  out=$(cd "$1" && XSQ_EXPERIMENT=$RUNNER PARTS=$1/parts RESULTS=$1/results LOGS=$1/logs \
    CPUS_PER_TASK=1 "$SCRIPT" submit "$SHARDS" "${ARGS[@]}" 2>&1) ||
    fail "$SCRIPT submit $SHARDS ${ARGS[*]} failed: $out"
  echo "$out" | sed 's/^/  submit: /'
  ARRAY=$(echo "$out" | sed -n 's/^submitted array job \([0-9][0-9]*\):.*/\1/p')
  MERGE=$(echo "$out" | sed -n 's/^submitted merge job \([0-9][0-9]*\):.*/\1/p')
  [[ -n "$ARRAY" && -n "$MERGE" ]] || fail "slurm_array.sh submit printed no job ids: $out"
  echo "$out" | grep -qF "logs: $1/logs/xsq-experiment-${ARRAY}_<task>.log" ||
    fail "slurm_array.sh submit does not say where the logs are: $out"
}
same_outputs() { # DIR: the merged outputs equal the local run's, file for file
  local f names
  names=$(cd "$WORK/local" && ls)
  [[ "$(cd "$1/results" && ls)" == "$names" ]] ||
    fail "$1/results holds $(ls "$1/results" | tr '\n' ' '), the local run $(echo $names)"
  for f in $names; do
    cmp "$WORK/local/$f" "$1/results/$f" || fail "$1/results/$f differs from the local run's"
  done
  note "$1/results: $(echo $names) byte-identical to the local run"
}
log_of() { echo "$1/logs/xsq-experiment-${2}_$3.log"; }

# ---- the local run
t0=$SECONDS
"$RUNNER" "${ARGS[@]}" --threads "$cpus" --out "$WORK/local" >"$WORK/local.log" 2>&1 ||
  fail "the local run failed: $(cat "$WORK/local.log")"
note "local run: $(grep -o '[0-9]* runs in [0-9.]* s' "$WORK/local.log") ($((SECONDS - t0)) s with" \
  "the figures)"

# ---- 1. an uninterrupted sweep
S1=$WORK/sweep
mkdir -p "$S1"
t0=$SECONDS
submit "$S1"
wait_finished "$ARRAY" "$MERGE"
expect_states "$ARRAY" "1 COMPLETED" "2 COMPLETED" "3 COMPLETED"
expect_states "$MERGE" "- COMPLETED"
note "sweep: array job $ARRAY and merge job $MERGE done in $((SECONDS - t0)) s"
for i in 1 2 3; do
  log=$(log_of "$S1" "$ARRAY" "$i")
  [[ -f "$log" ]] || fail "no log $log"
  grep -q "^xsq-experiment: shard $i/$SHARDS into " "$log" || fail "$log: no shard line"
  grep -qE "^xsq-experiment: [0-9]+/32 runs, .* elapsed, .* left$" "$log" ||
    fail "$log: no progress lines: $(cat "$log")"
  grep -q "wrote $S1/parts/part-$i-of-3.xsqpart" "$log" || fail "$log: no part written"
done
grep -q "wrote $S1/results/" "$S1/logs/xsq-experiment-merge-$MERGE.log" ||
  fail "merge log: $(cat "$S1/logs/xsq-experiment-merge-$MERGE.log")"
same_outputs "$S1"

# ---- 2. a sweep with task 2 cancelled while it runs, completed by submitting it again
S2=$WORK/resumed
mkdir -p "$S2"
t0=$SECONDS
submit "$S2"
first_array=$ARRAY
first_merge=$MERGE
while :; do
  st=$(states "${ARRAY}_2")
  case "$st" in
    "2 RUNNING") break ;;
    *PENDING* | *CONFIGURING* | "") ;; # (pending, the array's tasks 2-3 are one record)
    *) fail "task ${ARRAY}_2 ended before it could be cancelled: $st" ;;
  esac
  ((SECONDS < DEADLINE)) || fail "task ${ARRAY}_2 never ran: $(states "$ARRAY" | tr '\n' ' ')"
  sleep 0.05
done
scancel "${ARRAY}_2"
note "cancelled task ${ARRAY}_2 while it was running"
wait_finished "$ARRAY" "$MERGE"
expect_states "$ARRAY" "1 COMPLETED" "2 CANCELLED" "3 COMPLETED"
expect_states "$MERGE" "- CANCELLED"
[[ ! -e "$S2/parts/part-2-of-3.xsqpart" ]] || fail "the cancelled task wrote its part"
[[ ! -e "$S2/results" ]] || fail "the merge ran without shard 2"
set +e
"$RUNNER" status "$S2/parts" >"$WORK/status.txt" 2>&1
rc=$?
"$RUNNER" merge --out "$S2/results" "$S2/parts" >"$WORK/merge.txt" 2>&1
mrc=$?
set -e
sed 's/^/  status: /' "$WORK/status.txt"
((rc == 1)) || fail "status of the interrupted sweep: exit $rc, expected 1"
grep -qx "  done:    2: 1,3" "$WORK/status.txt" || fail "status does not list shards 1 and 3 done"
grep -qx "  missing: 1: 2" "$WORK/status.txt" || fail "status does not list shard 2 missing"
grep -qF "TASKS=2 PARTS=$S2/parts slurm_array.sh submit 3 " "$WORK/status.txt" ||
  fail "status prints no slurm_array.sh command for shard 2"
if ((mrc != 2)) || ! grep -q "merge: 1 missing shard(s) 2 of 3 (" "$WORK/merge.txt"; then
  fail "merge of the incomplete set: exit $mrc, $(cat "$WORK/merge.txt")"
fi
note "interrupted: status lists shard 2 missing, merge refuses (exit 2); submitting again"
submit "$S2"
wait_finished "$ARRAY" "$MERGE"
expect_states "$ARRAY" "1 COMPLETED" "2 COMPLETED" "3 COMPLETED"
expect_states "$MERGE" "- COMPLETED"
for i in 1 3; do
  grep -q "shard $i/3 is already done: .* is intact (32 runs); nothing to run (--resume)" \
    "$(log_of "$S2" "$ARRAY" "$i")" || fail "task $i ran again: $(cat "$(log_of "$S2" "$ARRAY" "$i")")"
done
grep -q "wrote $S2/parts/part-2-of-3.xsqpart" "$(log_of "$S2" "$ARRAY" 2)" ||
  fail "task 2 of the second submission did not write its part"
"$RUNNER" status "$S2/parts" | grep -q "every shard is done" || fail "status after the resume"
note "resumed: array jobs $first_array (task 2 cancelled, merge $first_merge cancelled) and" \
  "$ARRAY (tasks 1 and 3 kept their parts), merge job $MERGE done in $((SECONDS - t0)) s"
same_outputs "$S2"
note "PASS"
