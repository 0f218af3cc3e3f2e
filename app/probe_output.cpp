#include "app/probe_output.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/output.h"
#include "app/plot_script.h"
#include "app/video.h"
#include "common/errors.h"

extern char** environ;

namespace sluice::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const char* kindName(sim::ProbeKind k) {
  switch (k) {
    case sim::ProbeKind::Gauge:
      return "gauge";
    case sim::ProbeKind::Point:
      return "point";
    case sim::ProbeKind::Force:
      return "force";
    case sim::ProbeKind::Front:
      return "front";
    case sim::ProbeKind::Highest:
      return "highest";
  }
  return "?";
}

/// Unit of a CSV column (docs/probes.md).
std::string unitOf(const std::string& column, int dimension) {
  if (column == "time") return "s";
  if (column == "vx" || column == "vy" || column == "vz") return "m/s";
  if (column == "p") return "Pa";
  if (column == "shepard") return "-";
  if (column == "fx" || column == "fy" || column == "fz") return dimension == 2 ? "N/m" : "N";
  return "m";
}

/// Which columns share one panel of the plot.
std::vector<std::vector<std::string>> panelsOf(const sim::ProbeSeries& s) {
  switch (s.def.kind) {
    case sim::ProbeKind::Gauge:
      return {{"elevation"}};
    case sim::ProbeKind::Point: {
      std::vector<std::string> v;
      for (const auto& c : s.columns)
        if (c[0] == 'v') v.push_back(c);
      return {v, {"p"}};
    }
    case sim::ProbeKind::Force:
      return {std::vector<std::string>(s.columns.begin() + 1, s.columns.end())};
    case sim::ProbeKind::Front:
      return {{"front"}};
    case sim::ProbeKind::Highest:
      return {{"top"}};
  }
  return {};
}

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

/// Runs argv, waits, returns the exit status (-1 when killed or not started). Output goes to
/// /dev/null when `quiet`.
int runProcess(const std::vector<std::string>& args, bool quiet) {
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  if (quiet) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r\"");
    const auto e = cell.find_last_not_of(" \t\r\"");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

}  // namespace

std::string probeCsv(const sim::ProbeSeries& series) {
  std::string out;
  for (std::size_t c = 0; c < series.columns.size(); ++c)
    out += (c ? "," : "") + series.columns[c];
  out += '\n';
  char buf[32];
  for (const auto& row : series.rows) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (c) out += ',';
      if (std::isnan(row[c])) {
        out += "nan";
      } else {
        // Times to 15 digits (sample times are k / rate exactly), values to 9 (float data).
        std::snprintf(buf, sizeof buf, c == 0 ? "%.15g" : "%.9g", row[c]);
        out += buf;
      }
    }
    out += '\n';
  }
  return out;
}

void writeProbeFiles(const fs::path& dir, const Scene& scene,
                     const std::vector<sim::ProbeSeries>& series) {
  json index;
  index["scene"] = scene.name;
  index["dimension"] = scene.sim.dimension;
  index["probes"] = json::array();
  for (std::size_t i = 0; i < series.size(); ++i) {
    const sim::ProbeSeries& s = series[i];
    const std::string csv = s.def.name + ".csv";
    writeFileAtomic(dir / csv, probeCsv(s));
    json units = json::object();
    for (const auto& c : s.columns)
      units[c] = unitOf(c, scene.sim.dimension);
    json entry = {{"name", s.def.name},         {"kind", kindName(s.def.kind)},
                  {"rate", s.def.rate},         {"csv", csv},
                  {"png", s.def.name + ".png"}, {"samples", s.rows.size()},
                  {"columns", s.columns},       {"units", units},
                  {"panels", panelsOf(s)}};
    if (s.def.kind == sim::ProbeKind::Force) entry["boundary_particles"] = s.boundaryParticles;
    if (i < scene.probes.list.size() && scene.probes.list[i].reference) {
      const ProbeReference& r = *scene.probes.list[i].reference;
      std::error_code ec;
      const fs::path abs = fs::weakly_canonical(fs::absolute(r.file), ec);
      entry["reference"] = {{"file", (ec ? r.file : abs).string()},
                            {"time_column", r.timeColumn},
                            {"value_column", r.valueColumn},
                            {"time_scale", r.timeScale},
                            {"time_offset", r.timeOffset},
                            {"value_scale", r.valueScale},
                            {"value_offset", r.valueOffset},
                            {"label", r.label.empty() ? r.file.filename().string() : r.label},
                            {"column", r.column}};
    }
    index["probes"].push_back(entry);
  }
  writeFileAtomic(dir / "probes.json", index.dump(2) + "\n");
}

