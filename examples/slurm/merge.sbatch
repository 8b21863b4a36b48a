#!/usr/bin/env bash
# The merge after sweep.sbatch: adds $PARTS/part-*.json up into $RESULT, which is then
# byte for byte what the unsharded `gridmap sweep --json` prints. Submit it to start once
# every part has succeeded:
#
#   jid=$(sbatch --parsable examples/slurm/sweep.sbatch)
#   sbatch --dependency=afterok:${jid%%;*} examples/slurm/merge.sbatch
#
# (--parsable prints "JOBID" or "JOBID;CLUSTER"; ${jid%%;*} keeps the id.)
# If a part fails, the dependency can never be met and --kill-on-invalid-dep below cancels
# this job at once instead of leaving it pending; rerun the failed part (`--array=17`, see
# sweep.sbatch) and submit the merge again. The merge itself refuses a missing, repeated or
# foreign part (one of another sweep), naming it, and writes nothing then.
#
# For a real cluster, change in the #SBATCH lines: the partition (remove one '#'), and --time
# if you have many thousand parts (the merge reads every part once; it takes seconds).
#
#SBATCH --job-name=gridmap-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --kill-on-invalid-dep=yes
#SBATCH --output=gridmap-merge-%j.out
##SBATCH --partition=YOUR_PARTITION
set -euo pipefail

# The binary and the parts' folder: the same as in sweep.sbatch.
: "${GRIDMAP:=gridmap}"
: "${PARTS:=parts}"
# The merged result (JSON), and optionally its table (CSV) and plot (PNG); set empty: none.
: "${RESULT:=sweep.json}"
: "${CSV=}"
: "${PLOT=sweep.png}"

command -v "$GRIDMAP" >/dev/null || {
  echo "error: gridmap binary '$GRIDMAP' not found on $(hostname): set GRIDMAP to its path" >&2
  exit 2
}
shopt -s nullglob
parts=("$PARTS"/part-*.json)
if ((${#parts[@]} == 0)); then
  echo "error: no parts (part-*.json) in $PARTS" >&2
  exit 2
fi
extra=()
[ -z "$CSV" ] || extra+=(--csv "$CSV")
[ -z "$PLOT" ] || extra+=(--plot "$PLOT")
"$GRIDMAP" merge "${parts[@]}" -o "$RESULT" "${extra[@]}"
