#!/bin/sh
# The accuracy bench end to end (docs/validation.md, "Run time against error"): runs
# bench_accuracy at the lowest CPU priority, writes one CSV per case into
# bench/accuracy/results/, then the plots into docs/images/ and the Markdown tables into
# bench/accuracy/results/summary.md. Extra arguments go to bench_accuracy, e.g.
#   bench/accuracy/run.sh --case dam_break_2d --case hydrostatic_2d
# Build first: cmake --build build --target bench_accuracy (BUILD=dir for another build folder).
set -e
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${BUILD:-$src/build}
results=$src/bench/accuracy/results
data=$src/../shared/data
mkdir -p "$results"
nice -n 19 "$build/bin/bench_accuracy" --out "$results" --data "$data" "$@"
python3 "$src/bench/accuracy/plot_accuracy.py" "$results" "$src/docs/images" --data "$data" \
  > "$results/summary.md"
echo "bench/accuracy/run.sh: CSVs and summary.md in $results, plots in $src/docs/images"
