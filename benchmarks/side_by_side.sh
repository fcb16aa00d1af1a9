# Sourced by gpu_pair_chunk.sh and gpu_gate_distance_ab.sh: two training chunks side by side on one device GPU.
# side_by_side A B runs the caller's functions chunk_A (in the background) and chunk_B, each one gpu_train_chunk.sh
# call with its own settings writing under $STAGE, then prints both summaries, packs $STAGE into $OUT/results.tgz
# (one file: $OUT takes few) and succeeds only if both chunks did.
side_by_side() {
  local a=$1 b=$2 a_pid a_status b_status
  "chunk_$a" > "$STAGE/summary_$a.txt" 2>&1 &
  a_pid=$!
  "chunk_$b" > "$STAGE/summary_$b.txt" 2>&1
  b_status=$?
  wait "$a_pid"; a_status=$?
  for t in "$a" "$b"; do echo "== $t"; tail -12 "$STAGE/summary_$t.txt"; done
  tar czf "$OUT/results.tgz" -C "$STAGE" . && du -h "$OUT/results.tgz"
  echo "$a exit $a_status, $b exit $b_status"
  [ "$a_status" -eq 0 ] && [ "$b_status" -eq 0 ]
}
