#!/usr/bin/env bash
# Everything a low-level arm is judged by, in the order TRAINING.md (sessions 23 .. 25) reads it, on the CPU:
# the posture gap to the reference's fastest jump and the discriminator's D (amp_style_by_gait.py), the task terms
# per step at 2.2 .. 2.4 m/s without action noise (low_reward_by_action_noise.py), the leap report
# (leap_report.sh), `consjump eval low` and the shipped gate policy over the arm on 1000 random gates, seeds 0 and
# 1. Each step writes one text file in OUTDIR, so a long run can be read as it goes.
# usage: bash benchmarks/judge_low_arm.sh CKPT MOTIONS GAP_CLIP OUTDIR   (e.g. ... logs/carry/v3_leaps leap_2.4 ...)
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: bash benchmarks/judge_low_arm.sh CKPT MOTIONS GAP_CLIP OUTDIR" >&2; exit 2; }
CKPT=$(realpath -m "$1"); MOTIONS=$(realpath -m "$2"); GAP=$3; OUTDIR=$4
[ -f "$CKPT" ] || { echo "judge_low_arm.sh: no checkpoint file $CKPT" >&2; exit 2; }
[ -e "$MOTIONS" ] || { echo "judge_low_arm.sh: no motion library $MOTIONS" >&2; exit 2; }
HERE=$(cd "$(dirname "$0")" && pwd); ROOT=$(dirname "$HERE")
mkdir -p "$OUTDIR"; OUTDIR=$(realpath "$OUTDIR")
cd /tmp  # the installed package, not the source tree (gpu_train_chunk.sh says why)
python3 "$HERE/amp_style_by_gait.py" "$CKPT" --motions "$MOTIONS" --gap "$GAP" > "$OUTDIR/gap.txt"
python3 "$HERE/low_reward_by_action_noise.py" "$CKPT" --noise-std 0 --set "commands.v_x=(2.2,2.4)" \
  > "$OUTDIR/reward_terms.txt"
bash "$HERE/leap_report.sh" "$CKPT" "$OUTDIR/leap" > "$OUTDIR/leap.txt"
python3 -m consjump eval low "$CKPT" --seed 0 > "$OUTDIR/eval_low.txt"
for seed in 0 1; do
  python3 -m consjump eval gate "$ROOT/checkpoints/high/policy.pt" --low "$CKPT" --suite random --episodes 1000 \
    --num-envs 500 --seed "$seed" > "$OUTDIR/eval_gate_seed$seed.txt"
done
echo "judge_low_arm.sh: $CKPT judged in $OUTDIR"
