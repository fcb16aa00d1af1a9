#!/usr/bin/env bash
# Carry Warp's kernel cache across device machines: a fresh machine spends 95 s (bench) to over 200 s (`train high`,
# whose gate bars add MuJoCo Warp collision kernels) compiling before the first step, out of a 30-minute budget.
#   save DIR:    pack $WARP_CACHE_PATH into DIR/warp_cache.tgz.part-* (15 MiB each: $OUT takes files of <= 16 MiB)
#   restore DIR: unpack those parts into $WARP_CACHE_PATH (a missing DIR or no parts: nothing to do)
# Kernels whose source changed since the save compile again; the rest (most of MuJoCo Warp's) load from the cache.
set -euo pipefail
CACHE=${WARP_CACHE_PATH:?set WARP_CACHE_PATH (.device/env.sh does)}
case "${1:-}" in
  save)
    # packed beside DIR's parts first: a failed save leaves the previous parts as they were
    mkdir -p "$2" && staging=$(mktemp -d "$2/.save.XXXXXX") && trap 'rm -rf "$staging"' EXIT
    tar czf - -C "$CACHE" . | split -b 15M -d - "$staging/warp_cache.tgz.part-"
    rm -f "$2"/warp_cache.tgz.part-* && mv "$staging"/warp_cache.tgz.part-* "$2"/
    du -ch "$2"/warp_cache.tgz.part-* | tail -1 ;;
  restore)
    shopt -s nullglob; parts=("${2:?restore DIR}"/warp_cache.tgz.part-*)
    [ ${#parts[@]} -gt 0 ] || { echo "no warp cache parts in $2"; exit 0; }
    mkdir -p "$CACHE" && cat "${parts[@]}" | tar xzf - -C "$CACHE"
    echo "restored $(find "$CACHE" -type f | wc -l) cached files from ${#parts[@]} parts" ;;
  *) echo "usage: WARP_CACHE_PATH=... bash benchmarks/warp_cache.sh save|restore DIR" >&2; exit 2 ;;
esac
