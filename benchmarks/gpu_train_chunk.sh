#!/usr/bin/env bash
# One resumable training chunk on the device machine (TRAINING.md): `consjump train low|high` for at most
# BUDGET_S seconds, stopped by SIGINT (which saves model_<it>.pt), into $OUT/<task>/<run>/, log in $OUT/train.log.
# usage: TASK=low BUDGET_S=500 [RESUME=path/model_N.pt] [ARGS="--set ..."] bash benchmarks/gpu_train_chunk.sh
# Run it from /tmp (cd there first): in the checkout's root, `python3 -m consjump` would import the source tree,
# whose kernels/ and scenes/ folders are only mapped into the package by the installed copy.
set -uo pipefail
OUT=${OUT:?set OUT}
TASK=${TASK:-low}
mkdir -p "$OUT"
RESUME_ARGS=()
[ -n "${RESUME:-}" ] && RESUME_ARGS=(--checkpoint "$RESUME")
# shellcheck disable=SC2086
timeout -s INT "${BUDGET_S:-500}" python3 -m consjump train "$TASK" --device "${DEVICE:-cuda}" \
  --num-envs "${NUM_ENVS:-8192}" --max-iterations 1000000 --run-name "${RUN_NAME:-gpu}" --log-root "$OUT/$TASK" \
  --runner-set save_interval=1000000 "${RESUME_ARGS[@]}" ${ARGS:-} > "$OUT/train.log" 2>&1
status=$?
[ "$status" -eq 124 ] && status=0  # the budget ran out and SIGINT saved the checkpoint: the planned ending
grep -E "Learning iteration|Mean reward|Mean episode length|/reward/|/termination/|amp_d_|interrupted" \
  "$OUT/train.log" | tail -24
exit $status
