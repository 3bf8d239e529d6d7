#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang-14, ASan + UBSan, no libtorch)
# into build-fuzz/ and runs each for SECONDS (default 60), one after the other.
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 5 (CI smoke)
# Working corpora live in $CALICA_FUZZ_WORK/<target> (default /tmp/calica-fuzz,
# kept between runs); fuzz/corpus/<target> holds the committed seeds and is
# only read. Crash, leak, timeout (> 1 s) and out-of-memory (> 2 GB) inputs
# are saved as $CALICA_FUZZ_WORK/artifacts/<target>/{crash,leak,timeout,oom}-*
# and make the script exit 1; rerun one with build-fuzz/fuzz/<target> FILE.
# Prints one line per target: executions, executions/s, coverage, findings.
# CALICA_FUZZ_KEEP_GOING=1: libFuzzer's fork mode with one worker, which goes
# on after a finding (each is saved; the line counts them) instead of
# stopping the target at the first one.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
[[ "$seconds" =~ ^[0-9]+$ ]] && ((seconds > 0)) || { echo "fuzz: SECONDS must be a positive integer" >&2; exit 2; }
work=${CALICA_FUZZ_WORK:-/tmp/calica-fuzz}
build=build-fuzz
jobs=${CALICA_FUZZ_JOBS:-2}

for tool in clang-14 clang++-14; do
  command -v "$tool" >/dev/null || { echo "fuzz: $tool missing (Debian: clang-14 libclang-rt-14-dev)" >&2; exit 2; }
done

source scripts/ccache_env.sh
# -O1 with assertions (no NDEBUG): libFuzzer's usual trade of speed for checks.
mkdir -p "$work/logs"
if ! CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCALICA_SANITIZE=ON -DCALICA_BUILD_NET=OFF -DCALICA_BUILD_TESTS=OFF -DCALICA_BUILD_BENCH=OFF \
  -DCALICA_FUZZ=ON >"$work/logs/configure.log" 2>&1; then
  tail -40 "$work/logs/configure.log" >&2
  echo "fuzz: configure failed (log $work/logs/configure.log)" >&2
  exit 2
fi
if ! cmake --build "$build" --target calica_fuzz -j"$jobs" >"$work/logs/build.log" 2>&1; then
  tail -40 "$work/logs/build.log" >&2
  echo "fuzz: build failed (log $work/logs/build.log)" >&2
  exit 2
fi

if (($#)); then
  targets=("$@")
else
  mapfile -t targets < <(sed -n 's/^calica_fuzz_target(\([a-z0-9_]*\).*/\1/p' fuzz/CMakeLists.txt)
fi

export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=0:handle_abort=1:symbolize=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

keep_going=${CALICA_FUZZ_KEEP_GOING:-0}
printf '%-26s %12s %9s %7s %9s  %s\n' target executions exec/s cov findings result
failed=0
for t in "${targets[@]}"; do
  bin="$build/fuzz/$t"
  [ -x "$bin" ] || { echo "fuzz: no target $bin" >&2; exit 2; }
  mkdir -p "$work/$t" "$work/artifacts/$t"
  log="$work/logs/$t.log"
  args=(-max_total_time="$seconds" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1
        -artifact_prefix="$work/artifacts/$t/")
  [ -f "fuzz/dict/$t.dict" ] && args+=(-dict="fuzz/dict/$t.dict")
  ((keep_going)) && args+=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  marker="$work/artifacts/$t/.run-start"
  touch "$marker"
  rc=0
  begin=$SECONDS
  "$bin" "${args[@]}" "$work/$t" "fuzz/corpus/$t" >"$log" 2>&1 || rc=$?
  elapsed=$((SECONDS - begin))
  found=$(find "$work/artifacts/$t" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) \
          -newer "$marker" | wc -l)
  if ((keep_going)); then  # fork mode: "#N: cov: C ft: .. exec/s .."
    last=$(grep -E '^#[0-9]+: cov:' "$log" | tail -1)
    execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
    cov=$(sed -E 's/.* cov: ([0-9]+) .*/\1/' <<<"$last")
    rate=$((${execs:-0} / (elapsed > 0 ? elapsed : 1)))
  else
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  fi
  result=ok
  if ((rc != 0 || found > 0)); then
    failed=1
    kind=$(grep -m1 -o -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer): [A-Za-z-]+( [a-z-]+)?' "$log" | sed 's/ERROR: //' || true)
    [ -z "$kind" ] && kind=$(grep -m1 -o -E 'runtime error: .{0,50}' "$log" || true)
    result="FAIL rc=$rc first: ${kind:-see log}; inputs in $work/artifacts/$t/, log $log"
  fi
  printf '%-26s %12s %9s %7s %9s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "$found" "$result"
done
exit "$failed"
