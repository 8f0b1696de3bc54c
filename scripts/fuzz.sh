#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (CMake preset `fuzz`: the `asan`
# build, clang with ASan + UBSan, where the suite is built too; missing packages
# are installed through scripts/setup.sh) and runs
# every target for a bounded time on a copy of its seed corpus. Exits nonzero
# if any target reports a crash, hang, leak, out-of-memory or sanitizer error,
# naming the target, its log and the reproducer libFuzzer saved.
#   usage: scripts/fuzz.sh [seconds per target]     (default 30, or $ATC_FUZZ_SECONDS)
#   env:   ATC_FUZZ_TARGETS="csv plan"  run only these targets
#          ATC_FUZZ_JOBS=2               run this many targets at once (default 1)
#          ATC_FUZZ_SEED=1               libFuzzer's -seed (default: a random seed per run);
#                                        .ci/run fixes it so that a commit's CI run can be
#                                        repeated here (same mutations, as far as time allows)
# Per target, tests/fuzz/<target>.dict and tests/fuzz/<target>.options (one
# libFuzzer flag per line, e.g. -max_len=2048; later flags win) are used when present.
# Work files (corpus copies, logs, crash artifacts) go to build/asan/fuzz-run/;
# nothing is written into the source tree. A reproducer that found a real bug
# belongs in tests/fuzz/regressions/<target>/ once the bug is fixed.
set -euo pipefail
seconds=${1:-${ATC_FUZZ_SECONDS:-30}}
parallel=${ATC_FUZZ_JOBS:-1}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

start=$SECONDS
bash scripts/setup.sh fuzz
build_s=$((SECONDS - start))

bin=build/asan/tests/fuzz
run=build/asan/fuzz-run
read -r -a targets <<<"${ATC_FUZZ_TARGETS:-$(tr '\n' ' ' <"$bin/fuzz_targets.txt")}"
rm -rf "$run"
mkdir -p "$run/tmp"
export TMPDIR=$root/$run/tmp  # Scratch files of the file-based targets.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# run_one <target>: fuzzes one target; writes its exit status to $run/<target>/status.
run_one() {
  local t=$1 dir=$run/$1
  mkdir -p "$dir/corpus" "$dir/artifacts"
  cp tests/fuzz/corpus/"$t"/* "$dir/corpus/"
  if [[ -d tests/fuzz/regressions/$t ]]; then
    cp tests/fuzz/regressions/"$t"/* "$dir/corpus/" 2>/dev/null || true
  fi
  local args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
              -artifact_prefix="$dir/artifacts/")
  [[ -n ${ATC_FUZZ_SEED:-} ]] && args+=(-seed="$ATC_FUZZ_SEED")
  [[ -f tests/fuzz/$t.dict ]] && args+=(-dict="tests/fuzz/$t.dict")
  if [[ -f tests/fuzz/$t.options ]]; then
    while read -r opt; do args+=("$opt"); done < <(sed -e 's/#.*//' -e '/^[[:space:]]*$/d' "tests/fuzz/$t.options")
  fi
  local rc=0
  "$bin/${t}_fuzzer" "${args[@]}" "$dir/corpus" >"$dir/log.txt" 2>&1 || rc=$?
  echo "$rc" >"$dir/status"
  local execs
  execs=$(grep -m1 -o 'stat::number_of_executed_units: [0-9]*' "$dir/log.txt" | grep -o '[0-9]*$' || echo "?")
  if ((rc == 0)); then
    printf 'fuzz: %-18s ok    %s runs in %s s\n' "$t" "$execs" "$seconds"
  else
    printf 'fuzz: %-18s FAIL  exit %s, log %s\n' "$t" "$rc" "$dir/log.txt"
  fi
}

run_start=$SECONDS
for t in "${targets[@]}"; do
  [[ -x $bin/${t}_fuzzer ]] || { echo "fuzz: no fuzzer named '$t'" >&2; exit 2; }
  run_one "$t" &
  while (($(jobs -rp | wc -l) >= parallel)); do wait -n || true; done
done
wait

failed=()
for t in "${targets[@]}"; do
  [[ $(cat "$run/$t/status" 2>/dev/null || echo 1) == 0 ]] || failed+=("$t")
done
echo "fuzz: ${#targets[@]} targets, ${seconds} s each; build ${build_s} s, runs $((SECONDS - run_start)) s"
if ((${#failed[@]})); then
  for t in "${failed[@]}"; do
    echo "fuzz: FAILED $t (log $run/$t/log.txt)"
    grep -m3 -E '^(==[0-9]+==ERROR|SUMMARY|.*FUZZ_CHECK failed|.*ALARM|.*out-of-memory)' "$run/$t/log.txt" |
      sed 's/^/    /' || tail -n 3 "$run/$t/log.txt" | sed 's/^/    /'  # e.g. a bad flag or dictionary
    for a in "$run/$t"/artifacts/*; do
      [[ -e $a ]] && echo "    reproducer: $a  (rerun: $bin/${t}_fuzzer $a)"
    done
  done
  exit 1
fi
