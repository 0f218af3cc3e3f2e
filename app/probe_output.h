#pragma once
/// @file
/// Probe files of a run (docs/probes.md): one CSV per probe in DIR/probes/, an index
/// DIR/probes/probes.json, and a PNG plot beside each CSV drawn by the embedded
/// scripts/plot_probes.py with python3 and matplotlib.

#include <filesystem>
#include <string>
#include <vector>

#include "app/scene.h"
#include "sim/probes.h"

namespace sluice::app {

/// The CSV text of one probe: a header of column names, then one row per sample ("nan" where a
/// value is undefined, e.g. a point probe in air). Times to 15 significant digits, values to 9.
std::string probeCsv(const sim::ProbeSeries& series);

/// Writes every probe's CSV and probes.json into `dir` (atomically, each file complete).
void writeProbeFiles(const std::filesystem::path& dir, const Scene& scene,
                     const std::vector<sim::ProbeSeries>& series);

/// The rows of every probe's CSV in `dir` (DIR/probes) as an earlier run wrote them, in the
/// scene's probe order, for ProbeRecorder::resume() when a run continues from a checkpoint.
/// A missing CSV gives no rows; a CSV whose columns are not the probe's throws InputError.
std::vector<std::vector<std::vector<double>>> readProbeSeries(const std::filesystem::path& dir,
                                                              const Scene& scene);

/// Checks each probe's reference CSV: it exists, has a header, and has the columns named.
/// Throws InputError naming the probe's JSON path. Called before a run starts.
void checkProbeReferences(const Scene& scene);

/// The header and numeric rows of a CSV file ('#' lines are comments). Throws InputError.
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
};
CsvTable readCsv(const std::filesystem::path& path);

/// Outcome of drawing the plots.
struct PlotResult {
  bool written = false;
  std::string python;  ///< the interpreter used
  std::string note;    ///< why plots were skipped, or the plotter's failure
  std::size_t files = 0;
};

/// A python3 that imports matplotlib: $SLUICE_PYTHON when set (and only it), else python3 on
/// PATH, else Debian's /usr/bin/python3 (where python3-matplotlib installs: a python3 on PATH
/// may be another installation without it). Empty when there is none.
std::string findPlotPython();

/// Draws <name>.png beside every CSV listed in `dir`/probes.json (dir = DIR/probes). Never
/// throws: a missing python or matplotlib, or a failing plotter, is reported in the note (the
/// run's results are complete without the pictures).
PlotResult plotProbes(const std::filesystem::path& dir);

}  // namespace sluice::app
