# Sourced by gpu_pair_chunk.sh and gpu_gate_distance_ab.sh: training chunks side by side on one device GPU.
# side_by_side A B [C ..] runs the caller's functions chunk_A, chunk_B, .. at once, each one gpu_train_chunk.sh
# call with its own settings writing under $STAGE/<arm>, then prints every summary, packs each arm's folder and
# summary into $OUT/results_<arm>.tgz (one file per arm: $OUT takes few, each at most 16 MiB) and succeeds only if
# every chunk did.
side_by_side() {
  local arm i arms=("$@") pids=() failed=0
  for arm in "${arms[@]}"; do "chunk_$arm" > "$STAGE/summary_$arm.txt" 2>&1 & pids+=($!); done
  for i in "${!pids[@]}"; do
    wait "${pids[$i]}" || { failed=1; echo "${arms[$i]} failed"; }
  done
  for arm in "${arms[@]}"; do echo "== $arm"; tail -12 "$STAGE/summary_$arm.txt"; done
  for arm in "${arms[@]}"; do
    tar czf "$OUT/results_$arm.tgz" -C "$STAGE" "$arm" "summary_$arm.txt" && du -h "$OUT/results_$arm.tgz"
  done
  [ "$failed" -eq 0 ]
}
