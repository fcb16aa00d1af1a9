#!/usr/bin/env bash
# Two resumable training chunks side by side on one device GPU (a 4096-world chunk of either level leaves the GPU
# idle between its kernel launches, so two processes share it well): the low level continues while the high level
# trains over a frozen low-level checkpoint. Each is benchmarks/gpu_train_chunk.sh with its own settings:
#   LOW_RESUME / HIGH_RESUME  checkpoint to continue from (else the newest one kept under /tmp/keep)
#   HIGH_LOW                  frozen low level for the high level (else the newest low-level checkpoint kept)
#   LOW_EXTRA                 more `train low` arguments, e.g. "--runner-set algorithm.entropy_coef=0.0"
#   HIGH_EXTRA                more `train high` arguments, e.g. "--fresh-critic" on the first chunk only (from a
#                             gate policy whose critic learnt other rewards, such as session 10's)
#   LOW_ENVS / HIGH_ENVS      worlds of each (default 4096 each)
#   BUDGET_S                  seconds for each chunk (both start together)
# Results: everything gpu_train_chunk.sh copies to $OUT, packed into $OUT/results_<arm>.tgz (side_by_side.sh).
# usage: BUDGET_S=420 [LOW_RESUME=...] [LOW_EXTRA=...] [HIGH_RESUME=...] [HIGH_LOW=...] [HIGH_EXTRA=...] bash benchmarks/gpu_pair_chunk.sh
set -uo pipefail
OUT=${OUT:?set OUT}
HERE=$(cd "$(dirname "$0")" && pwd)
STAGE=$(mktemp -d)
# shellcheck source=side_by_side.sh
source "$HERE/side_by_side.sh"
chunk_low() {
  OUT=$STAGE/low TASK=low NUM_ENVS=${LOW_ENVS:-4096} RESUME=${LOW_RESUME:-} ARGS="${LOW_EXTRA:-}" \
    bash "$HERE/gpu_train_chunk.sh"
}
chunk_high() {
  OUT=$STAGE/high TASK=high NUM_ENVS=${HIGH_ENVS:-4096} RESUME=${HIGH_RESUME:-} \
    ARGS="${HIGH_LOW:+--low $HIGH_LOW} ${HIGH_EXTRA:-}" bash "$HERE/gpu_train_chunk.sh"
}
side_by_side low high
