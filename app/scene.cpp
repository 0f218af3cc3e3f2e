#include "app/scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "app/sha256.h"
#include "common/errors.h"

namespace sluice::app {
namespace {

using nlohmann::json;
using Keys = std::initializer_list<const char*>;

/// Beyond this many fluid particles a scene is refused at load time: it would not fit the memory
/// of the machines Sluice targets, and the user should hear so before a long run starts.
constexpr double kMaxFluidParticles = 5.0e7;
constexpr int kMaxFrames = 100000;
constexpr int kMaxImageSide = 16384;

std::string formatNumber(double v) {
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}

std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return v.get<bool>() ? "true" : "false";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number";
    default:
      return "an unsupported value";
  }
}

/// The hint for a misspelt key or enum value: the closest allowed word, if it is close enough
/// to be a plausible typo.
std::string didYouMean(std::string_view word, const std::vector<std::string>& allowed) {
  std::string best;
  std::size_t bestDistance = std::string::npos;
  for (const auto& candidate : allowed) {
    const std::size_t d = editDistance(word, candidate);
    if (d < bestDistance) {
      bestDistance = d;
      best = candidate;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  if (best.empty() || bestDistance > limit) return {};
  return best;
}

std::string quotedList(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) {
    if (!out.empty()) out += ", ";
    out += "'" + w + "'";
  }
  return out;
}

/// `text` with control characters written as \xNN: messages quote keys and values from the
/// file, and a NUL, an escape sequence or a line break from a hostile scene must neither reach
/// the terminal nor split one message into several lines. `nonAscii` escapes bytes >= 0x80 too
/// (for the parser's "last read" excerpts, which may hold invalid UTF-8).
std::string printable(const std::string& text, bool nonAscii = false) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f || (nonAscii && u >= 0x80)) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

/// Collects every problem of one file; each message names the file and the JSON path.
class Reader {
 public:
  explicit Reader(std::string file) : mFile(std::move(file)) {}

  void error(const std::string& ptr, const std::string& message) {
    const std::string where = ptr.empty() ? "/" : ptr;
    mPaths.insert(where);
    mErrors.push_back(printable(mFile + ": " + where + ": " + message));
  }
  /// True when a loader message already names `ptr`, a parent or a child of it (a broken
  /// value leaves its parent incomplete, so the modules' checks would report it again).
  bool reported(const std::string& ptr) const {
    auto within = [](const std::string& child, const std::string& parent) {
      return parent == "/" || child == parent ||
             (child.size() > parent.size() && child.compare(0, parent.size(), parent) == 0 &&
              child[parent.size()] == '/');
    };
    for (const auto& p : mPaths) {
      if (within(ptr, p) || within(p, ptr)) return true;
    }
    return false;
  }
  /// Suppresses the modules' messages under `ptr` (its own messages are already given).
  void markReported(const std::string& ptr) { mPaths.insert(ptr); }
  void addExternal(const std::vector<std::string>& messages) {
    for (const auto& m : messages) {
      const std::string path = m.substr(0, m.find(": "));
      if (!reported(path)) mErrors.push_back(printable(mFile + ": " + m));
    }
  }
  const std::vector<std::string>& errors() const { return mErrors; }
  const std::string& file() const { return mFile; }

  /// Checks that v is an object and that all its keys are allowed; unknown keys get a hint.
  bool object(const json& v, const std::string& ptr, Keys allowed) {
    return object(v, ptr, std::vector<std::string>(allowed.begin(), allowed.end()));
  }
  bool object(const json& v, const std::string& ptr, const std::vector<std::string>& names) {
    if (!v.is_object()) {
      error(ptr, "expected an object, got " + describe(v));
      return false;
    }
    for (const auto& item : v.items()) {
      if (std::find(names.begin(), names.end(), item.key()) != names.end()) continue;
      const std::string hint = didYouMean(item.key(), names);
      error(ptr + "/" + item.key(), hint.empty()
                                        ? "unknown key (allowed here: " + quotedList(names) + ")"
                                        : "unknown key (did you mean '" + hint + "'?)");
    }
    return true;
  }

  std::optional<double> number(const json& v, const std::string& ptr) {
    if (!v.is_number()) {
      error(ptr, "expected a number, got " + describe(v));
      return std::nullopt;
    }
    const double d = v.get<double>();
    if (!std::isfinite(d)) {
      error(ptr, "expected a finite number, got " + formatNumber(d));
      return std::nullopt;
    }
    return d;
  }

  std::optional<long long> integer(const json& v, const std::string& ptr) {
    if (v.is_number_integer()) return v.get<long long>();
    if (v.is_number_float()) {
      const double d = v.get<double>();
      if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9.0e15)
        return static_cast<long long>(d);
      error(ptr, "expected an integer, got " + formatNumber(d));
      return std::nullopt;
    }
    error(ptr, "expected an integer, got " + describe(v));
    return std::nullopt;
  }

  std::optional<bool> boolean(const json& v, const std::string& ptr) {
    if (!v.is_boolean()) {
      error(ptr, "expected true or false, got " + describe(v));
      return std::nullopt;
    }
    return v.get<bool>();
  }

  std::optional<std::string> string(const json& v, const std::string& ptr) {
    if (!v.is_string()) {
      error(ptr, "expected a string, got " + describe(v));
      return std::nullopt;
    }
    return v.get<std::string>();
  }

  /// A string that must be one of `allowed`.
  std::optional<std::string> choice(const json& v, const std::string& ptr,
                                    const std::vector<std::string>& allowed) {
    auto s = string(v, ptr);
    if (!s) return std::nullopt;
    if (std::find(allowed.begin(), allowed.end(), *s) != allowed.end()) return s;
    const std::string hint = didYouMean(*s, allowed);
    error(ptr, "expected one of " + quotedList(allowed) + ", got '" + *s + "'" +
                   (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
    return std::nullopt;
  }

  /// A vector of `n` numbers (n = 0: 2 or 3, used when the dimension itself is broken). Missing
  /// components (2D) are 0.
  std::optional<Eigen::Vector3d> vector(const json& v, const std::string& ptr, int n) {
    const std::string expected = n == 0 ? "2 or 3 numbers" : std::to_string(n) + " numbers";
    if (!v.is_array()) {
      error(ptr, "expected " + expected + ", got " + describe(v));
      return std::nullopt;
    }
    const std::size_t size = v.size();
    if ((n == 0 && size != 2 && size != 3) || (n != 0 && size != static_cast<std::size_t>(n))) {
      error(ptr, "expected " + expected + ", got " + std::to_string(size));
      return std::nullopt;
    }
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    bool ok = true;
    for (std::size_t i = 0; i < size; ++i) {
      auto c = number(v[i], ptr + "/" + std::to_string(i));
      if (c)
        out[static_cast<int>(i)] = *c;
      else
        ok = false;
    }
    if (!ok) return std::nullopt;
    return out;
  }

  // Range checks: report and return false when violated.
  bool greater(const std::string& ptr, double v, double lo) {
    if (v > lo) return true;
    error(ptr, "must be > " + formatNumber(lo) + ", got " + formatNumber(v));
    return false;
  }
  bool atLeast(const std::string& ptr, double v, double lo) {
    if (v >= lo) return true;
    error(ptr, "must be >= " + formatNumber(lo) + ", got " + formatNumber(v));
    return false;
  }
  bool within(const std::string& ptr, double v, double lo, double hi) {
    if (v >= lo && v <= hi) return true;
    error(ptr, "must be in [" + formatNumber(lo) + ", " + formatNumber(hi) + "], got " +
                   formatNumber(v));
    return false;
  }
  bool openClosed(const std::string& ptr, double v, double lo, double hi) {
    if (v > lo && v <= hi) return true;
    error(ptr, "must be in (" + formatNumber(lo) + ", " + formatNumber(hi) + "], got " +
                   formatNumber(v));
    return false;
  }

 private:
  std::string mFile;
  std::vector<std::string> mErrors;
  std::set<std::string> mPaths;
};

/// Calls f(value, path) when obj has the key.
template <class F>
void with(const json& obj, const std::string& ptr, const char* key, F&& f) {
  auto it = obj.find(key);
  if (it != obj.end()) f(*it, ptr + "/" + key);
}

std::string vectorText(const Eigen::Vector3d& v, int n) {
  std::string out = "[";
  for (int i = 0; i < n; ++i)
    out += (i ? ", " : "") + formatNumber(v[i]);
  return out + "]";
}

/// Tracks the JSON path during parsing so duplicate keys (which nlohmann::json would silently
/// resolve to the last value) can be reported with their path.
class DuplicateKeyFinder {
 public:
  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        mStack.push_back({false, {}, 0, {}});
        break;
      case json::parse_event_t::array_start:
        mStack.push_back({true, {}, 0, {}});
        break;
      case json::parse_event_t::key:
        if (!mStack.empty()) {
          auto& level = mStack.back();
          level.key = parsed.get<std::string>();
          if (!level.keys.insert(level.key).second) mDuplicates.push_back(pointer());
        }
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!mStack.empty()) mStack.pop_back();
        advance();
        break;
      case json::parse_event_t::value:
        advance();
        break;
    }
    return true;
  }
  const std::vector<std::string>& duplicates() const { return mDuplicates; }

 private:
  struct Level {
    bool array;
    std::string key;
    std::size_t index;
    std::set<std::string> keys;
  };
  void advance() {
    if (!mStack.empty() && mStack.back().array) ++mStack.back().index;
  }
  std::string pointer() const {
    std::string out;
    for (const auto& level : mStack)
      out += "/" + (level.array ? std::to_string(level.index) : level.key);
    return out;
  }
  std::vector<Level> mStack;
  std::vector<std::string> mDuplicates;
};

