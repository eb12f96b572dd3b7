#!/usr/bin/env bash
# Runs the libFuzzer targets that scripts/sanitize.sh builds (build-sanitize/fuzz/probefield_fuzz_*).
#   scripts/fuzz.sh smoke [SECONDS]          every target SECONDS (default 10) on its committed corpus;
#                                            the corpus is not changed (new inputs go to a scratch dir)
#   scripts/fuzz.sh run TARGET SECONDS       one long run at nice 19; new inputs are merged (minimised)
#                                            into fuzz/corpus/TARGET and a line is appended to
#                                            fuzz/history.tsv (date, target, wall seconds, executions,
#                                            coverage, features, corpus files, findings, CPU seconds)
#   scripts/fuzz.sh rotate [SECONDS]         long runs of SECONDS (default 600), least-fuzzed target
#                                            first, until build-sanitize/fuzz-stop exists
#   scripts/fuzz.sh minimise TARGET          the corpus cut to the smallest set with the same coverage
#   scripts/fuzz.sh totals                   hours, executions, cov and ft per target from the history
# Fuzz hours are counted in the fuzzer's CPU time (user + sys), not wall time: at nice 19 beside
# builds a run gets a few per cent of a core, and its wall time would overstate the fuzzing. Rows
# written before the CPU column existed count 0 CPU seconds.
# FUZZ_DIR (default build-sanitize) is the build folder of scripts/sanitize.sh.
# Findings (crashes, leaks, timeouts over 1 s, out-of-memory) land in build-sanitize/fuzz-artifacts/.
# docs/fuzzing.md explains the targets and records the totals.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${FUZZ_DIR:-build-sanitize}
supp=$(pwd)/scripts/sanitizer.supp
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=0
export LSAN_OPTIONS=suppressions=$supp:print_suppressions=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=$supp
mkdir -p $dir/fuzz-artifacts
# Inputs up to 256 kB: a small .pfield with its INDR texture is about 100 kB.
# Timeouts. The issue's bound is "no hang over 1 s". The long runs go at nice 19 so that they take
# only idle cycles, and there a 0.15 s input can take over 1 s of wall time when the machine is busy
# (history.tsv, 2026-12-20): a 1 s -timeout stopped them on starvation, not on a hang. So the long
# runs use -timeout=FUZZ_RUN_TIMEOUT (default 10 s, which still catches a real hang) and
# -report_slow_units=1, which saves every input slower than 1 s as a slow-unit-* artifact; after the
# run, check_slow re-runs each at normal priority with -timeout=1, and only an input that is still
# over 1 s there counts as a finding. The smoke run in .ci/run allows FUZZ_SMOKE_TIMEOUT (default
# 5 s): it is there to catch crashes.
flags=(-rss_limit_mb=2048 -max_len=262144 -print_final_stats=1)