CsvTable readCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot read " + quoted(path) + ": " + std::strerror(errno));
  CsvTable t;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    auto cells = splitCsvLine(line);
    if (t.columns.empty()) {
      t.columns = cells;
      continue;
    }
    if (cells.size() != t.columns.size())
      throw InputError(quoted(path) + ": line " + std::to_string(number) + ": " +
                       std::to_string(cells.size()) + " values for " +
                       std::to_string(t.columns.size()) + " columns");
    std::vector<double> row;
    for (const auto& c : cells) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (end == c.c_str() || *end != '\0')
        throw InputError(quoted(path) + ": line " + std::to_string(number) + ": '" + c +
                         "' is not a number");
      row.push_back(v);
    }
    t.rows.push_back(std::move(row));
  }
  if (t.columns.empty()) throw InputError(quoted(path) + ": no header line");
  return t;
}

std::vector<std::vector<std::vector<double>>> readProbeSeries(const fs::path& dir,
                                                              const Scene& scene) {
  std::vector<std::vector<std::vector<double>>> out;
  for (const ProbeSettings& ps : scene.probes.list) {
    const fs::path csv = dir / (ps.def.name + ".csv");
    std::error_code ec;
    if (!fs::is_regular_file(csv, ec)) {
      out.emplace_back();
      continue;
    }
    CsvTable t = readCsv(csv);
    if (t.columns != sim::probeColumns(ps.def, scene.sim.dimension))
      throw InputError(quoted(csv) + ": its columns are not those of probe '" + ps.def.name +
                       "' of the scene");
    out.push_back(std::move(t.rows));
  }
  return out;
}

void checkProbeReferences(const Scene& scene) {
  std::vector<std::string> errors;
  for (const ProbeSettings& ps : scene.probes.list) {
    if (!ps.reference) continue;
    const ProbeReference& r = *ps.reference;
    const std::string where = scene.path.filename().string() + ": " + ps.pointer + "/reference";
    std::error_code ec;
    if (!fs::is_regular_file(r.file, ec)) {
      errors.push_back(where + "/file: no such file '" + r.fileText + "' (resolved to '" +
                       r.file.string() + "', relative to the scene file)");
      continue;
    }
    try {
      const CsvTable t = readCsv(r.file);
      if (t.columns.size() < 2) {
        errors.push_back(where + "/file: '" + r.fileText + "' has fewer than 2 columns");
        continue;
      }
      for (const std::string& c : {r.timeColumn, r.valueColumn}) {
        if (!c.empty() && std::find(t.columns.begin(), t.columns.end(), c) == t.columns.end())
          errors.push_back(where + "/columns: '" + r.fileText + "' has no column '" + c + "'");
      }
      if (t.rows.empty()) errors.push_back(where + "/file: '" + r.fileText + "' has no data rows");
    } catch (const InputError& e) {
      errors.push_back(where + "/file: " + e.what());
    }
  }
  if (!errors.empty()) throw InputError(errors);
}

std::string findPlotPython() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("SLUICE_PYTHON"); env && *env) {
    candidates.push_back(env);  // the user's choice is the only one
  } else {
    const char* path = std::getenv("PATH");
    if (auto found = findExecutable("python3", path ? path : "")) candidates.push_back(*found);
    candidates.push_back("/usr/bin/python3");
  }
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!fs::is_regular_file(c, ec) || ::access(c.c_str(), X_OK) != 0) continue;
    if (runProcess({c, "-c", "import matplotlib"}, true) == 0) return c;
  }
  return "";
}

PlotResult plotProbes(const fs::path& dir) {
  PlotResult result;
  result.python = findPlotPython();
  if (result.python.empty()) {
    result.note =
        "plots skipped: no python3 with matplotlib (Debian: apt-get install python3-matplotlib, "
        "or set SLUICE_PYTHON)";
    return result;
  }
  const int status = runProcess(
      {result.python, "-c", std::string(kPlotProbesScript), (dir / "probes.json").string()}, false);
  if (status != 0) {
    result.note = "plots failed: the plotter exited with status " + std::to_string(status);
    return result;
  }
  result.written = true;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".png") ++result.files;
  }
  return result;
}

}  // namespace sluice::app