/// "line 3, column 5: syntax error ..." from nlohmann's parse_error text.
/// The value with every number as a double (1 and 1.0 mean the same) and keys sorted (json
/// objects are), so that formatting and comments do not change a hash.
json canonical(const json& v) {
  if (v.is_object()) {
    json out = json::object();
    for (const auto& item : v.items())
      out[item.key()] = canonical(item.value());
    return out;
  }
  if (v.is_array()) {
    json out = json::array();
    for (const auto& e : v)
      out.push_back(canonical(e));
    return out;
  }
  if (v.is_number()) return json(v.get<double>());
  return v;
}

std::string syntaxMessage(const json::parse_error& e) {
  std::string what = e.what();
  const std::string marker = "parse error at ";
  auto at = what.find(marker);
  if (at != std::string::npos) return what.substr(at + marker.size());
  return "byte " + std::to_string(e.byte) + ": " + what;
}

Eigen::Vector3f toFloat(const Eigen::Vector3d& v) {
  return v.cast<float>();
}

/// Whether s is safe as a folder name under out/.
bool isSafeName(const std::string& s) {
  if (s.empty() || s.size() > 100 || s[0] == '.') return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

/// /probes (docs/scene-format.md, docs/probes.md). `n` is the dimension (0 while unknown).
void readProbes(Reader& r, const json& root, Scene& scene, int n) {
  auto it = root.find("probes");
  if (it == root.end()) return;
  const std::string p = "/probes";
  if (!r.object(*it, p, {"plots", "gauges", "points", "forces", "fronts", "highest"})) return;
  const int dim = n == 0 ? 3 : n;
  const sim::SimParams& sp = scene.sim;
  with(*it, p, "plots", [&](const json& x, const std::string& q) {
    if (auto b = r.boolean(x, q)) scene.probes.plots = *b;
  });
  std::set<std::string> names;

  struct Kind {
    const char* key;
    const char* prefix;  // default name prefix
    sim::ProbeKind kind;
    std::vector<std::string> keys;  // besides name, rate, reference
  };
  const Kind kinds[] = {
      {"gauges", "gauge", sim::ProbeKind::Gauge, {"position", "step"}},
      {"points", "point", sim::ProbeKind::Point, {"position"}},
      {"forces", "force", sim::ProbeKind::Force, {"wall", "min", "max"}},
      {"fronts", "front", sim::ProbeKind::Front, {"axis", "direction", "band"}},
      {"highest", "highest", sim::ProbeKind::Highest, {}},
  };
  for (const Kind& kind : kinds) {
    auto list = it->find(kind.key);
    if (list == it->end()) continue;
    const std::string lp = p + "/" + kind.key;
    if (!list->is_array()) {
      r.error(lp, "expected a list of probes, got " + describe(*list));
      continue;
    }
    for (std::size_t i = 0; i < list->size(); ++i) {
      const json& v = (*list)[i];
      const std::string q = lp + "/" + std::to_string(i);
      std::vector<std::string> allowed{"name", "rate", "reference"};
      allowed.insert(allowed.end(), kind.keys.begin(), kind.keys.end());
      if (!r.object(v, q, allowed)) continue;
      ProbeSettings ps;
      ps.pointer = q;
      sim::ProbeDef& d = ps.def;
      d.kind = kind.kind;
      d.name = std::string(kind.prefix) + "_" + std::to_string(i);
      d.rate = scene.fps;
      bool ok = true;
      with(v, q, "name", [&](const json& x, const std::string& k) {
        auto s = r.string(x, k);
        if (!s) {
          ok = false;
        } else if (!isSafeName(*s)) {
          r.error(k,
                  "expected a name of letters, digits, '_', '-' and '.' (it names the CSV file), "
                  "got '" +
                      *s + "'");
          ok = false;
        } else {
          d.name = *s;
        }
      });
      if (ok && !names.insert(d.name).second) {
        r.error(q + "/name", "probe name '" + d.name + "' is used twice (it names DIR/probes/" +
                                 d.name + ".csv)");
      }
      with(v, q, "rate", [&](const json& x, const std::string& k) {
        if (auto s = r.number(x, k); s && r.openClosed(k, *s, 0.0, 1.0e6)) d.rate = *s;
      });
      if (d.rate * sp.endTime > 1.0e7) {
        r.error(q + "/rate", "rate * end asks for " +
                                 formatNumber(std::floor(d.rate * sp.endTime)) +
                                 " samples, more than the limit of 1e7");
      }
      switch (kind.kind) {
        case sim::ProbeKind::Gauge: {
          auto pos = v.find("position");
          if (pos == v.end()) {
            r.error(q + "/position",
                    n == 2 ? "missing (required): x, m" : "missing (required): [x, z], m");
          } else if (n == 2) {
            if (auto x = r.number(*pos, q + "/position")) d.position = Eigen::Vector3d(*x, 0, 0);
          } else if (auto xz = r.vector(*pos, q + "/position", 2)) {
            d.position = Eigen::Vector3d(xz->x(), 0.0, xz->y());
          }
          with(v, q, "step", [&](const json& x, const std::string& k) {
            if (auto s = r.number(x, k); s && r.greater(k, *s, 0.0)) d.step = *s;
          });
          break;
        }
        case sim::ProbeKind::Point: {
          auto pos = v.find("position");
          if (pos == v.end()) {
            r.error(q + "/position", "missing (required): " + std::to_string(dim) + " numbers, m");
          } else if (auto x = r.vector(*pos, q + "/position", n)) {
            d.position = *x;
          }
          break;
        }
        case sim::ProbeKind::Force: {
          const double inf = std::numeric_limits<double>::infinity();
          d.region = sim::Box{Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf)};
          const bool box = v.contains("min") || v.contains("max");
          std::string wall = box ? "" : "floor";
          with(v, q, "wall", [&](const json& x, const std::string& k) {
            if (box) {
              r.error(k, "not together with min/max (a wall or a box, not both)");
              return;
            }
            std::vector<std::string> walls{"floor", "left", "right"};
            if (dim == 3) walls.insert(walls.end(), {"back", "front"});
            if (auto w = r.choice(x, k, walls)) wall = *w;
          });
          for (const char* key : {"min", "max"}) {
            with(v, q, key, [&](const json& x, const std::string& k) {
              if (auto b = r.vector(x, k, n)) (key[1] == 'i' ? d.region.min : d.region.max) = *b;
            });
          }
          // Named walls: the boundary layers behind each face of the container (docs/probes.md).
          const sim::Box& c = sp.container;
          if (wall == "floor") d.region.max.y() = c.min.y();
          if (wall == "left") d.region.max.x() = c.min.x();
          if (wall == "right") d.region.min.x() = c.max.x();
          if (wall == "back") d.region.max.z() = c.min.z();
          if (wall == "front") d.region.min.z() = c.max.z();
          if (!wall.empty() && wall != "floor") d.region.min.y() = c.min.y();
          if (box) {
            for (int a = 0; a < dim; ++a) {
              if (!(d.region.min[a] <= d.region.max[a])) {
                r.error(q, "min must not be above max in any axis");
                break;
              }
            }
          }
          break;
        }
        case sim::ProbeKind::Front: {
          with(v, q, "axis", [&](const json& x, const std::string& k) {
            std::vector<std::string> axes{"x", "y"};
            if (dim == 3) axes.push_back("z");
            if (auto a = r.choice(x, k, axes)) d.axis = (*a)[0] - 'x';
          });
          with(v, q, "direction", [&](const json& x, const std::string& k) {
            if (auto a = r.choice(x, k, {"positive", "negative"}))
              d.direction = *a == "positive" ? 1 : -1;
          });
          with(v, q, "band", [&](const json& x, const std::string& k) {
            if (auto s = r.number(x, k); s && r.atLeast(k, *s, 0.0)) d.band = *s;
          });
          break;
        }
        case sim::ProbeKind::Highest:
          break;
      }
      with(v, q, "reference", [&](const json& x, const std::string& k) {
        if (!r.object(x, k,
                      {"file", "columns", "time_scale", "time_offset", "value_scale",
                       "value_offset", "label", "column"}))
          return;
        ProbeReference ref;
        auto file = x.find("file");
        if (file == x.end()) {
          r.error(k + "/file", "missing (required): a CSV path relative to the scene file");
        } else if (auto s = r.string(*file, k + "/file")) {
          if (s->empty() || std::filesystem::path(*s).is_absolute()) {
            r.error(k + "/file", "expected a path relative to the scene file, got '" + *s + "'");
          } else {
            ref.fileText = *s;
            ref.file = scene.path.parent_path() / *s;
          }
        }
        with(x, k, "columns", [&](const json& c, const std::string& kk) {
          if (!c.is_array() || c.size() != 2 || !c[0].is_string() || !c[1].is_string()) {
            r.error(kk, "expected 2 column names [time, value], got " + describe(c));
            return;
          }
          ref.timeColumn = c[0].get<std::string>();
          ref.valueColumn = c[1].get<std::string>();
        });
        for (const char* key : {"time_scale", "time_offset", "value_scale", "value_offset"}) {
          with(x, k, key, [&](const json& c, const std::string& kk) {
            auto s = r.number(c, kk);
            if (!s) return;
            if (std::string(key).ends_with("scale") && *s == 0.0) {
              r.error(kk, "must not be 0");
              return;
            }
            double& target = key[0] == 't' ? (key[5] == 's' ? ref.timeScale : ref.timeOffset)
                                           : (key[6] == 's' ? ref.valueScale : ref.valueOffset);
            target = *s;
          });
        }
        with(x, k, "label", [&](const json& c, const std::string& kk) {
          if (auto s = r.string(c, kk)) ref.label = *s;
        });
        const std::vector<std::string> columns = sim::probeColumns(d, dim);
        with(x, k, "column", [&](const json& c, const std::string& kk) {
          std::vector<std::string> values(columns.begin() + 1, columns.end());
          if (auto s = r.choice(c, kk, values)) ref.column = *s;
        });
        if (ref.column.empty()) ref.column = columns[1];
        ps.reference = ref;
      });
      scene.probes.list.push_back(std::move(ps));
    }
  }
}

}  // namespace

