#!/usr/bin/env bash
# bulge rebake --plan/--task under a real one-node Slurm on localhost (docs/farm.md): munged with
# a key and socket of its own, slurmctld and slurmd from a slurm.conf in a temporary folder, all
# as the current user; `sbatch --array` runs the tasks of a plan, and every output then is fresh
# and valid. Exits 77 (CTest: skipped) with the reason when Slurm is not installed or cannot start
# here. BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
fresh_work rebake_slurm

skip() {
  echo "SKIP: $*" >&2
  exit 77
}

for tool in munged slurmctld slurmd sbatch sinfo squeue; do
  command -v "$tool" >/dev/null || [ -x "/usr/sbin/$tool" ] ||
    skip "$tool is not installed (Debian: slurm-wlm and munge; scripts/setup.sh installs them)"
done
PATH="$PATH:/usr/sbin"

# The daemons this test starts, stopped by their process ids when it ends.
pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
  done
}
trap cleanup EXIT

# show_logs: the daemons' logs, for a failure.
show_logs() {
  local log
  for log in "$work"/slurm/*.log; do
    echo "--- $log" >&2
    tail -n 20 "$log" >&2
  done
}

slurm="$work/slurm"
mkdir -p "$slurm/state" "$slurm/spool" "$slurm/munge"
chmod 700 "$slurm/munge"
head -c 1024 /dev/urandom >"$slurm/munge/munge.key"
chmod 400 "$slurm/munge/munge.key"
socket="$slurm/munge/munge.socket"
munged --foreground --force --key-file="$slurm/munge/munge.key" --socket="$socket" \
  --pid-file="$slurm/munge/munged.pid" --seed-file="$slurm/munge/munged.seed" \
  --log-file="$slurm/munged.log" >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 1 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { show_logs; skip "munged did not start here"; }

# Ports of this run's own, so that two clones testing at once do not meet.
port=$((20000 + RANDOM % 20000))
user=$(id -un)
node=$(hostname -s)
cat >"$slurm/slurm.conf" <<EOF
ClusterName=bulgekit
SlurmctldHost=$node(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$slurm/state
SlurmdSpoolDir=$slurm/spool
SlurmctldPidFile=$slurm/slurmctld.pid
SlurmdPidFile=$slurm/slurmd.pid
SlurmctldLogFile=$slurm/slurmctld.log
SlurmdLogFile=$slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
SlurmdTimeout=60
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=bulge Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$slurm/slurm.conf"
slurmctld -D -i -f "$SLURM_CONF" >/dev/null 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" >/dev/null 2>&1 &
pids+=($!)
state=""
for _ in $(seq 1 150); do
  state=$(sinfo -h -n "$node" -o '%t' 2>/dev/null)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { show_logs; skip "Slurm did not start here (node state '$state')"; }
echo "one-node Slurm up: node $node, port $port, as $user"

# A project of five scenes: four share code 2, one uses code 5.
assert_exit 0 "$BULGE" demo "$work/demo"
mkdir -p proj
assert_exit 0 "$BULGE" init proj
for name in a b c d e; do cp "$work/demo/wire/arm.gltf" "proj/wire/$name.gltf"; done
assert_exit 0 "$BULGE" assign proj/wire/e.gltf shoulder 5
rm -f proj/wire/*.bak
assert_exit 0 "$BULGE" rebake proj
sed -i '12s/0.200000 0.190000 0.020000/0.200000 0.190000 0.030000/' proj/misc_data/bulge_types
assert_exit 0 "$BULGE" rebake proj --plan "$work/rebake.plan"
tasks=$(wc -l <"$work/rebake.plan")
assert_eq "$tasks" 4 "the plan holds the four scenes of code 2"
sha256sum proj/out/e_bulged.glb >"$work/e.sha"

# The job script of docs/farm.md.
cat >"$work/rebake.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=rebake
#SBATCH --cpus-per-task=1
#SBATCH --output=$work/task_%a.out
exec "$BULGE" rebake --plan "$work/rebake.plan" --task "\$SLURM_ARRAY_TASK_ID"
EOF
run sbatch --parsable --wait --array="1-$tasks" "$work/rebake.sbatch"
[ "$status" -eq 0 ] || { show_logs; fail "sbatch --wait --array=1-$tasks: exit $status: $out $err"; }
job=${out%%;*}
echo "job array $job done"
for n in $(seq 1 "$tasks"); do
  [ -f "$work/task_$n.out" ] || fail "task $n wrote no output file"
  assert_contains "$(cat "$work/task_$n.out")" "task $n of $tasks: baked" "task $n baked its scene"
done
run "$BULGE" rebake proj --dry-run --json
python3 -c 'import json, sys; j = json.load(sys.stdin); assert j["stale"] == 0 and j["fresh"] == 5, j' \
  <<<"$out" || fail "after the array, every bake is fresh: $out"
sha256sum -c --quiet "$work/e.sha" || fail "e (code 5) was baked again"
for name in a b c d; do
  validates "proj/out/${name}_bulged.glb" --warnings-are-errors
done
echo "rebake_slurm_test: ok"
