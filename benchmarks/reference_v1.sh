#!/usr/bin/env bash
# The built-in library as synthesis version 1 made it (commit 372de73, the reference the shipped low level learned
# from), for the control arm of gpu_low_ab.sh: that commit's `consjump motions synth`, run from a temporary git
# worktree, so a new checkout (whose git-ignored logs/ is empty) can rebuild the folder the arm carries.
# usage: bash benchmarks/reference_v1.sh [OUTDIR]   (default: logs/carry/builtin_g1 under the checkout)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUTDIR=$(realpath -m "${1:-$ROOT/logs/carry/builtin_g1}")
TREE=$(mktemp -d)
git -C "$ROOT" worktree add --quiet --detach "$TREE" 372de73 \
  || { rmdir "$TREE"; echo "reference_v1.sh: cannot check out commit 372de73 in $ROOT" \
         "(a clone with that history is needed)" >&2; exit 2; }
trap 'git -C "$ROOT" worktree remove --force "$TREE"' EXIT
rm -rf "$OUTDIR.partial"
cd /tmp && PYTHONPATH=$TREE python3 -m consjump motions synth --out "$OUTDIR.partial" > /dev/null
rm -rf "$OUTDIR" && mv "$OUTDIR.partial" "$OUTDIR"
echo "version 1 clips: $(ls "$OUTDIR" | wc -l) files in $OUTDIR"
