#!/usr/bin/env bash
# One resumable training chunk on the device machine (TRAINING.md): `consjump train low|high` for at most
# BUDGET_S seconds, stopped by SIGINT (which saves model_<it>.pt). Runs live under KEEP (default /tmp/keep, which
# the device machine keeps between calls while it stays warm); a chunk resumes from the newest checkpoint there
# (or from RESUME, e.g. a carried file after the machine went cold; START is used only while nothing is kept, so an
# A/B arm begins from its own file and later calls continue it). The newest run's last checkpoint, config and
# TensorBoard events are copied to $OUT/<task>/<run>/, the log to $OUT/train_<task>.log.
# SAVE_EVERY=N also saves a checkpoint every N iterations, which comes back as its actor alone, actor_<it>.pt (~0.8
# MB, against ~7 MB for a whole checkpoint; `eval`, `record` and `--low` take it, a resume does not): a long run can
# degrade (TRAINING.md, session 51), and only these let the judge find where.
# FIRST_ARGS are given only to the chunk that begins from START (nothing kept yet), for what must happen once per
# run, such as `--reset-action-std 0.1`: in ARGS it re-widened the noise at every call, so three calls of one run
# trained as three restarts (TRAINING.md, session 52).
# usage: TASK=low|high BUDGET_S=500 [NUM_ENVS=4096] [RESUME|START=path/model_N.pt] [ARGS="--set ..."] \
#        [FIRST_ARGS="..."] [SAVE_EVERY=N] bash benchmarks/gpu_train_chunk.sh
# TASK=high trains over the newest low-level checkpoint under KEEP unless ARGS gives --low.
# Run it from /tmp (cd there first): in the checkout's root, `python3 -m consjump` would import the source tree,
# whose kernels/ and scenes/ folders are only mapped into the package by the installed copy.
set -uo pipefail
OUT=${OUT:?set OUT}
TASK=${TASK:-low}
KEEP=${KEEP:-/tmp/keep}
mkdir -p "$OUT/$TASK" "$KEEP/$TASK"
newest() { ls -t "$KEEP/$1"/*/model_*.pt 2>/dev/null | head -1; }
RESUME=${RESUME:-$(newest "$TASK")}
FIRST=()
if [ -z "$RESUME" ]; then
  RESUME=${START:-}
  read -r -a FIRST <<< "${FIRST_ARGS:-}" && [ "${#FIRST[@]}" -gt 0 ] && echo "first chunk of the run: ${FIRST[*]}"
fi
RESUME_ARGS=()
if [ -n "$RESUME" ]; then RESUME_ARGS=(--checkpoint "$RESUME") && echo "resuming from $RESUME"
else echo "no RESUME, no checkpoint under $KEEP/$TASK and no START: training from scratch"; fi
LOW_ARGS=()
if [ "$TASK" = high ] && [[ "${ARGS:-}" != *--low* ]]; then
  LOW=$(newest low); [ -n "$LOW" ] || { echo "no low-level checkpoint under $KEEP/low: pass ARGS=--low FILE"; exit 2; }
  LOW_ARGS=(--low "$LOW") && echo "frozen low level: $LOW"
fi
# shellcheck disable=SC2086
timeout -s INT "${BUDGET_S:-500}" python3 -m consjump train "$TASK" --device "${DEVICE:-cuda}" \
  --num-envs "${NUM_ENVS:-4096}" --max-iterations 1000000 --run-name "${RUN_NAME:-gpu}" --log-root "$KEEP/$TASK" \
  --runner-set "save_interval=${SAVE_EVERY:-1000000}" "${RESUME_ARGS[@]}" "${LOW_ARGS[@]}" "${FIRST[@]}" ${ARGS:-} \
  > "$OUT/train_$TASK.log" 2>&1
status=$?
[ "$status" -eq 124 ] && status=0  # the budget ran out and SIGINT saved the checkpoint: the planned ending
last=$(newest "$TASK")
if [ -n "$last" ]; then
  run=$(dirname "$last"); dest="$OUT/$TASK/$(basename "$run")"; mkdir -p "$dest"
  for ckpt in "$run"/model_*.pt; do
    [ "$ckpt" = "$last" ] || python3 -c 'import sys, torch; c = torch.load(sys.argv[1], weights_only=True)
torch.save({"actor_state_dict": c["actor_state_dict"], "iter": c["iter"]}, sys.argv[2])' "$ckpt" \
      "$dest/actor_$(basename "$ckpt" .pt | cut -d_ -f2).pt"
  done
  cp "$last" "$run/config.json" "$dest/"; cp "$run"/events.out.tfevents.* "$dest/" 2>/dev/null
fi
grep -E "Learning iteration|Mean reward|Mean episode length|/reward/|/termination/|amp_d_|style|interrupted" \
  "$OUT/train_$TASK.log" | tail -30
exit $status
