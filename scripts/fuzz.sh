#!/usr/bin/env bash
# Longer fuzzing runs than the test suite's bounded smoke run. Owners add their fuzzers here.
set -euo pipefail
echo "fuzz: no fuzz targets yet" >&2
exit 2
