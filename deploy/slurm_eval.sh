#!/usr/bin/env bash
# The paper's experiment as a Slurm job array: each array task runs one shard of `asv eval`
# (every N-th (model, policy, scenario) episode), then one dependent job merges the shards into
# the tables and figures of a single run. Run from the repository root on the login node:
#
#   SHARDS=20 OUT=/scratch/$USER/eval_$(date +%F) deploy/slurm_eval.sh [asv eval options...]
#
# e.g. `deploy/slurm_eval.sh --episodes 1000` (3 models x 5 policies x 1000 scenarios = 15,000
# missions). The released binary (`cargo build --release -p asv`) and the repository (params/,
# models/) must be on a filesystem the compute nodes share; ASV_MODELS may point elsewhere.
set -euo pipefail
SHARDS=${SHARDS:-10}
OUT=${OUT:?set OUT to a shared directory for the shards and the merged result}
ASV=${ASV:-$PWD/target/release/asv}
CPUS=${CPUS:-2}
[ -x "$ASV" ] || { echo "no asv executable at $ASV (cargo build --release -p asv)" >&2; exit 1; }
mkdir -p "$OUT/logs"
extra=""
if [ $# -gt 0 ]; then extra=$(printf ' %q' "$@"); fi
array=$(sbatch --parsable --array=1-"$SHARDS" --cpus-per-task="$CPUS" \
    --job-name=asv-eval --output="$OUT/logs/shard_%a.log" \
    --wrap="cd $(printf %q "$PWD") && RAYON_NUM_THREADS=$CPUS $(printf %q "$ASV") eval --shard \${SLURM_ARRAY_TASK_ID}/$SHARDS --out $(printf %q "$OUT")/shard_\${SLURM_ARRAY_TASK_ID}$extra")
sbatch --dependency=afterok:"$array" --job-name=asv-eval-merge --output="$OUT/logs/merge.log" \
    --wrap="$(printf %q "$ASV") eval merge $(printf %q "$OUT")/shard_* --out $(printf %q "$OUT")/merged"
echo "submitted $SHARDS shards (job $array) and their merge into $OUT/merged"
