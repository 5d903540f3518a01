#!/usr/bin/env bash
# Builds the IFC fuzzer with clang (libFuzzer + AddressSanitizer + UBSan) straight from the
# reader sources, seeds a corpus in the build directory with the shared IFC files (never in the
# repository) and runs it for a bounded time.
# usage: build_and_run.sh SOURCE_DIR BUILD_DIR SHARED_IFC_DIR SECONDS
set -euo pipefail
src=$1; out=$2; ifc=$3; secs=$4
mkdir -p "$out"
bin=$out/ifc_fuzz
sources=(
  "$src/tests/fuzz/ifc_fuzz.cc"
  "$src/core/formats/step_reader.cc" "$src/core/formats/ifc_import.cc"
  "$src/core/formats/ifc_geometry.cc"
  "$src/core/model/rebar.cc" "$src/core/model/cage.cc"
  "$src/core/geometry/polyline.cc" "$src/core/geometry/rigid_transform.cc"
)
newest=0
for s in "${sources[@]}" "$src"/core/formats/step_reader.h "$src"/core/formats/ifc_import.h \
         "$src"/core/formats/ifc_geometry.h; do
  t=$(stat -c %Y "$s"); ((t > newest)) && newest=$t
done
if [[ ! -x $bin ]] || (( $(stat -c %Y "$bin") < newest )); then
  echo "fuzz: building $bin with ${FUZZ_CXX:-clang++}"
  "${FUZZ_CXX:-clang++}" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -I"$src" -I/usr/include/eigen3 "${sources[@]}" -o "$bin.tmp"
  mv "$bin.tmp" "$bin"
fi
corpus=$out/corpus
mkdir -p "$corpus"
if [[ -d $ifc ]]; then
  for f in "$ifc"/*.ifc; do cp -n "$f" "$corpus/" 2>/dev/null || true; done
else
  echo "fuzz: $ifc is absent; running without the seed corpus"
fi
mkdir -p "$out/artifacts"
cd "$out"
exec "$bin" -max_total_time="$secs" -max_len=1048576 -rss_limit_mb=2048 -timeout=20 \
  -artifact_prefix="$out/artifacts/" -print_final_stats=1 "$corpus"
