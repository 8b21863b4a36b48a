#!/usr/bin/env bash
# gridmap sweep as a SLURM job array: array task K runs part K of SHARDS of the sweep
# (`gridmap sweep --shard K/SHARDS`) and writes it to $PARTS/part-K.json. Afterwards
# merge.sbatch adds the parts up into exactly the result of the unsharded sweep.
#
#   jid=$(sbatch --parsable examples/slurm/sweep.sbatch)
#   sbatch --dependency=afterok:${jid%%;*} examples/slurm/merge.sbatch
#
# Rerun only a failed part (17, say) with the same settings, then merge again:
#
#   jid=$(sbatch --parsable --array=17 examples/slurm/sweep.sbatch)
#   sbatch --dependency=afterok:${jid%%;*} examples/slurm/merge.sbatch
#
# Every setting below can also be given in the environment of sbatch (which passes it on to
# the job), e.g. `SEED=8 sbatch sweep.sbatch`; that is how tests/slurm.rs runs this file on a
# one-node cluster (examples/slurm/local-cluster.sh).
#
# For a real cluster, change in the #SBATCH lines:
# - the partition: remove one '#' from the --partition line and name yours (`sinfo` lists
#   them);
# - --time: the wall time of ONE part; time a small run first (docs/cluster.md);
# - --cpus-per-task: the threads each part uses. gridmap computes on rayon's thread pool,
#   which by default takes every core the process sees; on a node shared with other jobs
#   that can be more than SLURM gave this task, so the script sets RAYON_NUM_THREADS to
#   SLURM_CPUS_PER_TASK below and each part uses exactly the CPUs it was given;
# - --array: must be 1-SHARDS; change both together (SHARDS, not the array's size, says
#   how the samples are split, so that `--array=17` reruns part 17 of the same split).
#   As shipped, the sweep below is about 9,500 core-minutes (100 of its samples took 57 s on
#   one core of the 2-core machine gridmap was developed on), so each of the 1,000 parts is
#   about 10 core-minutes, 5 minutes on 2 CPUs. SLURM caps an array at MaxArraySize - 1
#   tasks (1,000 by default; `scontrol show config | grep MaxArraySize`);
# - --output: where SLURM writes each task's log (%A: the array's job id, %a: the task).
#
#SBATCH --job-name=gridmap-sweep
#SBATCH --array=1-1000
#SBATCH --cpus-per-task=2
#SBATCH --time=00:30:00
#SBATCH --output=gridmap-sweep-%A_%a.out
##SBATCH --partition=YOUR_PARTITION
set -euo pipefail

# The binary: `gridmap` on PATH, or give its full path (build it once with
# `cargo build --release` on a filesystem every node sees, then target/release/gridmap).
: "${GRIDMAP:=gridmap}"
# Into how many parts the samples are split (= the size of the --array above).
: "${SHARDS:=1000}"
# Where the parts go: a folder on a filesystem the merge job sees too (shared scratch, not a
# node's /tmp). Relative paths are relative to the folder sbatch was run in.
: "${PARTS:=parts}"
# The sweep's arguments (see `gridmap sweep --help`). Every part must get the same ones:
# merge refuses parts of different sweeps.
: "${PARTICLES:=2-60}"
: "${MODES:=2-600}"
: "${SAMPLES:=1000000}"
: "${POSITIONS:=continuous}"
: "${SEED:=7}"
: "${HULL:=strict}"
# Further arguments, e.g. "--spacing 5um" or "--backend gpu" on GPU nodes.
: "${SWEEP_ARGS:=}"

# Threads per part: what SLURM allotted (1 when no --cpus-per-task is given, as SLURM then
# gives one CPU per task).
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

k=${SLURM_ARRAY_TASK_ID:?"submit this script as an array job (sbatch --array=1-$SHARDS)"}
if ((k < 1 || k > SHARDS)); then
  echo "error: array task $k is outside 1-$SHARDS (SHARDS=$SHARDS): make --array 1-SHARDS" >&2
  exit 2
fi
command -v "$GRIDMAP" >/dev/null || {
  echo "error: gridmap binary '$GRIDMAP' not found on $(hostname): set GRIDMAP to its path" >&2
  exit 2
}
mkdir -p "$PARTS"
echo "gridmap sweep part $k/$SHARDS on $(hostname), threads: $RAYON_NUM_THREADS"
# shellcheck disable=SC2086 # SWEEP_ARGS is a list of words on purpose.
"$GRIDMAP" sweep --particles "$PARTICLES" --modes "$MODES" --samples "$SAMPLES" \
  --positions "$POSITIONS" --seed "$SEED" --hull "$HULL" $SWEEP_ARGS \
  --shard "$k/$SHARDS" -o "$PARTS/part-$k.json"