targets() { ls fuzz/*_fuzz.cpp | sed 's|fuzz/||; s|_fuzz.cpp||'; }

# One run of TARGET for SECONDS; prints "execs cov ft" from libFuzzer's final statistics.
run_one() {
  local name=$1 seconds=$2 work=$3 log=$4 nice_level=$5
  mkdir -p "$work" fuzz/corpus/$name
  local status=0
  local limits=(-timeout="${FUZZ_RUN_TIMEOUT:-10}" -report_slow_units=1)
  # The smoke run has a fixed seed: its inputs are then a prefix of one sequence, the same on every
  # machine (a faster one runs further along it), so CI cannot go red on a random new finding; the
  # long runs explore with random seeds.
  [ "$nice_level" -eq 0 ] && limits=(-timeout="${FUZZ_SMOKE_TIMEOUT:-5}" -seed=1)
  /usr/bin/time -f '%U %S' -o "$log.time" nice -n "$nice_level" $dir/fuzz/probefield_fuzz_$name "${flags[@]}" "${limits[@]}" -artifact_prefix=$dir/fuzz-artifacts/$name- -max_total_time="$seconds" "$work" fuzz/corpus/$name \
    > "$log" 2>&1 || status=$?
  local execs cov ft
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{print $2}' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  local cpu
  cpu=$(tail -n 1 "$log.time" 2> /dev/null | awk '{printf "%.0f", $1 + $2}')  # last line: time prefixes a non-zero exit
  echo "${execs:-0} ${cov:-0} ${ft:-0} $status ${cpu:-0}"
}

# Re-runs TARGET's slow units (fuzz-artifacts/TARGET-slow-unit-*) and the inputs its corpus merge
# timed out on (TARGET-merge-timeout-*: the merge runs at nice 19 with the 10 s bound, and beside a
# build one such input took over 10 s that runs in 0.3-0.6 s on a free core, 2026-12-20) at normal
# priority with the 1 s bound. Those under it were slow only for want of CPU: moved to
# fuzz-artifacts/slow-checked/ with their time. Prints how many are still over 1 s (findings).
check_slow() {
  local name=$1 over=0 unit ms
  mkdir -p $dir/fuzz-artifacts/slow-checked
  for unit in $dir/fuzz-artifacts/$name-slow-unit-* $dir/fuzz-artifacts/$name-merge-timeout-*; do
    [ -e "$unit" ] || continue
    local t0 t1
    t0=$(date +%s%N)
    if $dir/fuzz/probefield_fuzz_$name -timeout=1 -rss_limit_mb=2048 "$unit" > $dir/fuzz-slow.log 2>&1; then
      t1=$(date +%s%N)
      ms=$(( (t1 - t0) / 1000000 ))
      mv "$unit" "$dir/fuzz-artifacts/slow-checked/$(basename "$unit")-${ms}ms"
    else
      over=$((over + 1))
    fi
  done
  echo $over
}

case "${1:-}" in
  smoke)
    seconds=${2:-10}
    fail=0
    start=$(date +%s)
    for name in $(targets); do
      work=$(mktemp -d)
      read -r execs cov ft status _ < <(run_one "$name" "$seconds" "$work" $dir/fuzz-$name.log 0)
      rm -rf "$work"
      printf 'fuzz smoke %-9s %6s runs  cov %5s  ft %6s  %s\n' "$name" "$execs" "$cov" "$ft" \
        "$([ "$status" -eq 0 ] && echo ok || echo FAILED)"
      if [ "$status" -ne 0 ]; then
        fail=1
        grep -A 30 'ERROR: \|==ERROR\|runtime error\|uncaught' $dir/fuzz-$name.log | head -40 >&2 || tail -30 $dir/fuzz-$name.log >&2
      fi
    done
    echo "fuzz smoke: $(( $(date +%s) - start )) s"
    exit $fail
    ;;
  run)
    name=$2 seconds=$3
    work=$dir/fuzz-work/$name
    log=$dir/fuzz-$name-$(date -u +%Y%m%dT%H%M%S).log
    start=$(date +%s)
    read -r execs cov ft status cpu < <(run_one "$name" "$seconds" "$work" "$log" "${FUZZ_NICE:-19}")
    seconds=$(( $(date +%s) - start ))  # as run: a finding stops libFuzzer early
    # Keep only inputs that add coverage (libFuzzer's merge), so the committed corpus stays small.
    nice -n 19 $dir/fuzz/probefield_fuzz_$name -merge=1 -max_len=262144 -timeout="${FUZZ_RUN_TIMEOUT:-10}" -artifact_prefix=$dir/fuzz-artifacts/$name-merge- fuzz/corpus/$name "$work" > "$log.merge" 2>&1 || true
    slow=$(check_slow "$name")
    [ "$slow" -eq 0 ] || status=1
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -u +%Y-%m-%dT%H:%MZ)" "$name" "$seconds" "$execs" "$cov" "$ft" \
      "$(ls fuzz/corpus/$name | wc -l)" "$([ "$status" -eq 0 ] && echo 0 || echo "see $log")" "$cpu" >> fuzz/history.tsv
    tail -1 fuzz/history.tsv
    exit "$status"
    ;;
  rotate)
    # Long runs one after another, the target with the fewest fuzzed CPU seconds first, until
    # build-sanitize/fuzz-stop exists (touch it; the current run finishes its SECONDS).
    each=${2:-600}
    rm -f $dir/fuzz-stop
    while [ ! -e $dir/fuzz-stop ]; do
      name=$(for t in $(targets); do
               echo "$(awk -F'\t' -v t="$t" '$2 == t {s += $9} END {print s + 0}' fuzz/history.tsv) $t"
             done | sort -n | head -1 | cut -d' ' -f2)
      "$0" run "$name" "$each" || echo "fuzz rotate: $name: finding in $dir/fuzz-artifacts" >&2
    done
    ;;
  minimise)
    # Rewrites fuzz/corpus/TARGET as the smallest subset with the same coverage (before a commit).
    name=$2
    fresh=$(mktemp -d)
    nice -n 19 $dir/fuzz/probefield_fuzz_$name -merge=1 -max_len=262144 -timeout="${FUZZ_RUN_TIMEOUT:-10}" -artifact_prefix=$dir/fuzz-artifacts/$name-merge- -rss_limit_mb=2048 "$fresh" fuzz/corpus/$name \
      > $dir/fuzz-$name-minimise.log 2>&1
    before=$(ls fuzz/corpus/$name | wc -l)
    rm -rf fuzz/corpus/$name && mv "$fresh" fuzz/corpus/$name && chmod 755 fuzz/corpus/$name
    echo "fuzz minimise $name: $before -> $(ls fuzz/corpus/$name | wc -l) files"
    ;;
  totals)
    # Per target: CPU hours (what counts), wall hours, executions, the latest coverage (cov) and
    # features (ft).
    printf '%-9s %9s %10s %12s %6s %6s %7s\n' target cpu_hours wall_hours execs cov ft corpus
    for t in $(targets); do
      awk -F'\t' -v t="$t" '$2 == t {w += $3; s += $9; e += $4; c = $5; f = $6; n = $7}
        END {printf "%-9s %9.2f %10.2f %12d %6d %6d %7d\n", t, s / 3600, w / 3600, e, c, f, n}' fuzz/history.tsv
    done
    ;;
  *)
    sed -n '2,15p' "$0" >&2
    exit 2
    ;;
esac
