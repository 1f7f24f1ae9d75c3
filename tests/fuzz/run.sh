#!/usr/bin/env bash
# A short fuzz run of the native interchange reader (libFuzzer + AddressSanitizer, Debian's
# clang-14 and libclang-rt-14-dev). Seeds: the bundled scenes' interchange. New crashes land
# in tests/fuzz/crashes/, where tests/test_fuzz_regressions.py replays them on the real binary.
#   bash tests/fuzz/run.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
work=build/fuzz
mkdir -p "$work/corpus" tests/fuzz/crashes
clang++-14 -std=c++17 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -Irenderers/native_common \
  tests/fuzz/fuzz_interchange.cpp renderers/native_common/scene_io.cpp -o "$work/fuzz_interchange"
.venv/bin/python tests/fuzz/make_corpus.py "$work/corpus"
"$work/fuzz_interchange" "$work/corpus" -max_total_time="$seconds" -max_len=262144 \
  -artifact_prefix=tests/fuzz/crashes/ -print_final_stats=1
