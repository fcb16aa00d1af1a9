#!/usr/bin/env bash
# How a low level leaps and what its leap clears, the judge of a low-level arm (TRAINING.md, sessions 17 .. 19): for
# each speed, `consjump record` runs CKPT straight ahead (16 worlds x 6 s, no lateral or yaw command), then
# leap_limits.py reports its flights and motor line and bar_clearance.py the lower edge a best-placed gate may have,
# the first 2 s (the start from rest) left out. The rollouts stay in OUTDIR/<name>_<speed>.npz for `consjump view`.
# Runs on the CPU (~1 min per speed) or, with DEVICE=cuda, on the device machine right after a training chunk.
# usage: [DEVICE=cpu] bash benchmarks/leap_report.sh CKPT OUTDIR [SPEED ...]   (default speeds: 1.6 2.4)
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: bash benchmarks/leap_report.sh CKPT OUTDIR [SPEED ...]" >&2; exit 2; }
CKPT=$(realpath -m "$1"); OUTDIR=$2; shift 2
[ -f "$CKPT" ] || { echo "leap_report.sh: no checkpoint file $CKPT" >&2; exit 2; }
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUTDIR"; OUTDIR=$(realpath "$OUTDIR")
name=$(basename "$CKPT" .pt)
cd /tmp  # the installed package, not the source tree (gpu_train_chunk.sh says why)
speeds=("$@"); [ ${#speeds[@]} -gt 0 ] || speeds=(1.6 2.4)
for speed in "${speeds[@]}"; do
  rollout="$OUTDIR/${name}_$speed.npz"
  python3 -m consjump record "$CKPT" --device "${DEVICE:-cpu}" --num-worlds 16 --seconds 6 \
    --set "commands.v_x=($speed,$speed)" --set "commands.v_y=(0,0)" --set "commands.w_z=(0,0)" \
    --out "$rollout" > /dev/null
  echo "== $CKPT at $speed m/s"
  python3 "$HERE/leap_limits.py" "$rollout" --skip-s 2
  python3 "$HERE/bar_clearance.py" "$rollout" --skip-s 2
done
