#!/usr/bin/env bash
# Runs every benchmark program build/bin/bench_* and writes docs/benchmarks.md.
# Each benchmark has a description beside its source, bench/<name>.md (what is measured, the
# targets, how to read the figures); its output is pasted under it as measured in this run.
# ./run bench [NAME...] runs only the named benchmarks (e.g. ./run bench kinematics) and still
# rewrites their sections, keeping the sections of the others from the previous file.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${REBARCELL_BUILD_DIR:-build}
OUT=docs/benchmarks.md
mkdir -p docs/benchmarks.d "$BUILD/bench-out"

names=("$@")
if ((${#names[@]} == 0)); then
  for b in "$BUILD"/bin/bench_*; do names+=("$(basename "$b" | sed 's/^bench_//')"); done
fi

machine="$(nproc) cores, $(free -g | awk '/Mem:/{print $2}') GiB, $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
for n in "${names[@]}"; do
  bin="$BUILD/bin/bench_$n"
  [[ -x $bin ]] || { echo "bench: no $bin" >&2; exit 1; }
  echo "bench: $n"
  log="$BUILD/bench-out/$n.txt"
  # Google Benchmark programs accept --benchmark_* flags; custom bench programs ignore them.
  # Colour codes are stripped so that the pasted output reads as plain text.
  load_before=$(cut -d' ' -f1-3 /proc/loadavg)
  "$bin" 2>&1 | sed -e "s/\x1b\[[0-9;]*m//g" > "$log"
  [[ ${PIPESTATUS[0]} -eq 0 ]] || { echo "bench: $n failed, see $log" >&2; cat "$log" >&2; exit 1; }
  {
    echo "## $n"
    echo
    [[ -f bench/$n.md ]] && { cat "bench/$n.md"; echo; }
    echo "Measured $(date -u +%Y-%m-%d) on $machine with \`./run bench $n\`"
    echo "(load average before the run $load_before, after it $(cut -d' ' -f1-3 /proc/loadavg): other work on"
    echo "the machine inflates wall times, CPU times much less):"
    echo
    echo '```'
    cat "$log"
    echo '```'
    echo
  } > "docs/benchmarks.d/$n.md"
done

{
  echo "# Benchmarks"
  echo
  echo "Written by \`./run bench\` (scripts/bench.sh); each section by \`./run bench NAME\`."
  echo "This machine is shared and noisy: compare figures measured side by side in one run, as"
  echo "ratios, rather than absolute times across runs."
  echo
  for f in docs/benchmarks.d/*.md; do [[ -f $f ]] && cat "$f"; done
} > "$OUT"
echo "bench: wrote $OUT"
