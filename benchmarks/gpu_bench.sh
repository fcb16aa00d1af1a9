#!/usr/bin/env bash
# The GPU benchmark of BENCHMARKS.md: `consjump bench` at 1024 / 4096 / 8192 / 16384 worlds, JSON into $OUT.
set -euo pipefail
OUT=${OUT:-out}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
for n in ${SIZES:-1024 4096 8192 16384}; do
  python3 -m consjump bench --device cuda --num-envs "$n" --steps "${STEPS:-200}" --out "$OUT/bench_$n.json" \
    > "$OUT/bench_$n.log" 2>&1
  python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(sys.argv[2], {k: r[k] for k in ('compile_and_build_s','bare_solver_env_steps_per_s','full_env_steps_per_s','full_over_bare','gpu_mem_mib_per_1000_worlds')})" "$OUT/bench_$n.json" "$n"
done