std::size_t editDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + cost});
      diagonal = up;
    }
  }
  return row[b.size()];
}

int Scene::frameCount() const {
  // The small epsilon keeps end = k / fps from losing its last frame to rounding.
  return static_cast<int>(std::floor(sim.endTime * fps * (1.0 + 1e-12) + 1e-9)) + 1;
}

double Scene::frameTime(int i) const {
  return std::min(i / fps, sim.endTime);
}

render::Camera autoCamera(const sim::Box& container, int dimension, float fovYDegrees,
                          double aspect) {
  constexpr double kPi = 3.14159265358979323846;
  render::Camera camera;
  camera.fovYDegrees = fovYDegrees;
  camera.up = Eigen::Vector3f(0.0f, 1.0f, 0.0f);
  const double halfY = 0.5 * fovYDegrees * kPi / 180.0;
  const double halfX = std::atan(std::tan(halfY) * aspect);
  Eigen::Vector3d centre = 0.5 * (container.min + container.max);
  Eigen::Vector3d extent = container.max - container.min;
  if (dimension == 2) {
    centre.z() = 0.0;
    // Fit the rectangle in both directions, with a 10 % margin.
    const double distance =
        1.1 * std::max(0.5 * extent.y() / std::tan(halfY), 0.5 * extent.x() / std::tan(halfX));
    camera.target = toFloat(centre);
    camera.position = toFloat(centre + Eigen::Vector3d(0.0, 0.0, distance));
    return camera;
  }
  // 3D: the container's bounding sphere fits the narrower field of view, seen from the front
  // (+z), right (+x) and above, like the example scene.
  const double radius = 0.5 * extent.norm();
  const double distance = 1.02 * radius / std::sin(std::min(halfX, halfY));
  const Eigen::Vector3d direction = Eigen::Vector3d(0.7, 0.55, 1.0).normalized();
  camera.target = toFloat(centre);
  camera.position = toFloat(centre + distance * direction);
  return camera;
}

