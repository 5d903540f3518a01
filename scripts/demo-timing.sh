#!/usr/bin/env bash
# scripts/demo-timing.sh TREE BUILD PORT LABEL [CAGE]: times the demo of a source tree — runs
# TREE/scripts/demo.sh CAGE (default rc1) with the binaries of BUILD (relative: inside TREE) on
# PORT, and prints, in wall seconds since its start, when the planning's last bar finished, when
# the plan was approved, when the cell had checked the program and when the first bar was placed,
# with the CPU seconds of the server and the cell at those moments and the load average; then
# stops the demo. Run it for two trees one after the other to compare them on the same machine
# (docs/cell-simulator.md, "The demo"). Wall times depend on what else runs: read the CPU times.
set -u
TREE=$1 BUILD=$2 PORT=$3 LABEL=$4 CAGE=${5:-rc1}
BUILD=$(cd "$TREE" && realpath -m "$BUILD")  # a relative BUILD is inside TREE
OUT=$BUILD/demo-timing-$LABEL
rm -rf "$OUT" && mkdir -p "$OUT"
cpu() { [[ -n $1 ]] && awk '{printf "%.1f", ($14 + $15) / 100}' "/proc/$1/stat" 2> /dev/null || echo "?"; }
T0=$(date +%s.%N)
since() { awk -v a="$T0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
(cd "$TREE" && REBARCELL_BUILD_DIR=$BUILD REBARCELL_DEMO_PORT=$PORT exec setsid scripts/demo.sh "$CAGE") > "$OUT/demo.out" 2>&1 &
DEMO=$!
CELL_LOG=$BUILD/demo/cell.log
server="" cell="" planned="" approved="" checked="" placed=""
for _ in $(seq 12000); do
  [[ -z $server ]] && server=$(pgrep -P "$DEMO" -f rebarcell-server | head -1)
  if [[ -z $planned ]] && grep -Eq ' ([1-9][0-9]*)/\1 ' "$OUT/demo.out"; then planned="$(since) s (server $(cpu "$server") s CPU)"; fi
  if [[ -z $approved ]] && grep -q "and approved" "$OUT/demo.out"; then approved="$(since) s (server $(cpu "$server") s CPU)"; fi
  [[ -n $approved && -z $cell ]] && cell=$(pgrep -P "$DEMO" -f rebarcell-cell | head -1)
  if [[ -n $approved && -z $checked ]] && grep -q "checked; starting it" "$CELL_LOG" 2> /dev/null; then checked="$(since) s (cell $(cpu "$cell") s CPU)"; fi
  if [[ -n $checked ]] && grep -q " bar_placed" "$CELL_LOG" 2> /dev/null; then
    placed="$(since) s (server $(cpu "$server") s, cell $(cpu "$cell") s CPU)"
    break
  fi
  grep -q "does NOT verify\|^demo: .*the planning job" "$OUT/demo.out" && break
  sleep 0.05
done
echo "$LABEL: last bar planned ${planned:-?}; approved ${approved:-?}; cell checked the program ${checked:-?}; first bar placed ${placed:-?}; load $(cut -d' ' -f1-3 /proc/loadavg)"
kill -TERM -- "-$DEMO" 2> /dev/null
wait "$DEMO" 2> /dev/null
cp "$CELL_LOG" "$OUT/" 2> /dev/null || true
