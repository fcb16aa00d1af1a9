#!/usr/bin/env bash
# Two low-level arms side by side on one device GPU, each continuing LOW with its own `train low` arguments, so a
# reference or reward change is judged against a control trained for the same time (TRAINING.md, session 18).
# It is gpu_arms.sh with two low-level arms: each has its own KEEP folder (/tmp/keep_a, /tmp/keep_b), so later calls
# resume each arm from its own newest checkpoint.
#   LOW        the low level both arms start from (default checkpoints/low/policy.pt); used while an arm has none kept
#   LOW_A, LOW_B  an arm's own start instead (e.g. its checkpoint from an earlier machine, carried back in)
#   A_EXTRA    `train low` arguments of arm a;  B_EXTRA  those of arm b
#   NUM_ENVS   worlds per arm (default 4096);  BUDGET_S  seconds per chunk
# Results: each arm's gpu_train_chunk.sh outputs, packed into $OUT/results_<arm>.tgz.
# usage: BUDGET_S=530 A_EXTRA="..." B_EXTRA="..." bash benchmarks/gpu_low_ab.sh   (run from /tmp)
set -uo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
LOW=${LOW:-$(dirname "$HERE")/checkpoints/low/policy.pt}
ARMS="a b" A_TASK=low B_TASK=low A_START=${LOW_A:-$LOW} B_START=${LOW_B:-$LOW} exec bash "$HERE/gpu_arms.sh"