Scene parseScene(std::string_view text, const std::string& displayName,
                 const std::filesystem::path& path) {
  Reader r(displayName);
  DuplicateKeyFinder duplicates;
  json root;
  try {
    root = json::parse(text.begin(), text.end(), std::ref(duplicates), /*allow_exceptions=*/true,
                       /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    throw InputError(printable(displayName) + ": " + printable(syntaxMessage(e), true));
  } catch (const json::exception& e) {
    // out_of_range.406: a number literal too large for a double (e.g. 1e400).
    std::string what = e.what();
    if (auto at = what.find("] "); at != std::string::npos) what = what.substr(at + 2);
    throw InputError(printable(displayName) + ": " + printable(what, true) +
                     " (numbers must fit a double)");
  }
  for (const auto& ptr : duplicates.duplicates())
    r.error(ptr, "duplicate key (a second value would silently replace the first)");

  Scene scene;
  scene.path = path;
  scene.sha256 = sha256Hex(text);
  scene.name = path.stem().string();
  sim::SimParams& sp = scene.sim;

  if (!r.object(root, "",
                {"name", "dimension", "gravity", "container", "fluid", "physics", "solver", "time",
                 "output", "camera", "light", "material", "surface", "render", "particles",
                 "probes", "obstacles"}))
    throw InputError(r.errors());

  with(root, "", "name", [&](const json& v, const std::string& p) {
    if (auto s = r.string(v, p)) {
      if (isSafeName(*s))
        scene.name = *s;
      else
        r.error(p,
                "expected a name of letters, digits, '_', '-' and '.' (it names the output "
                "folder), got '" +
                    *s + "'");
    }
  });
  if (!isSafeName(scene.name) && !root.contains("name"))
    r.error("/name", "the file name '" + scene.name +
                         "' cannot name the output folder; give a "
                         "\"name\" of letters, digits, '_', '-' and '.'");

  // The dimension decides every vector length below; 0 while unknown accepts 2 or 3 numbers so
  // one broken key does not cascade into a message per vector.
  int dim = 0;
  if (auto it = root.find("dimension"); it == root.end()) {
    r.error("/dimension", "missing (required): 2 or 3");
  } else if (auto d = r.integer(*it, "/dimension")) {
    if (*d == 2 || *d == 3)
      dim = static_cast<int>(*d);
    else
      r.error("/dimension", "must be 2 or 3, got " + std::to_string(*d));
  }
  sp.dimension = dim == 0 ? 3 : dim;
  const int n = dim;
  const int shown = dim == 0 ? 3 : dim;

  sp.gravity = Eigen::Vector3d(0.0, -9.81, 0.0);
  with(root, "", "gravity", [&](const json& v, const std::string& p) {
    if (auto g = r.vector(v, p, n)) sp.gravity = *g;
  });

  // Container.
  bool containerOk = false;
  if (auto it = root.find("container"); it == root.end()) {
    r.error("/container", "missing (required): {\"min\": [...], \"max\": [...]}");
  } else if (r.object(*it, "/container", {"min", "max", "periodic", "lid"})) {
    with(*it, "/container", "lid", [&](const json& v, const std::string& p) {
      if (auto b = r.boolean(v, p)) sp.lid = *b;
    });
    with(*it, "/container", "periodic", [&](const json& v, const std::string& p) {
      const std::string expected = n == 0 ? "2 or 3" : std::to_string(n);
      if (!v.is_array() || (n == 0 && v.size() != 2 && v.size() != 3) ||
          (n != 0 && v.size() != static_cast<std::size_t>(n))) {
        r.error(p,
                "expected a list of " + expected + " booleans (one per axis), got " + describe(v));
        return;
      }
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (auto b = r.boolean(v[i], p + "/" + std::to_string(i))) sp.periodic[i] = *b;
      }
    });
    std::optional<Eigen::Vector3d> lo, hi;
    for (const char* key : {"min", "max"}) {
      const std::string p = std::string("/container/") + key;
      auto v = it->find(key);
      if (v == it->end()) {
        r.error(p, "missing (required): " + std::to_string(shown) + " numbers, m");
        continue;
      }
      (key[1] == 'i' ? lo : hi) = r.vector(*v, p, n);
    }
    if (lo && hi) {
      containerOk = true;
      for (int i = 0; i < shown; ++i) {
        if (!((*hi)[i] > (*lo)[i])) {
          r.error("/container", "min must be below max in every axis, got min " +
                                    vectorText(*lo, shown) + " and max " + vectorText(*hi, shown));
          containerOk = false;
          break;
        }
      }
      sp.container.min = *lo;
      sp.container.max = *hi;
    }
  }

  // Solver (read before the fluid: the spacing checks the blocks).
  bool spacingOk = true;
  with(root, "", "solver", [&](const json& v, const std::string& p) {
    if (!r.object(v, p,
                  {"spacing", "smoothing_ratio", "kernel", "cfl", "viscosity", "boundary_layers",
                   "eos", "integrator", "verlet_euler_every", "density_diffusion", "density_filter",
                   "kernel_correction", "boundary_type", "repulsive_strength", "method", "dfsph",
                   "particle_shifting"}))
      return;
    // The method first: it decides which of the other keys apply.
    with(v, p, "method", [&](const json& x, const std::string& q) {
      if (auto s = r.choice(x, q, {"wcsph", "dfsph"}))
        sp.method = *s == "dfsph" ? sim::SolverMethod::Dfsph : sim::SolverMethod::Wcsph;
    });
    const bool dfsph = sp.method == sim::SolverMethod::Dfsph;
    if (dfsph) {
      // Defaults of the incompressible solver: dt = 0.8 dp / v_max (twice SPlisHSPlasH's 0.4:
      // on the 3D dam break of bench_dfsph half the steps for 0.76x the CPU time at an average
      // density error of 0.047 %, inside SPlisHSPlasH's 0.04-0.06 %, with validation_dfsph
      // passing; docs/benchmarks.md) and XSPH; a given key overrides them below.
      sp.cfl = 0.8;
      sp.viscosity = sim::ViscosityType::Xsph;
      for (const char* key : {"eos", "integrator", "verlet_euler_every", "density_diffusion",
                              "density_filter", "kernel_correction", "particle_shifting"}) {
        if (v.contains(key)) {
          r.error(p + "/" + key,
                  "does not apply with /solver/method 'dfsph' (an incompressible solver has no "
                  "equation of state, integrator choice or density diffusion)");
        }
      }
    }
    with(v, p, "dfsph", [&](const json& x, const std::string& q) {
      if (!dfsph) {
        r.error(q, "only applies with /solver/method 'dfsph'");
        return;
      }
      if (!r.object(
              x, q,
              {"max_density_error", "max_divergence_error", "min_iterations", "max_iterations",
               "max_divergence_iterations", "divergence_solve", "warm_start", "max_time_step"}))
        return;
      sim::DfsphParams& d = sp.dfsph;
      for (const char* key : {"max_density_error", "max_divergence_error"}) {
        with(x, q, key, [&](const json& c, const std::string& cp) {
          if (auto s = r.number(c, cp); s && r.openClosed(cp, *s, 0.0, 0.1))
            (std::string(key) == "max_density_error" ? d.maxDensityError : d.maxDivergenceError) =
                *s;
        });
      }
      with(x, q, "min_iterations", [&](const json& c, const std::string& cp) {
        if (auto s = r.integer(c, cp); s && r.within(cp, static_cast<double>(*s), 0, 1000))
          d.minIterations = static_cast<int>(*s);
      });
      with(x, q, "max_iterations", [&](const json& c, const std::string& cp) {
        if (auto s = r.integer(c, cp); s && r.within(cp, static_cast<double>(*s), 1, 10000))
          d.maxIterations = static_cast<int>(*s);
      });
      with(x, q, "max_divergence_iterations", [&](const json& c, const std::string& cp) {
        if (auto s = r.integer(c, cp); s && r.within(cp, static_cast<double>(*s), 1, 10000))
          d.maxDivergenceIterations = static_cast<int>(*s);
      });
      with(x, q, "divergence_solve", [&](const json& c, const std::string& cp) {
        if (auto b = r.boolean(c, cp)) d.divergenceSolve = *b;
      });
      with(x, q, "warm_start", [&](const json& c, const std::string& cp) {
        if (auto b = r.boolean(c, cp)) d.warmStart = *b;
      });
      with(x, q, "max_time_step", [&](const json& c, const std::string& cp) {
        if (auto s = r.number(c, cp); s && r.openClosed(cp, *s, 0.0, 1.0)) d.maxTimeStep = *s;
      });
      if (d.maxIterations < d.minIterations)
        r.error(q + "/max_iterations", "must be at least min_iterations");
    });
    with(v, p, "boundary_type", [&](const json& x, const std::string& q) {
      if (auto s = r.choice(x, q, {"dynamic", "repulsive"}))
        sp.boundaryType =
            *s == "repulsive" ? sim::BoundaryType::Repulsive : sim::BoundaryType::Dynamic;
    });
    with(v, p, "repulsive_strength", [&](const json& x, const std::string& q) {
      if (sp.boundaryType != sim::BoundaryType::Repulsive) {
        r.error(q, "only applies with boundary_type 'repulsive'");
        return;
      }
      if (auto s = r.number(x, q); s && r.greater(q, *s, 0.0)) sp.repulsiveStrength = *s;
    });
    with(v, p, "spacing", [&](const json& x, const std::string& q) {
      auto s = r.number(x, q);
      spacingOk = s && r.greater(q, *s, 0.0);
      if (spacingOk) sp.spacing = *s;
    });
    with(v, p, "smoothing_ratio", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.within(q, *s, 1.0, 3.0)) sp.smoothingRatio = *s;
    });
    with(v, p, "kernel", [&](const json& x, const std::string& q) {
      if (auto s = r.choice(x, q, {"cubic_spline", "wendland", "gaussian", "quadratic"})) {
        sp.kernel = *s == "wendland"    ? sim::KernelType::Wendland
                    : *s == "gaussian"  ? sim::KernelType::Gaussian
                    : *s == "quadratic" ? sim::KernelType::Quadratic
                                        : sim::KernelType::CubicSpline;
      }
    });
    with(v, p, "density_diffusion", [&](const json& x, const std::string& q) {
      if (!r.object(x, q, {"delta", "form"})) return;
      with(x, q, "delta", [&](const json& c, const std::string& cp) {
        if (auto s = r.number(c, cp); s && r.within(cp, *s, 0.0, 1.0)) sp.densityDiffusion = *s;
      });
      with(x, q, "form", [&](const json& c, const std::string& cp) {
        if (auto s = r.choice(c, cp, {"molteni_colagrossi", "fourtakas"})) {
          sp.densityDiffusionForm = *s == "fourtakas" ? sim::DensityDiffusion::Fourtakas
                                                      : sim::DensityDiffusion::MolteniColagrossi;
        }
      });
    });
    with(v, p, "density_filter", [&](const json& x, const std::string& q) {
      if (!r.object(x, q, {"type", "every"})) return;
      with(x, q, "type", [&](const json& c, const std::string& cp) {
        if (auto s = r.choice(c, cp, {"none", "shepard", "mls"})) {
          sp.densityFilter = *s == "shepard" ? sim::DensityFilter::Shepard
                             : *s == "mls"   ? sim::DensityFilter::Mls
                                             : sim::DensityFilter::None;
        }
      });
      with(x, q, "every", [&](const json& c, const std::string& cp) {
        if (sp.densityFilter == sim::DensityFilter::None && x.contains("type")) {
          r.error(cp, "only applies with a density filter type 'shepard' or 'mls'");
          return;
        }
        if (auto s = r.integer(c, cp); s && r.within(cp, static_cast<double>(*s), 1, 100000))
          sp.densityFilterEvery = static_cast<int>(*s);
      });
    });
    with(v, p, "kernel_correction", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) sp.kernelCorrection = *b;
    });
    with(v, p, "particle_shifting", [&](const json& x, const std::string& q) {
      if (dfsph || !r.object(x, q, {"type", "coefficient", "free_surface"})) return;
      with(x, q, "type", [&](const json& c, const std::string& cp) {
        if (auto s = r.choice(c, cp, {"none", "skillen", "sun"})) {
          sp.shifting = *s == "skillen" ? sim::ParticleShifting::Skillen
                        : *s == "sun"   ? sim::ParticleShifting::Sun
                                        : sim::ParticleShifting::None;
        }
      });
      for (const char* key : {"coefficient", "free_surface"}) {
        with(x, q, key, [&](const json& c, const std::string& cp) {
          if (sp.shifting == sim::ParticleShifting::None) {
            r.error(cp, "only applies with a particle shifting type 'skillen' or 'sun'");
            return;
          }
          const bool coefficient = key[0] == 'c';
          if (auto s = r.number(c, cp);
              s && r.within(cp, *s, 0.0, coefficient ? 100.0 : static_cast<double>(sp.dimension)))
            (coefficient ? sp.shiftingCoefficient : sp.shiftingFreeSurface) = *s;
        });
      }
    });
    with(v, p, "eos", [&](const json& x, const std::string& q) {
      if (auto s = r.choice(x, q, {"tait", "linear"}))
        sp.eos = *s == "linear" ? sim::EquationOfState::Linear : sim::EquationOfState::Tait;
    });
    with(v, p, "integrator", [&](const json& x, const std::string& q) {
      if (auto s = r.choice(x, q, {"symplectic", "predictor_corrector", "verlet", "beeman"})) {
        sp.integrator = *s == "predictor_corrector" ? sim::Integrator::PredictorCorrector
                        : *s == "verlet"            ? sim::Integrator::Verlet
                        : *s == "beeman"            ? sim::Integrator::Beeman
                                                    : sim::Integrator::Symplectic;
      }
    });
    with(v, p, "verlet_euler_every", [&](const json& x, const std::string& q) {
      if (sp.integrator != sim::Integrator::Verlet && v.contains("integrator")) {
        r.error(q, "only applies with integrator 'verlet'");
        return;
      }
      if (auto s = r.integer(x, q); s && r.within(q, static_cast<double>(*s), 1, 100000))
        sp.verletEulerEvery = static_cast<int>(*s);
    });
    with(v, p, "cfl", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.openClosed(q, *s, 0.0, 1.0)) sp.cfl = *s;
    });
    with(v, p, "boundary_layers", [&](const json& x, const std::string& q) {
      if (auto s = r.integer(x, q); s && r.within(q, static_cast<double>(*s), 1, 16))
        sp.boundaryLayers = static_cast<int>(*s);
    });
    with(v, p, "viscosity", [&](const json& x, const std::string& q) {
      if (!r.object(x, q,
                    {"type", "alpha", "beta", "nu", "smagorinsky", "blin", "epsilon", "form"}))
        return;
      std::string typeName = dfsph ? "xsph" : "artificial";
      with(x, q, "type", [&](const json& t, const std::string& tp) {
        if (auto s = r.choice(t, tp, {"artificial", "laminar", "laminar_sps", "xsph", "none"})) {
          typeName = *s;
          sp.viscosity = *s == "none"          ? sim::ViscosityType::None
                         : *s == "laminar"     ? sim::ViscosityType::Laminar
                         : *s == "laminar_sps" ? sim::ViscosityType::LaminarSps
                         : *s == "xsph"        ? sim::ViscosityType::Xsph
                                               : sim::ViscosityType::Artificial;
          if (dfsph && sp.viscosity == sim::ViscosityType::Artificial) {
            r.error(tp,
                    "'artificial' needs a speed of sound and does not apply with "
                    "/solver/method 'dfsph' (use 'xsph', 'laminar' or 'none')");
          } else if (dfsph && sp.viscosity == sim::ViscosityType::LaminarSps) {
            r.error(tp, "'laminar_sps' does not apply with /solver/method 'dfsph' (use 'laminar')");
          } else if (!dfsph && sp.viscosity == sim::ViscosityType::Xsph) {
            r.error(tp, "'xsph' only applies with /solver/method 'dfsph'");
          }
        }
      });
      with(x, q, "epsilon", [&](const json& c, const std::string& cp) {
        if (sp.viscosity != sim::ViscosityType::Xsph) {
          r.error(cp, "only applies when the viscosity type is 'xsph'");
          return;
        }
        if (auto s = r.number(c, cp); s && r.within(cp, *s, 0.0, 1.0)) sp.xsphEpsilon = *s;
      });
      const bool laminar = sp.viscosity == sim::ViscosityType::Laminar ||
                           sp.viscosity == sim::ViscosityType::LaminarSps;
      with(x, q, "nu", [&](const json& c, const std::string& cp) {
        if (!laminar && (x.contains("type") || dfsph)) {
          r.error(cp, "only applies when the viscosity type is 'laminar' or 'laminar_sps'");
          return;
        }
        if (auto s = r.number(c, cp); s && r.greater(cp, *s, 0.0)) sp.laminarViscosity = *s;
      });
      with(x, q, "form", [&](const json& c, const std::string& cp) {
        if (sp.viscosity != sim::ViscosityType::Laminar || dfsph) {
          r.error(cp, "only applies with viscosity type 'laminar' and /solver/method 'wcsph'");
          return;
        }
        if (auto s = r.choice(c, cp, {"lo_shao", "morris", "monaghan"})) {
          sp.laminarForm = *s == "morris"     ? sim::LaminarForm::Morris
                           : *s == "monaghan" ? sim::LaminarForm::Monaghan
                                              : sim::LaminarForm::LoShao;
        }
      });
      for (const char* key : {"smagorinsky", "blin"}) {
        with(x, q, key, [&](const json& c, const std::string& cp) {
          if (sp.viscosity != sim::ViscosityType::LaminarSps && x.contains("type")) {
            r.error(cp, "only applies when the viscosity type is 'laminar_sps'");
            return;
          }
          if (auto s = r.number(c, cp); s && r.within(cp, *s, 0.0, 1.0))
            (key[0] == 's' ? sp.spsSmagorinsky : sp.spsBlin) = *s;
        });
      }
      for (const char* key : {"alpha", "beta"}) {
        with(x, q, key, [&](const json& c, const std::string& cp) {
          if (sp.viscosity != sim::ViscosityType::Artificial && (x.contains("type") || dfsph)) {
            r.error(cp, "does not apply when the viscosity type is '" + typeName + "'");
            return;
          }
          if (auto s = r.number(c, cp); s && r.atLeast(cp, *s, 0.0))
            (key[0] == 'a' ? sp.alpha : sp.beta) = *s;
        });
      }
    });
  });

  // Fluid blocks.
  if (auto it = root.find("fluid"); it == root.end()) {
    r.error("/fluid", "missing (required): a list of blocks {\"min\", \"max\"}");
  } else if (!it->is_array() || it->empty()) {
    r.error("/fluid", "expected a non-empty list of blocks, got " +
                          (it->is_array() ? std::string("an empty list") : describe(*it)));
  } else {
    double estimated = 0.0;
    for (std::size_t b = 0; b < it->size(); ++b) {
      const json& block = (*it)[b];
      const std::string p = "/fluid/" + std::to_string(b);
      if (!r.object(block, p, {"min", "max", "velocity", "lattice", "taylor_green_speed"}))
        continue;
      std::optional<Eigen::Vector3d> lo, hi;
      for (const char* key : {"min", "max"}) {
        const std::string q = p + "/" + key;
        auto v = block.find(key);
        if (v == block.end()) {
          r.error(q, "missing (required): " + std::to_string(shown) + " numbers, m");
          continue;
        }
        (key[1] == 'i' ? lo : hi) = r.vector(*v, q, n);
      }
      sim::FluidBlock fb;
      with(block, p, "velocity", [&](const json& v, const std::string& q) {
        if (auto u = r.vector(v, q, n)) fb.velocity = *u;
      });
      with(block, p, "lattice", [&](const json& v, const std::string& q) {
        if (auto s = r.choice(v, q, {"simple_cubic", "body_centred_cubic"})) {
          fb.lattice = *s == "body_centred_cubic" ? sim::Lattice::BodyCentredCubic
                                                  : sim::Lattice::SimpleCubic;
        }
      });
      with(block, p, "taylor_green_speed", [&](const json& v, const std::string& q) {
        if (auto s = r.number(v, q); s && r.atLeast(q, *s, 0.0)) fb.taylorGreenSpeed = *s;
      });
      if (!lo || !hi) continue;
      fb.box.min = *lo;
      fb.box.max = *hi;
      sp.fluid.push_back(fb);
      bool ordered = true;
      for (int i = 0; i < shown; ++i)
        ordered = ordered && (*hi)[i] > (*lo)[i];
      if (!ordered) {
        r.error(p, "min must be below max in every axis, got min " + vectorText(*lo, shown) +
                       " and max " + vectorText(*hi, shown));
        continue;
      }
      if (containerOk) {
        // A block may touch the walls; a tolerance of 1e-9 of the container size forgives
        // decimal rounding in the file.
        const double tol = 1e-9 * (sp.container.max - sp.container.min).norm();
        for (int i = 0; i < shown; ++i) {
          if ((*lo)[i] < sp.container.min[i] - tol || (*hi)[i] > sp.container.max[i] + tol) {
            r.error(p, "fluid block " + vectorText(*lo, shown) + " .. " + vectorText(*hi, shown) +
                           " is not inside the container " + vectorText(sp.container.min, shown) +
                           " .. " + vectorText(sp.container.max, shown));
            break;
          }
        }
      }
      if (spacingOk) {
        double count = 1.0;
        static constexpr const char* kAxis = "xyz";
        for (int i = 0; i < shown; ++i) {
          const double extent = (*hi)[i] - (*lo)[i];
          if (extent < sp.spacing * (1.0 - 1e-9)) {
            r.error(p, "block is " + formatNumber(extent) + " m thick along " + kAxis[i] +
                           ", less than the particle spacing /solver/spacing = " +
                           formatNumber(sp.spacing) + " m");
            count = 0.0;
            break;
          }
          count *= std::floor(extent / sp.spacing + 1e-9);
        }
        estimated += count;
      }
    }
    if (estimated > kMaxFluidParticles) {
      r.error("/solver/spacing", "the fluid blocks would hold about " +
                                     formatNumber(std::round(estimated)) +
                                     " particles, more than the limit of " +
                                     formatNumber(kMaxFluidParticles) + "; use a larger spacing");
    }
  }

  // Obstacles (read after the fluid: sim::validateObstacles() checks overlaps and reach).
  with(root, "", "obstacles", [&](const json& list, const std::string& p) {
    if (!list.is_array()) {
      r.error(p, "expected a list of obstacles, got " + describe(list));
      return;
    }
    constexpr double kDegrees = M_PI / 180.0;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const json& o = list[k];
      const std::string op = p + "/" + std::to_string(k);
      if (!r.object(
              o, op,
              {"shape", "min", "max", "center", "radius", "length", "axis", "color", "motion"}))
        continue;
      sim::Obstacle ob;
      std::string shape = "box";
      bool ok = true;
      with(o, op, "shape", [&](const json& x, const std::string& q) {
        if (auto m = r.choice(x, q, {"box", "sphere", "cylinder"}))
          shape = *m;
        else
          ok = false;
      });
      const bool shapeKnown = ok;
      ob.shape = shape == "sphere"     ? sim::ObstacleShape::Sphere
                 : shape == "cylinder" ? sim::ObstacleShape::Cylinder
                                       : sim::ObstacleShape::Box;
      // Which keys each shape takes; the others are errors, not silently ignored.
      const std::vector<std::string> keys =
          shape == "box"      ? std::vector<std::string>{"min", "max"}
          : shape == "sphere" ? std::vector<std::string>{"center", "radius"}
                              : std::vector<std::string>{"center", "radius", "length", "axis"};
      for (const char* key : {"min", "max", "center", "radius", "length", "axis"}) {
        if (!shapeKnown) break;
        const bool wanted = std::find(keys.begin(), keys.end(), key) != keys.end();
        if (!wanted && o.contains(key)) {
          r.error(op + "/" + key,
                  "does not apply to shape '" + shape + "' (it takes " + quotedList(keys) + ")");
          ok = false;
        }
        if (wanted && !o.contains(key) && std::string(key) != "axis") {
          r.error(op + "/" + key, std::string("missing (required for shape '") + shape + "')");
          ok = false;
        }
      }
      with(o, op, "min", [&](const json& x, const std::string& q) {
        if (auto c = r.vector(x, q, n))
          ob.box.min = *c;
        else
          ok = false;
      });
      with(o, op, "max", [&](const json& x, const std::string& q) {
        if (auto c = r.vector(x, q, n))
          ob.box.max = *c;
        else
          ok = false;
      });
      with(o, op, "center", [&](const json& x, const std::string& q) {
        if (auto c = r.vector(x, q, n))
          ob.centre = *c;
        else
          ok = false;
      });
      with(o, op, "radius", [&](const json& x, const std::string& q) {
        if (auto d = r.number(x, q); d && r.greater(q, *d, 0.0))
          ob.radius = *d;
        else
          ok = false;
      });
      with(o, op, "length", [&](const json& x, const std::string& q) {
        if (auto d = r.number(x, q); d && r.greater(q, *d, 0.0))
          ob.length = *d;
        else
          ok = false;
      });
      with(o, op, "axis", [&](const json& x, const std::string& q) {
        if (auto m = r.choice(x, q, {"x", "y", "z"}))
          ob.axis = (*m)[0] - 'x';
        else
          ok = false;
      });
      Eigen::Vector3f color(0.6f, 0.35f, 0.2f);
      with(o, op, "color", [&](const json& x, const std::string& q) {
        if (auto c = r.vector(x, q, 3)) {
          if (c->minCoeff() < 0.0 || c->maxCoeff() > 1.0)
            r.error(q, "components must be in [0, 1], got " + vectorText(*c, 3));
          else
            color = toFloat(*c);
        }
      });
      with(o, op, "motion", [&](const json& m, const std::string& mp) {
        if (!r.object(m, mp,
                      {"type", "axis", "hinge", "amplitude", "period", "phase", "ramp", "times",
                       "displacements"})) {
          ok = false;
          return;
        }
        sim::Motion& mo = ob.motion;
        std::string type;
        if (auto it = m.find("type"); it == m.end()) {
          r.error(mp + "/type", "missing (required): 'piston' or 'flap'");
          ok = false;
        } else if (auto t = r.choice(*it, mp + "/type", {"piston", "flap"})) {
          type = *t;
          mo.type = type == "flap" ? sim::MotionType::Flap : sim::MotionType::Piston;
        } else {
          ok = false;
        }
        const bool flap = type == "flap";
        // Defaults: a piston pushes along +x; a flap turns about +z (the only axis in 2D).
        mo.axis = flap ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
        with(m, mp, "axis", [&](const json& x, const std::string& q) {
          if (flap && dim == 2) {
            r.error(q, "a 2D flap turns about z; leave the axis out");
            ok = false;
            return;
          }
          auto a = r.vector(x, q, flap ? 3 : n);
          if (!a || !(a->norm() > 0.0)) {
            if (a) r.error(q, "must not be the zero vector");
            ok = false;
            return;
          }
          mo.axis = a->normalized();
        });
        with(m, mp, "hinge", [&](const json& x, const std::string& q) {
          if (!flap) {
            r.error(q, "only applies to a 'flap'");
            ok = false;
            return;
          }
          if (auto c = r.vector(x, q, n))
            mo.hinge = *c;
          else
            ok = false;
        });
        if (flap && !m.contains("hinge")) {
          r.error(mp + "/hinge", "missing (required for a flap): a point on the rotation axis");
          ok = false;
        }
        const bool series = m.contains("times") || m.contains("displacements");
        with(m, mp, "amplitude", [&](const json& x, const std::string& q) {
          if (series) {
            r.error(q, "not with a time series (times, displacements)");
            ok = false;
            return;
          }
          if (auto d = r.number(x, q))
            mo.amplitude = flap ? *d * kDegrees : *d;
          else
            ok = false;
        });
        if (!series && !m.contains("amplitude") && !type.empty()) {
          r.error(mp + "/amplitude", std::string("missing (required): the stroke amplitude, ") +
                                         (flap ? "degrees" : "m") +
                                         (flap ? "" : ", or times and displacements"));
          ok = false;
        }
        with(m, mp, "period", [&](const json& x, const std::string& q) {
          if (series) {
            r.error(q, "not with a time series (times, displacements)");
            ok = false;
            return;
          }
          if (auto d = r.number(x, q); d && r.greater(q, *d, 0.0))
            mo.period = *d;
          else
            ok = false;
        });
        for (const char* key : {"phase", "ramp"}) {
          with(m, mp, key, [&](const json& x, const std::string& q) {
            if (series) {
              r.error(q, "not with a time series (times, displacements)");
              ok = false;
              return;
            }
            auto d = r.number(x, q);
            if (!d || (key[0] == 'r' && !r.atLeast(q, *d, 0.0))) {
              ok = false;
              return;
            }
            (key[0] == 'p' ? mo.phase : mo.ramp) = key[0] == 'p' ? *d * kDegrees : *d;
          });
        }
        for (const char* key : {"times", "displacements"}) {
          with(m, mp, key, [&](const json& x, const std::string& q) {
            if (flap) {
              r.error(q, "a time series drives a 'piston' only");
              ok = false;
              return;
            }
            if (!x.is_array() || x.size() < 2) {
              r.error(q, "expected a list of at least 2 numbers, got " + describe(x));
              ok = false;
              return;
            }
            std::vector<double>& out = key[0] == 't' ? mo.times : mo.displacements;
            for (std::size_t i = 0; i < x.size(); ++i) {
              if (auto d = r.number(x[i], q + "/" + std::to_string(i)))
                out.push_back(*d);
              else
                ok = false;
            }
          });
        }
        if (series && (!m.contains("times") || !m.contains("displacements"))) {
          r.error(mp, "a time series needs both times and displacements");
          ok = false;
        }
        if (!mo.times.empty() && mo.times.size() == mo.displacements.size()) {
          for (std::size_t i = 1; i < mo.times.size(); ++i) {
            if (!(mo.times[i] > mo.times[i - 1])) {
              r.error(mp + "/times", "must increase strictly");
              ok = false;
              break;
            }
          }
        }
      });
      // A broken obstacle keeps its place in the list (so that later indices match the file)
      // and its follow-up messages from sim::validateObstacles() are suppressed.
      if (!ok) r.markReported(op);
      sp.obstacles.push_back(ob);
      scene.obstacleColors.push_back(color);
    }
  });

  // Physics.
  with(root, "", "physics", [&](const json& v, const std::string& p) {
    if (!r.object(v, p,
                  {"rest_density", "sound_speed", "sound_speed_factor", "body_force",
                   "background_pressure"}))
      return;
    with(v, p, "body_force", [&](const json& x, const std::string& q) {
      if (auto f = r.vector(x, q, n)) sp.bodyForce = *f;
    });
    with(v, p, "background_pressure", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.atLeast(q, *s, 0.0)) sp.backgroundPressure = *s;
    });
    with(v, p, "rest_density", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.greater(q, *s, 0.0)) sp.restDensity = *s;
    });
    if (sp.method == sim::SolverMethod::Dfsph) {
      for (const char* key : {"sound_speed", "sound_speed_factor"}) {
        if (v.contains(key))
          r.error(p + "/" + key, "does not apply with /solver/method 'dfsph' (incompressible)");
      }
    }
    if (v.contains("sound_speed") && v.contains("sound_speed_factor")) {
      r.error(p, "give either sound_speed or sound_speed_factor, not both");
      return;
    }
    with(v, p, "sound_speed", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.greater(q, *s, 0.0)) sp.soundSpeed = *s;
    });
    with(v, p, "sound_speed_factor", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.greater(q, *s, 0.0)) sp.soundSpeedFactor = *s;
    });
  });

  // Time.
  sp.endTime = 1.0;
  with(root, "", "time", [&](const json& v, const std::string& p) {
    if (!r.object(v, p, {"end", "fps"})) return;
    with(v, p, "end", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.greater(q, *s, 0.0)) sp.endTime = *s;
    });
    with(v, p, "fps", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.openClosed(q, *s, 0.0, 10000.0)) scene.fps = *s;
    });
  });
  if (sp.endTime * scene.fps > kMaxFrames) {
    r.error("/time", "end * fps asks for " + formatNumber(std::floor(sp.endTime * scene.fps) + 1) +
                         " frames, more than the limit of " + std::to_string(kMaxFrames));
  }

  // Output.
  render::View& view = scene.view;
  with(root, "", "output", [&](const json& v, const std::string& p) {
    if (!r.object(v, p,
                  {"frames", "width", "height", "particles", "video", "export_vtu", "export_csv",
                   "cache", "checkpoint_every"}))
      return;
    with(v, p, "export_vtu", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.particlesVtu = *b;
    });
    with(v, p, "export_csv", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.particlesCsv = *b;
    });
    with(v, p, "cache", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.cache = *b;
    });
    with(v, p, "checkpoint_every", [&](const json& x, const std::string& q) {
      if (auto s = r.integer(x, q); s && r.within(q, static_cast<double>(*s), 0, kMaxFrames))
        scene.output.checkpointEvery = static_cast<int>(*s);
    });
    with(v, p, "frames", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.frames = *b;
    });
    with(v, p, "particles", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.particles = *b;
    });
    with(v, p, "video", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.video = *b;
    });
    for (const char* key : {"width", "height"}) {
      with(v, p, key, [&](const json& x, const std::string& q) {
        if (auto s = r.integer(x, q); s && r.within(q, static_cast<double>(*s), 16, kMaxImageSide))
          (key[0] == 'w' ? view.width : view.height) = static_cast<int>(*s);
      });
    }
  });

  // Camera: every key optional; position and target absent -> framed automatically.
  std::optional<Eigen::Vector3d> camPos, camTarget;
  Eigen::Vector3d camUp(0.0, 1.0, 0.0);
  double fov = 40.0;
  bool cameraOk = true;
  with(root, "", "camera", [&](const json& v, const std::string& p) {
    if (!r.object(v, p, {"position", "target", "up", "fov", "mode", "orbit", "path"})) {
      cameraOk = false;
      return;
    }
    with(v, p, "position", [&](const json& x, const std::string& q) {
      camPos = r.vector(x, q, 3);
      cameraOk = cameraOk && camPos.has_value();
    });
    with(v, p, "target", [&](const json& x, const std::string& q) {
      camTarget = r.vector(x, q, 3);
      cameraOk = cameraOk && camTarget.has_value();
    });
    with(v, p, "up", [&](const json& x, const std::string& q) {
      auto u = r.vector(x, q, 3);
      if (!u) {
        cameraOk = false;
      } else if (u->norm() == 0.0) {
        r.error(q, "must not be the zero vector");
        cameraOk = false;
      } else {
        camUp = *u;
      }
    });
    with(v, p, "fov", [&](const json& x, const std::string& q) {
      auto s = r.number(x, q);
      if (s && s > 0.0 && s < 180.0) {
        fov = *s;
      } else {
        if (s) r.error(q, "must be in (0, 180) degrees, got " + formatNumber(*s));
        cameraOk = false;
      }
    });
  });
  {
    const double aspect = static_cast<double>(view.width) / view.height;
    render::Camera framed = autoCamera(sp.container, sp.dimension, static_cast<float>(fov), aspect);
    scene.cameraAuto = !camPos.has_value();
    view.camera.fovYDegrees = static_cast<float>(fov);
    view.camera.up = toFloat(camUp.normalized());
    view.camera.target = camTarget ? toFloat(*camTarget) : framed.target;
    if (camPos) {
      view.camera.position = toFloat(*camPos);
    } else if (camTarget) {
      // Keep the automatic viewing direction and distance, aimed at the given target.
      view.camera.position = view.camera.target + (framed.position - framed.target);
    } else {
      view.camera.position = framed.position;
    }
    // An automatic camera is well formed by construction (and meaningless while the container
    // is broken); only check what the user gave.
    if (cameraOk && (camPos || camTarget || camUp != Eigen::Vector3d(0.0, 1.0, 0.0))) {
      const Eigen::Vector3f forward = view.camera.target - view.camera.position;
      if (forward.norm() < 1e-9f) {
        r.error("/camera", "position and target must differ");
      } else if (forward.normalized().cross(view.camera.up).norm() < 1e-6f) {
        r.error("/camera/up", "must not be parallel to the viewing direction (target - position)");
      }
    }
  }

  // Camera animation: the fixed camera above supplies every default.
  {
    render::CameraAnimation& anim = scene.cameraAnimation;
    const render::Camera& fixed = view.camera;
    const Eigen::Vector3f centre = toFloat(0.5 * (sp.container.min + sp.container.max));
    anim.orbitCentre = centre;
    const Eigen::Vector3f rel = fixed.position - centre;
    anim.orbitRadius = std::hypot(rel.x(), rel.z());
    anim.orbitHeight = rel.y();
    anim.orbitStartDegrees = static_cast<float>(std::atan2(rel.x(), rel.z()) * 180.0 / M_PI);
    const json* cam =
        root.contains("camera") && root["camera"].is_object() ? &root["camera"] : nullptr;
    std::string mode = "fixed";
    if (cam) {
      const bool hasOrbit = cam->contains("orbit"), hasPath = cam->contains("path");
      if (hasOrbit && hasPath) r.error("/camera", "give either orbit or path, not both");
      if (hasOrbit) mode = "orbit";
      if (hasPath) mode = "path";
      with(*cam, "/camera", "mode", [&](const json& x, const std::string& q) {
        if (auto m = r.choice(x, q, {"fixed", "orbit", "path"})) {
          if ((*m == "fixed" && (hasOrbit || hasPath)) || (*m == "orbit" && hasPath) ||
              (*m == "path" && hasOrbit))
            r.error(q, "'" + *m + "' does not match the camera's " + (hasOrbit ? "orbit" : "path") +
                           " section");
          else if (*m == "path" && !hasPath)
            r.error(q, "'path' needs /camera/path with its keys");
          else if (*m == "orbit" && !hasOrbit)
            mode = "orbit";  // every orbit value from the fixed camera
          else
            mode = *m;
        }
      });
      with(*cam, "/camera", "orbit", [&](const json& v, const std::string& p) {
        if (!r.object(v, p, {"center", "radius", "height", "degrees_per_second", "start_degrees"}))
          return;
        with(v, p, "center", [&](const json& x, const std::string& q) {
          if (auto c = r.vector(x, q, 3)) anim.orbitCentre = toFloat(*c);
        });
        with(v, p, "radius", [&](const json& x, const std::string& q) {
          if (auto d = r.number(x, q); d && r.greater(q, *d, 0.0))
            anim.orbitRadius = static_cast<float>(*d);
        });
        with(v, p, "height", [&](const json& x, const std::string& q) {
          if (auto d = r.number(x, q)) anim.orbitHeight = static_cast<float>(*d);
        });
        with(v, p, "degrees_per_second", [&](const json& x, const std::string& q) {
          if (auto d = r.number(x, q); d && r.within(q, *d, -36000.0, 36000.0))
            anim.orbitDegreesPerSecond = static_cast<float>(*d);
        });
        with(v, p, "start_degrees", [&](const json& x, const std::string& q) {
          if (auto d = r.number(x, q)) anim.orbitStartDegrees = static_cast<float>(*d);
        });
        if (!(anim.orbitRadius > 1e-6f))
          r.error(p, "the orbit radius is 0 (the camera is above the centre); give radius");
      });
      with(*cam, "/camera", "path", [&](const json& v, const std::string& p) {
        if (!r.object(v, p, {"interpolation", "keys"})) return;
        with(v, p, "interpolation", [&](const json& x, const std::string& q) {
          if (auto m = r.choice(x, q, {"smooth", "linear"})) anim.smooth = *m == "smooth";
        });
        auto keys = v.find("keys");
        if (keys == v.end()) return;  // no keys: the fixed camera throughout
        if (!keys->is_array() || keys->empty()) {
          r.error(p + "/keys", "expected a list of at least one key {\"time\": ...}");
          return;
        }
        for (std::size_t i = 0; i < keys->size(); ++i) {
          const std::string kp = p + "/keys/" + std::to_string(i);
          const json& k = (*keys)[i];
          if (!r.object(k, kp, {"time", "position", "target", "fov"})) continue;
          render::CameraKey key;
          key.position = fixed.position;
          key.target = fixed.target;
          key.fovYDegrees = fixed.fovYDegrees;
          bool timeOk = false;
          with(k, kp, "time", [&](const json& x, const std::string& q) {
            if (auto d = r.number(x, q); d && r.atLeast(q, *d, 0.0)) {
              key.time = *d;
              timeOk = true;
            }
          });
          if (!k.contains("time")) {
            if (i == 0)
              timeOk = true;  // the first key defaults to t = 0
            else
              r.error(kp + "/time", "missing (required after the first key): seconds");
          }
          with(k, kp, "position", [&](const json& x, const std::string& q) {
            if (auto c = r.vector(x, q, 3)) key.position = toFloat(*c);
          });
          with(k, kp, "target", [&](const json& x, const std::string& q) {
            if (auto c = r.vector(x, q, 3)) key.target = toFloat(*c);
          });
          with(k, kp, "fov", [&](const json& x, const std::string& q) {
            if (auto d = r.number(x, q); d && *d > 0.0 && *d < 180.0)
              key.fovYDegrees = static_cast<float>(*d);
            else if (d)
              r.error(q, "must be in (0, 180) degrees, got " + formatNumber(*d));
          });
          const Eigen::Vector3f f = key.target - key.position;
          if (f.norm() < 1e-9f)
            r.error(kp, "position and target must differ");
          else if (f.normalized().cross(fixed.up).norm() < 1e-6f)
            r.error(kp, "looks along /camera/up; the image orientation is undefined");
          if (timeOk && !anim.keys.empty() && !(key.time > anim.keys.back().time))
            r.error(kp + "/time", "key times must increase strictly");
          anim.keys.push_back(key);
        }
      });
    }
    anim.mode = mode == "orbit"  ? render::CameraAnimation::Mode::Orbit
                : mode == "path" ? render::CameraAnimation::Mode::Path
                                 : render::CameraAnimation::Mode::Fixed;
  }

  // Render: anti-aliasing, shadows, walls.
  with(root, "", "render", [&](const json& v, const std::string& p) {
    if (!r.object(v, p,
                  {"antialias", "samples", "walls", "shadows", "shadow_map_size", "pcf_radius"}))
      return;
    with(v, p, "antialias", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, {"fxaa", "msaa", "none"}))
        view.antialias = *m == "fxaa"   ? render::AntiAlias::Fxaa
                         : *m == "msaa" ? render::AntiAlias::Msaa
                                        : render::AntiAlias::None;
    });
    with(v, p, "samples", [&](const json& x, const std::string& q) {
      if (auto d = r.integer(x, q)) {
        if (*d == 1 || *d == 2 || *d == 4 || *d == 8)
          view.samples = static_cast<int>(*d);
        else
          r.error(q, "expected 1, 2, 4 or 8 samples per pixel, got " + std::to_string(*d));
      }
      // Samples mean multisampling: alone they choose it (older scenes), next to another
      // anti-aliasing method they would be silently ignored, so that is an error.
      if (!v.contains("antialias"))
        view.antialias = render::AntiAlias::Msaa;
      else if (view.antialias != render::AntiAlias::Msaa)
        r.error(q, "samples apply only with \"antialias\": \"msaa\"");
    });
    with(v, p, "walls", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, {"glass", "cut_away", "hidden"}))
        view.walls = *m == "glass"      ? render::WallStyle::Glass
                     : *m == "cut_away" ? render::WallStyle::CutAway
                                        : render::WallStyle::Hidden;
    });
    with(v, p, "shadows", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) view.look.shadows = *b;
    });
    with(v, p, "shadow_map_size", [&](const json& x, const std::string& q) {
      if (auto d = r.integer(x, q); d && r.within(q, static_cast<double>(*d), 64, 8192))
        view.look.shadowMapSize = static_cast<int>(*d);
    });
    with(v, p, "pcf_radius", [&](const json& x, const std::string& q) {
      if (auto d = r.integer(x, q); d && r.within(q, static_cast<double>(*d), 0, 4))
        view.look.pcfRadius = static_cast<int>(*d);
    });
  });

  // Particle view.
  with(root, "", "particles", [&](const json& v, const std::string& p) {
    if (!r.object(v, p, {"field", "colormap", "range", "radius_ratio", "legend"})) return;
    ParticleViewSettings& pv = scene.particles;
    with(v, p, "field", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, render::particleFieldNames()))
        pv.field = *render::parseParticleField(*m);
    });
    with(v, p, "colormap", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, render::colorMapNames()))
        pv.colorMap = *render::parseColorMap(*m);
    });
    with(v, p, "range", [&](const json& x, const std::string& q) {
      if (auto c = r.vector(x, q, 2)) {
        if (!(c->y() > c->x()))
          r.error(q, "expected [min, max] with max > min, got " + vectorText(*c, 2));
        else
          pv.range = std::pair{static_cast<float>(c->x()), static_cast<float>(c->y())};
      }
    });
    with(v, p, "radius_ratio", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.openClosed(q, *d, 0.0, 4.0)) pv.radiusRatio = *d;
    });
    with(v, p, "legend", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) pv.legend = *b;
    });
  });

  with(root, "", "light", [&](const json& v, const std::string& p) {
    if (!r.object(v, p, {"direction", "color", "intensity"})) return;
    with(v, p, "direction", [&](const json& x, const std::string& q) {
      if (auto d = r.vector(x, q, 3)) {
        if (d->norm() == 0.0)
          r.error(q, "must not be the zero vector");
        else
          view.light.direction = toFloat(d->normalized());
      }
    });
    with(v, p, "color", [&](const json& x, const std::string& q) {
      if (auto c = r.vector(x, q, 3)) {
        if (c->minCoeff() < 0.0 || c->maxCoeff() > 1.0)
          r.error(q, "components must be in [0, 1], got " + vectorText(*c, 3));
        else
          view.light.color = toFloat(*c);
      }
    });
    with(v, p, "intensity", [&](const json& x, const std::string& q) {
      if (auto s = r.number(x, q); s && r.within(q, *s, 0.0, 100.0))
        view.light.intensity = static_cast<float>(*s);
    });
  });

  with(root, "", "material", [&](const json& v, const std::string& p) {
    if (!r.object(v, p,
                  {"water_color", "absorption", "absorption_color", "absorption_distance",
                   "refraction", "ior", "specular", "shininess"}))
      return;
    render::WaterLook& look = view.look;
    with(v, p, "absorption", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) look.absorption = *b;
    });
    with(v, p, "absorption_color", [&](const json& x, const std::string& q) {
      if (auto c = r.vector(x, q, 3)) {
        if (c->minCoeff() <= 0.0 || c->maxCoeff() > 1.0)
          r.error(q, "components must be in (0, 1], got " + vectorText(*c, 3));
        else
          look.absorptionColor = toFloat(*c);
      }
    });
    with(v, p, "absorption_distance", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.openClosed(q, *d, 0.0, 1000.0))
        look.absorptionDistance = static_cast<float>(*d);
    });
    with(v, p, "refraction", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 0.0, 0.5))
        look.refraction = static_cast<float>(*d);
    });
    with(v, p, "ior", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 1.0, 3.0))
        look.ior = static_cast<float>(*d);
    });
    with(v, p, "specular", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 0.0, 10.0))
        look.specular = static_cast<float>(*d);
    });
    with(v, p, "shininess", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 1.0, 10000.0))
        look.shininess = static_cast<float>(*d);
    });
    with(v, p, "water_color", [&](const json& x, const std::string& q) {
      if (auto c = r.vector(x, q, 3)) {
        if (c->minCoeff() < 0.0 || c->maxCoeff() > 1.0)
          r.error(q, "components must be in [0, 1], got " + vectorText(*c, 3));
        else
          view.waterColor = toFloat(*c);
      }
    });
  });

  with(root, "", "surface", [&](const json& v, const std::string& p) {
    // Read in 2D and 3D: the 2D water region (ignored by 3D scenes).
    const auto read2d = [&] {
      with(v, p, "view_2d", [&](const json& x, const std::string& q) {
        if (auto m = r.choice(x, q, {"discs", "region"})) scene.output.region2d = *m == "region";
      });
      with(v, p, "contour_cell_ratio", [&](const json& x, const std::string& q) {
        if (auto d = r.number(x, q); d && r.within(q, *d, 0.05, 1.0)) scene.contour.cellRatio = *d;
      });
    };
    if (dim == 2) {
      if (v.is_object()) {
        for (const auto& item : v.items()) {
          if (item.key() != "view_2d" && item.key() != "contour_cell_ratio" &&
              item.key() != "tag_support_ratio")
            r.error(p + "/" + item.key(), "applies to 3D scenes only");
        }
      }
      if (!r.object(
              v, p,
              {"voxel_ratio", "radius_ratio", "smooth_iterations", "adaptivity", "mesher", "method",
               "averaging_ratio", "tagged_raster", "tag_threshold", "tag_support_ratio",
               "export_vdb", "export_ply", "view_2d", "contour_cell_ratio"}))
        return;
      read2d();
      with(v, p, "tag_support_ratio", [&](const json& x, const std::string& q) {
        if (auto d = r.number(x, q); d && r.within(q, *d, 1.0, 4.0))
          scene.contour.supportRatio = *d;
      });
      return;
    }
    if (!r.object(
            v, p,
            {"voxel_ratio", "radius_ratio", "smooth_iterations", "adaptivity", "mesher", "method",
             "averaging_ratio", "tagged_raster", "tag_threshold", "tag_support_ratio", "export_vdb",
             "export_ply", "view_2d", "contour_cell_ratio"}))
      return;
    read2d();
    surface::SurfaceParams& s = scene.surface;
    with(v, p, "voxel_ratio", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.openClosed(q, *d, 0.0, 4.0)) s.voxelRatio = *d;
    });
    with(v, p, "radius_ratio", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.openClosed(q, *d, 0.0, 4.0)) s.radiusRatio = *d;
    });
    with(v, p, "smooth_iterations", [&](const json& x, const std::string& q) {
      if (auto d = r.integer(x, q); d && r.within(q, static_cast<double>(*d), 0, 50))
        s.smoothIterations = static_cast<int>(*d);
    });
    with(v, p, "adaptivity", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 0.0, 1.0)) s.adaptivity = *d;
    });
    with(v, p, "mesher", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, {"sluice", "openvdb"}))
        s.mesher = *m == "sluice" ? surface::Mesher::Sluice : surface::Mesher::OpenVdb;
    });
    with(v, p, "method", [&](const json& x, const std::string& q) {
      if (auto m = r.choice(x, q, {"filter_chain", "averaged_positions"})) {
        s.method = *m == "filter_chain" ? surface::SmoothMethod::FilterChain
                                        : surface::SmoothMethod::AveragedPositions;
      }
    });
    with(v, p, "averaging_ratio", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 0.5, 4.0)) s.averagingRatio = *d;
    });
    with(v, p, "tagged_raster", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) s.taggedRaster = *b;
    });
    with(v, p, "tag_threshold", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 0.01, 0.9)) s.tagging.threshold = *d;
    });
    with(v, p, "tag_support_ratio", [&](const json& x, const std::string& q) {
      if (auto d = r.number(x, q); d && r.within(q, *d, 1.0, 4.0)) s.tagging.supportRatio = *d;
    });
    with(v, p, "export_vdb", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.surfaceVdb = *b;
    });
    with(v, p, "export_ply", [&](const json& x, const std::string& q) {
      if (auto b = r.boolean(x, q)) scene.output.surfacePly = *b;
    });
  });

  view.drawContainer = true;
  view.containerMin = toFloat(sp.container.min);
  view.containerMax = toFloat(sp.container.max);
  view.shapes = obstacleShapes(sp, scene.obstacleColors, 0.0);

  readProbes(r, root, scene, n);
  // Wall-force probes need the boundary accelerations; nothing else pays for them.
  scene.sim.boundaryForces =
      std::any_of(scene.probes.list.begin(), scene.probes.list.end(),
                  [](const ProbeSettings& ps) { return ps.def.kind == sim::ProbeKind::Force; });

  // The modules' own checks are the second line of defence; skip what the loader already
  // reported so a bad value is not named twice.
  r.addExternal(sp.validate());
  if (sp.dimension == 3) r.addExternal(scene.surface.validate());

  if (!r.errors().empty()) throw InputError(r.errors());
  scene.source = std::string(text);
  json simPart = json::object(), lookPart = json::object();
  const auto& excluded = simulationKeysExcluded();
  for (const auto& item : root.items()) {
    const bool look = std::find(excluded.begin(), excluded.end(), item.key()) != excluded.end();
    (look ? lookPart : simPart)[item.key()] = canonical(item.value());
  }
  scene.simCanonical = simPart.dump();
  scene.simSha256 = sha256Hex(scene.simCanonical);
  scene.lookSha256 = sha256Hex(lookPart.dump());
  return scene;
}

const std::vector<std::string>& simulationKeysExcluded() {
  static const std::vector<std::string> keys = {"name",     "output",  "camera", "light",
                                                "material", "surface", "render", "particles"};
  return keys;
}

std::vector<std::string> simulationDifferences(const Scene& a, const Scene& b, std::size_t limit) {
  std::vector<std::string> out;
  const json ja = json::parse(a.simCanonical), jb = json::parse(b.simCanonical);
  for (const auto& op : json::diff(ja, jb)) {
    if (out.size() >= limit) break;
    std::string path = op.value("path", "");
    if (path.empty()) path = "/";
    if (std::find(out.begin(), out.end(), path) == out.end()) out.push_back(path);
  }
  return out;
}

Scene loadScene(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError("cannot read scene '" + path.string() + "': no such file");
  if (std::filesystem::is_directory(path, ec))
    throw InputError("cannot read scene '" + path.string() + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read scene '" + path.string() + "': " + std::strerror(errno));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad())
    throw InputError("cannot read scene '" + path.string() + "': " + std::strerror(errno));
  return parseScene(text, path.filename().string(), path);
}

}  // namespace sluice::app
