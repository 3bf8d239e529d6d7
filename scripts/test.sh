#!/usr/bin/env bash
# The README's test command: set up, build, run every test; then rebuild the
# core + app under AddressSanitizer/UBSan and run the bad-input tests there.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
source scripts/ccache_env.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"

# Sanitizer tree: everything but the network (libtorch is not built with ASan).
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCALICA_SANITIZE=ON \
  -DCALICA_BUILD_NET=OFF -DCALICA_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j"$(nproc)"
# Leak checking off: PCL/VTK and OpenCV keep process-lifetime singletons that
# LeakSanitizer reports; we check for crashes and UB, not those.
ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure --no-tests=error -L badinput
# The libFuzzer targets (fuzz/, clang ASan/UBSan): a smoke run of 5 s per
# target; scripts/fuzz.sh SECONDS for a long run (README, "Reliability").
scripts/fuzz.sh 5
echo "test: all tests passed"
