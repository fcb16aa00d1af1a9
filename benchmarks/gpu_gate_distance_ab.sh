#!/usr/bin/env bash
# Does the gate policy use the gate distance? Two resumable gate-policy chunks side by side on one device GPU, both
# over the same frozen low level: arm "spec" continues HIGH (SPEC's o_H), arm "dist" continues HIGH widened with
# the gate-distance input (consjump.training.widen; --set gate_distance_obs=true). Each is gpu_train_chunk.sh with
# its own KEEP folder, so later calls resume each arm from its own newest checkpoint (TRAINING.md, session 10).
#   HIGH       gate policy both arms start from (default checkpoints/high/policy.pt); used while an arm has nothing kept
#   LOW        frozen low level (default checkpoints/low/policy.pt)
#   NUM_ENVS   worlds per arm (default 4096);  BUDGET_S  seconds per chunk;  EXTRA  more `train high` arguments
#   LOW_EXTRA  if set, a third arm "low" continues the low level alongside with these `train low` arguments
#              (LOW_ENVS worlds, default 8192; KEEP /tmp/keep_low, from LOW until it has kept a checkpoint); the gate
#              arms stay over LOW
# Results: each arm's gpu_train_chunk.sh outputs, packed into $OUT/results_<arm>.tgz.
# The shipped gate policy's critic matches the default rewards.scale (session 41); from an older one, whose critic
# learnt unscaled returns (`train high` refuses it), the first chunk needs EXTRA="--fresh-critic", and later chunks
# resume each arm's own run and must not pass it again.
# usage: BUDGET_S=540 [EXTRA="--fresh-critic"] bash benchmarks/gpu_gate_distance_ab.sh   (run from /tmp)
set -uo pipefail
OUT=${OUT:?set OUT}
HERE=$(cd "$(dirname "$0")" && pwd)
REPO=$(dirname "$HERE")
HIGH=${HIGH:-$REPO/checkpoints/high/policy.pt}
LOW=${LOW:-$REPO/checkpoints/low/policy.pt}
STAGE=$(mktemp -d)
WIDE=/tmp/keep_dist_start/widened.pt  # a folder of its own: widen writes the config beside it
[ -f "$WIDE" ] || { mkdir -p "$(dirname "$WIDE")" && python3 -m consjump.training.widen "$HIGH" "$WIDE"; } || exit 2
# shellcheck source=side_by_side.sh
source "$HERE/side_by_side.sh"
chunk_spec() {
  OUT=$STAGE/spec KEEP=/tmp/keep_spec TASK=high START=$HIGH ARGS="--low $LOW ${EXTRA:-}" \
    bash "$HERE/gpu_train_chunk.sh"
}
chunk_dist() {
  OUT=$STAGE/dist KEEP=/tmp/keep_dist TASK=high START=$WIDE \
    ARGS="--low $LOW --set gate_distance_obs=true ${EXTRA:-}" bash "$HERE/gpu_train_chunk.sh"
}
arms=(spec dist)
if [ -n "${LOW_EXTRA:-}" ]; then
  chunk_low() {
    OUT=$STAGE/low KEEP=/tmp/keep_low TASK=low NUM_ENVS=${LOW_ENVS:-8192} START=$LOW ARGS="$LOW_EXTRA" \
      bash "$HERE/gpu_train_chunk.sh"
  }
  arms+=(low)
fi
side_by_side "${arms[@]}"
