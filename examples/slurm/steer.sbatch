#!/usr/bin/env bash
# A steering study (`gridmap steer --trials`) as a SLURM job array: array task K runs part K
# of SHARDS of the trials (`--shard K/SHARDS`) and writes it to $PARTS/part-K.json. Then
# merge.sbatch (with RESULT=steer.json PLOT=steer.png) adds the parts up into exactly what the
# unsharded study prints with --json (`gridmap merge` knows a study's parts from a sweep's).
#
#   jid=$(sbatch --parsable examples/slurm/steer.sbatch)
#   RESULT=steer.json PLOT=steer.png sbatch --dependency=afterok:${jid%%;*} examples/slurm/merge.sbatch
#
# Rerun a failed part with `--array=17`, as for sweep.sbatch. Every setting below can be given
# in sbatch's environment (TRIALS=1000 sbatch steer.sbatch); tests/slurm.rs does that.
#
# For a real cluster: the partition (remove one '#'), --time (ONE part's wall time: time a
# small study first; a trial at p = 2 takes about 3 ms on one core, one at p = 60 / N = 600
# about 15 ms per control step, docs/steering.md "Steering"), --cpus-per-task (RAYON_NUM_THREADS
# follows it), and --array = 1-SHARDS (change both together).
#
#SBATCH --job-name=gridmap-steer
#SBATCH --array=1-100
#SBATCH --cpus-per-task=2
#SBATCH --time=00:30:00
#SBATCH --output=gridmap-steer-%A_%a.out
##SBATCH --partition=YOUR_PARTITION
set -euo pipefail

: "${GRIDMAP:=gridmap}"
: "${SHARDS:=100}"
: "${PARTS:=parts}"
# The study's arguments (see `gridmap steer --help`); every part must get the same ones.
: "${PARTICLES:=2}"
: "${MODES:=3-12}"
: "${TRIALS:=100000}"
: "${POLICY:=lp,greedy}"
: "${SEED:=7}"
: "${TIMEOUT:=600s}"
# Further arguments, e.g. "--brownian on --tracking-noise 0.5um" or "--field device.csv".
: "${STEER_ARGS:=}"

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
echo "gridmap steer part $k/$SHARDS on $(hostname), threads: $RAYON_NUM_THREADS"
# shellcheck disable=SC2086 # STEER_ARGS is a list of words on purpose.
"$GRIDMAP" steer --trials "$TRIALS" --particles "$PARTICLES" --modes "$MODES" --policy "$POLICY" \
  --seed "$SEED" --timeout "$TIMEOUT" $STEER_ARGS \
  --shard "$k/$SHARDS" -o "$PARTS/part-$k.json"
