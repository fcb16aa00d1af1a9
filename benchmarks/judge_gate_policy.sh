#!/usr/bin/env bash
# Everything a gate policy is judged by before it ships (TRAINING.md, session 41), on the CPU, two runs at a time:
# `consjump eval gate` on the random suite (1000 gates, seeds 0 and 1), the lateral suite on seeds 0 .. 7 (sixteen
# trials give a 95% interval ~40 points wide, so one seed cannot rank two policies) and the height and moving suites
# (seeds 0 and 1), then one line per run and the lateral total. Each run writes OUTDIR/<suite>_seed<N>.txt and its
# report and plots under OUTDIR/<suite>_seed<N>/. Run it for the shipped policy too: the rollouts are chaotic, so
# figures from another CPU do not compare.
# usage: bash benchmarks/judge_gate_policy.sh CKPT LOW OUTDIR   (~11 min on two cores)
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: bash benchmarks/judge_gate_policy.sh CKPT LOW OUTDIR" >&2; exit 2; }
CKPT=$(realpath -m "$1"); LOW=$(realpath -m "$2"); OUTDIR=$3
for f in "$CKPT" "$LOW"; do [ -f "$f" ] || { echo "judge_gate_policy.sh: no checkpoint file $f" >&2; exit 2; }; done
mkdir -p "$OUTDIR"; OUTDIR=$(realpath "$OUTDIR")
cd /tmp  # the installed package, not the source tree (gpu_train_chunk.sh says why)
evaluate() {  # evaluate SUITE SEED [more eval gate arguments]
  local run="$OUTDIR/$1_seed$2"
  python3 -m consjump eval gate "$CKPT" --low "$LOW" --suite "$1" --seed "$2" --out "$run" "${@:3}" > "$run.txt" 2>&1
}
pair() {  # pair SUITE SEED_A SEED_B [more eval gate arguments]: two seeds at once, one per core
  evaluate "$1" "$2" "${@:4}" & local a=$!
  evaluate "$1" "$3" "${@:4}" & local b=$! status=0
  wait $a || status=$?  # wait for both, so a failed seed leaves no run behind
  wait $b && return $status
}
pair random 0 1 --episodes 1000 --num-envs 500
for seeds in "0 1" "2 3" "4 5" "6 7"; do pair lateral $seeds; done
pair height 0 1
pair moving 0 1
echo "== $CKPT over $LOW"
for run in "$OUTDIR"/*_seed*.txt; do printf '%-14s %s\n' "$(basename "$run" .txt)" "$(grep -E '^(random|lateral|height|moving) ' "$run")"; done
grep -ohE '^lateral +success [0-9]+' "$OUTDIR"/lateral_seed*.txt | awk '{n += $3} END {print "lateral, seeds 0 .. 7: " n " of " 16 * NR}'
