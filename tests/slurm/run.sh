#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine (Debian's slurm-wlm and munge: munged,
# slurmctld and slurmd on localhost, all state in a temporary directory, ports picked at
# random), a sharded simulation submitted with deploy/slurm/submit.sh (an array job and its
# dependent merge), and the merged dataset compared with a single-process run of the same job:
# same outcome checksum. Stops what it started. Needs root. Usage: run.sh [SOURCE_DIR]
set -euo pipefail
SRC="$(cd "${1:-$(dirname "$0")/../..}" && pwd)"
BIN="$SRC/build/bin"
[ "$(id -u)" -eq 0 ] || { echo "slurm test: needs root (it starts munged, slurmctld and slurmd)"; exit 1; }
for p in munged slurmctld slurmd sbatch squeue sinfo; do
  command -v "$p" >/dev/null || { echo "slurm test: $p not installed (scripts/install-deps.sh)"; exit 1; }
done
W=$(mktemp -d /tmp/astroconv-slurm-XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$W"
}
trap cleanup EXIT
. "$SRC/tests/lib/checks.sh"

# munge, with its own key and socket
mkdir -p "$W/munge"
dd if=/dev/urandom of="$W/munge/munge.key" bs=1024 count=1 status=none
chmod 600 "$W/munge/munge.key"
munged --force --foreground --key-file="$W/munge/munge.key" --socket="$W/munge/munge.socket" \
  --pid-file="$W/munge/munged.pid" --log-file="$W/munge/munged.log" --seed-file="$W/munge/munged.seed" \
  >"$W/munge/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$W/munge/munge.socket" ] && break; sleep 0.1; done

HOST=$(hostname -s)
P=$((20000 + RANDOM % 20000))
mkdir -p "$W/state" "$W/spool"
cat >"$W/slurm.conf" <<CONF
ClusterName=astroconv-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$W/munge/munge.socket
CredType=cred/munge
SlurmctldPort=$P
SlurmdPort=$((P + 1))
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$W/slurm.conf"
slurmctld -D -f "$SLURM_CONF" >"$W/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" >"$W/slurmd.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.2; done
check "the cluster is up (sinfo: idle)" bash -c "sinfo -h -o %T | grep -q idle"
if ! sinfo -h -o %T 2>/dev/null | grep -q idle; then
  tail -5 "$W/slurmctld.log" "$W/slurmd.log" 2>/dev/null || true
  echo "$passed passed, $((failed)) failed"; exit 1
fi

# The job: 24 constrained runs of a 61-robot layout in 4 simulation shards, merged, trained
# in 3 robot shards (the approach features clipped at 2 mm, as models/teacher-30000.recipe),
# assembled into a bundle.
cd "$W"
ids=$(RUNS=24 SEED=5 SHARDS=4 OUT="$W/shards" DATASET="$W/merged.h5" BUNDLE="$W/merged.bundle" BIN="$BIN" \
      MODELS="$W/model-shards" TRAIN_SHARDS=3 LAYOUT_ARGS="--robots 61" FEATURES=approach CLIP=2 "$SRC/deploy/slurm/submit.sh")
echo "submitted: $ids"
for _ in $(seq 600); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
check "every job finished" [ -z "$(squeue -h)" ]
check "4 shards written" [ "$(ls "$W"/shards/shard-*.h5 | wc -l)" -eq 4 ]
check "the merge ran after the array" [ -s "$W/merged.h5" ]
check "3 model shards trained" [ "$(ls "$W"/model-shards/part-*.models | wc -l)" -eq 3 ]
check "the bundle was assembled" [ -s "$W/merged.bundle" ]
"$BIN/astroconv" simulate --runs 24 --seed 5 --robots 61 --out "$W/single.h5" --quiet >/dev/null
single=$("$BIN/astroconv" dataset summary "$W/single.h5" --json | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['outcome_checksum'])")
merged=$("$BIN/astroconv" dataset summary "$W/merged.h5" --json | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['outcome_checksum'])")
check "the merged dataset equals the single-process run ($merged)" [ "$single" = "$merged" ]
check "the array trained the approach features clipped at 2 mm" [ "$("$BIN/astroconv" bundle inspect "$W/merged.bundle" --json | /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); print(d['features'], float(d['clearance_clip_mm']))")" = "approach 2.0" ]
"$BIN/astroconv" train --data "$W/single.h5" --features approach --clearance-clip 2 --out "$W/single.bundle" --quiet >/dev/null
same=0
for r in 0 19 20 40 41 60; do  # both sides of each robot-shard boundary
  "$BIN/astroconv" bundle export-libsvm "$W/merged.bundle" --robot $r --out "$W/merged-$r.model" >/dev/null
  "$BIN/astroconv" bundle export-libsvm "$W/single.bundle" --robot $r --out "$W/single-$r.model" >/dev/null
  cmp -s "$W/merged-$r.model" "$W/single-$r.model" && same=$((same + 1))
done
check "the sharded bundle's models are the single-process ones (6 robots, both sides of each shard boundary)" [ "$same" -eq 6 ]
# Cross-validation across robots: 2 array tasks over the merged dataset, combined; against one
# evaluate of all the same robots.
cv=$(sbatch --parsable --array=0-1 --export=ALL,DATASET="$W/merged.h5",REPORTS="$W/cv",FOLDS=3,BIN="$BIN" "$SRC/deploy/slurm/cv-array.sbatch")
for _ in $(seq 600); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
check "cv array: 2 task reports" [ "$(ls "$W"/cv/task-*/metrics.json 2>/dev/null | wc -l)" -eq 2 ]
/usr/bin/python3 "$SRC/deploy/slurm/cv-combine.py" "$W/cv" >"$W/cv.json"
"$BIN/astroconv" evaluate --data "$W/merged.h5" --folds 3 --robots "$(seq -s, 0 60)" --no-rate --report "$W/cv-all" --json --quiet >"$W/cv-all.json"
check "combined CV equals one evaluate over all robots (job $cv)" /usr/bin/python3 -c "
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
ok = a['robots_evaluated'] == b['robots_evaluated'] == 61 and all(abs(a[m][k] - b[m][k]) < 1e-9 for m in ('svm', 'knn') for k in a[m])
sys.exit(0 if ok else 1)
" "$W/cv.json" "$W/cv-all.json"
summary
