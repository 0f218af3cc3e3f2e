#!/bin/sh
# The accuracy bench end to end (docs/validation.md, "Run time against error"): runs
# bench_accuracy at the lowest CPU priority, writes one CSV per case into
# bench/accuracy/results/, then the plots into docs/images/ and the Markdown tables into
# bench/accuracy/results/summary.md. Extra arguments go to bench_accuracy, e.g.
#   bench/accuracy/run.sh --case dam_break_2d --case hydrostatic_2d
# Without arguments every case runs, JOBS (default 1) of them at a time, each one process on
# one thread (JOBS=2 on a 2-core machine).
# Build first: cmake --build build --target bench_accuracy (BUILD=dir for another build folder).
set -e
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${BUILD:-$src/build}
results=$src/bench/accuracy/results
data=$src/../shared/data
mkdir -p "$results"
if [ $# -eq 0 ]; then
  # The longest cases first, so that the last ones to finish are short.
  printf '%s\n' taylor_green_2d dam_break_3d impact hydrostatic_2d dam_break_2d poiseuille_2d \
    still_tank perturbed cfl_sweep |
    xargs -P "${JOBS:-1}" -I{} nice -n 19 "$build/bin/bench_accuracy" --case {} --out "$results" \
      --data "$data"
else
  nice -n 19 "$build/bin/bench_accuracy" --out "$results" --data "$data" "$@"
fi
# Debian's interpreter: python3-matplotlib is installed for it (a pyenv python3 on PATH lacks it).
"${PYTHON:-/usr/bin/python3}" "$src/bench/accuracy/plot_accuracy.py" "$results" "$src/docs/images" --data "$data" \
  > "$results/summary.md"
echo "bench/accuracy/run.sh: CSVs and summary.md in $results, plots in $src/docs/images"
