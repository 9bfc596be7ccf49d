#!/bin/sh
# bench/run.sh - runs every benchmark of ctd and records the results.
#
# Called by `make bench` after every bench/*.c has been built as build/bench/<name>.
# Runs, in order: each build/bench/* program (bench_brdf also with
# tables/ctd-default.ctd; bench_sample reads tables/ctd-default.ctd),
# `ctdgen --dry-run` for every table and range (the presets' shapes and
# sizes), then the Python benchmarks
# (bench/bench_python.py, with generated tables and with tables/ctd-default.ctd,
# bench/gen_tradeoff.py if present, bench/baseline_scipy.py, bench/sample_furnace.py:
# docs/sampling-furnace.png),
# then bench/plot.py, which draws the PNGs in docs/ from the results.
# Each output goes to bench/results/<name>.txt, headed by the machine, the date and
# the command; bench/results/machine.txt holds the machine description alone and
# bench/results/summary.txt the exit status of every step.
#
# Environment:
#   B                 build directory (default: build)
#   PYTHON            interpreter (default: /usr/bin/python3)
#   CTD_BENCH_QUICK=1 a fast smoke run (fewer repetitions, smaller sweeps); its
#                     results go to $B/bench-results-quick/, the recorded ones stay
#   CTD_BENCH_ONLY    space-separated step names to run (e.g. "bench_core plot")
# Exit status: 0 when every step succeeded, 1 otherwise (all steps still run).

set -u
cd "$(dirname "$0")/.." || exit 1
B=${B:-build}
PYTHON=${PYTHON:-/usr/bin/python3}
if [ "${CTD_BENCH_QUICK:-0}" = 1 ]; then
    R=$B/bench-results-quick
else
    R=bench/results
fi
mkdir -p "$R"
export CTD_LIB="$PWD/$B/libctd.so" CTDGEN="$PWD/$B/ctdgen" PYTHONPATH="$PWD/bindings/python"
export CTD_BENCH_RESULTS="$PWD/$R"
export MPLBACKEND=Agg

# The tree's state before this run writes its results (which are tracked).
GITSTATE="$(git rev-parse --short HEAD 2>/dev/null || echo none)$(git diff --quiet HEAD 2>/dev/null || echo ' (+ uncommitted changes)')"

machine() {
    echo "date:     $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
    echo "host cpu: $(lscpu 2>/dev/null | sed -n 's/^Model name:[[:space:]]*//p' | head -n 1)"
    echo "nproc:    $(nproc 2>/dev/null)"
    echo "kernel:   $(uname -srm)"
    echo "cc:       $(${CC:-cc} --version 2>/dev/null | head -n 1)"
    echo "python:   $($PYTHON --version 2>&1)"
    echo "load:     $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null) (1, 5, 15 min averages at start)"
    echo "git:      $GITSTATE"
}

machine > "$R/machine.txt"
: > "$R/summary.txt"
status=0

wanted() {
    [ -z "${CTD_BENCH_ONLY:-}" ] && return 0
    for w in $CTD_BENCH_ONLY; do
        [ "$w" = "$1" ] && return 0
    done
    return 1
}

# step NAME COMMAND...: runs COMMAND with its output (stdout and stderr) in $R/NAME.txt.
step() {
    name=$1
    shift
    wanted "$name" || return 0
    out="$R/$name.txt"
    {
        machine
        echo "command:  $*"
        echo
    } > "$out"
    echo "== $name: $*"
    t0=$(date +%s)
    "$@" >> "$out" 2>&1
    rc=$?
    t1=$(date +%s)
    echo "   exit $rc, $((t1 - t0)) s -> $out"
    printf '%-22s exit %-3d %5d s  %s\n' "$name" "$rc" "$((t1 - t0))" "$*" >> "$R/summary.txt"
    [ "$rc" -eq 0 ] || status=1
}

if [ "${CTD_BENCH_QUICK:-0}" = 1 ]; then
    export CTD_BENCH_REPS=${CTD_BENCH_REPS:-3}
fi

for exe in "$B"/bench/*; do
    [ -f "$exe" ] && [ -x "$exe" ] || continue
    step "$(basename "$exe")" "$exe"
done
# The BRDF with the committed default tables (what a renderer loads).
[ -x "$B/bench/bench_brdf" ] && [ -f tables/ctd-default.ctd ] &&
    step bench_brdf_default "$B/bench/bench_brdf" tables/ctd-default.ctd

# The shape and size of every preset, from ctdgen's plan-only dry run.
dryrun() {
    for t in g1 renorm conv; do
        for r in compact default hp17; do
            echo "## ctdgen --table $t --range $r --dry-run"
            "$CTDGEN" --table "$t" --range "$r" --dry-run 2>&1 || return 1
        done
    done
}
[ -x "$CTDGEN" ] && step ctdgen_dryrun dryrun

for py in bench_python gen_tradeoff baseline_scipy sample_furnace; do
    [ -f "bench/$py.py" ] && step "$py" "$PYTHON" "bench/$py.py"
done
# Python lookups in the committed default tables too.
[ -f tables/ctd-default.ctd ] &&
    step bench_python_default "$PYTHON" bench/bench_python.py tables/ctd-default.ctd

# The plots read the results just written.
[ -f bench/plot.py ] && step plot "$PYTHON" bench/plot.py "$R"

echo
cat "$R/summary.txt"
exit $status
