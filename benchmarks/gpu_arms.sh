#!/usr/bin/env bash
# Any mix of training arms side by side on one device GPU, each continuing its own checkpoint with its own
# arguments, so several changes are tried in one device call (TRAINING.md, session 49). Each arm is
# gpu_train_chunk.sh with its own KEEP folder (/tmp/keep_<arm>), so later calls resume each arm from its own newest
# checkpoint. For each arm X named in ARMS (lower case):
#   X_TASK   low or high
#   X_START  the checkpoint it begins from while nothing is kept for it (e.g. checkpoints/low/policy.pt)
#   X_EXTRA  its `train low|high` arguments; a high arm names its frozen low level here with --low FILE
#   X_FIRST  (optional) arguments for its first chunk only, while nothing is kept for it (gpu_train_chunk.sh's
#            FIRST_ARGS), e.g. "--reset-action-std 0.1"
#   NUM_ENVS worlds per arm (default 4096);  BUDGET_S  seconds per chunk (all arms start together)
#   SAVE_EVERY (optional) an actor-only file every N iterations per arm, as in gpu_train_chunk.sh
# Results: each arm's gpu_train_chunk.sh outputs, packed into $OUT/results_<arm>.tgz.
# usage: ARMS="a b" A_TASK=low A_START=... A_EXTRA="..." B_TASK=high ... BUDGET_S=530 bash benchmarks/gpu_arms.sh
#        (run from /tmp)
set -uo pipefail
OUT=${OUT:?set OUT}
HERE=$(cd "$(dirname "$0")" && pwd)
STAGE=$(mktemp -d)
# shellcheck source=side_by_side.sh
source "$HERE/side_by_side.sh"
read -r -a arms <<< "${ARMS:?set ARMS, e.g. ARMS=\"a b\"}"
for arm in "${arms[@]}"; do
  task="${arm^^}_TASK" start="${arm^^}_START" extra="${arm^^}_EXTRA" first="${arm^^}_FIRST"
  [[ "${!task:-}" == low || "${!task:-}" == high ]] || { echo "$task must be low or high, got '${!task:-}'"; exit 2; }
  eval "chunk_$arm() { OUT=\$STAGE/$arm KEEP=/tmp/keep_$arm TASK=${!task} START='${!start:-}' \
    ARGS=\"\${${extra}:-}\" FIRST_ARGS=\"\${${first}:-}\" bash \"\$HERE/gpu_train_chunk.sh\"; }"
done
side_by_side "${arms[@]}"
