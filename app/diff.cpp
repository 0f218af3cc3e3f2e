#include "app/diff.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "common/errors.h"
#include "render/common/image_diff.h"
#include "render/gl/png_io.h"

namespace sluice::app {
namespace fs = std::filesystem;

namespace {

struct PairResult {
  bool ok = false;
  bool sizeMismatch = false;
};

std::string psnrText(double psnr) {
  if (std::isinf(psnr)) return "inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", psnr);
  return buf;
}

PairResult comparePair(const fs::path& a, const fs::path& b, const std::string& name,
                       const DiffOptions& o, const std::optional<fs::path>& heatPath,
                       std::ostream& out) {
  const render::Image ia = render::readPng(a);
  const render::Image ib = render::readPng(b);
  PairResult r;
  if (ia.width != ib.width || ia.height != ib.height) {
    r.sizeMismatch = true;
    if (!o.quiet) {
      out << name << ": DIFFERENT size " << ia.width << "x" << ia.height << " vs " << ib.width
          << "x" << ib.height << '\n';
    }
    return r;
  }
  const render::ImageDiff d = render::compareImages(ia, ib, o.threshold);
  r.ok = d.fractionOver() <= o.maxFraction;
  if (!o.quiet) {
    char line[320];
    std::snprintf(line, sizeof line,
                  "%s: max %d, over %d: %zu px (%.4f %%), mean %.4f, PSNR %s dB, SSIM %.6f: %s",
                  name.c_str(), d.maxAbs, o.threshold, d.differingPixels, 100.0 * d.fractionOver(),
                  d.meanAbs, psnrText(d.psnr).c_str(), d.ssim, r.ok ? "ok" : "DIFFERENT");
    out << line << '\n';
  }
  if (heatPath) render::writePng(*heatPath, render::diffHeatMap(ia, ib, o.threshold));
  return r;
}

std::set<std::string> pngNames(const fs::path& dir) {
  std::set<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".png") names.insert(it->path().filename().string());
  }
  if (ec) throw InputError("diff: cannot list '" + dir.string() + "': " + ec.message());
  return names;
}

}  // namespace

int runDiff(const DiffOptions& o, std::ostream& out) {
  std::error_code ec;
  for (const fs::path& p : {o.a, o.b}) {
    if (!fs::exists(p, ec)) throw InputError("diff: '" + p.string() + "': no such file or folder");
  }
  if (o.threshold < 0 || o.threshold > 255)
    throw InputError("diff: --threshold must be in [0, 255]");
  if (!(o.maxFraction >= 0.0 && o.maxFraction <= 1.0))
    throw InputError("diff: --max-fraction must be in [0, 1]");
  const bool dirA = fs::is_directory(o.a, ec), dirB = fs::is_directory(o.b, ec);
  if (dirA != dirB) {
    throw InputError("diff: '" + (dirA ? o.a : o.b).string() + "' is a folder but '" +
                     (dirA ? o.b : o.a).string() + "' is not; compare two files or two folders");
  }
  if (!dirA) {
    const PairResult r = comparePair(o.a, o.b, o.b.filename().string(), o, o.out, out);
    out << (r.ok ? "within tolerance" : "out of tolerance") << " (threshold " << o.threshold
        << ", max fraction " << o.maxFraction << ")\n";
    return r.ok ? 0 : 1;
  }

  const std::set<std::string> namesA = pngNames(o.a), namesB = pngNames(o.b);
  if (namesA.empty() && namesB.empty())
    throw InputError("diff: neither '" + o.a.string() + "' nor '" + o.b.string() +
                     "' holds PNG files");
  if (o.out) {
    fs::create_directories(*o.out, ec);
    if (ec || !fs::is_directory(*o.out))
      throw InputError("diff: cannot create heat-map folder '" + o.out->string() + "'");
  }
  std::set<std::string> all = namesA;
  all.insert(namesB.begin(), namesB.end());
  int within = 0, different = 0, missing = 0;
  for (const std::string& name : all) {
    const bool inA = namesA.count(name) != 0, inB = namesB.count(name) != 0;
    if (!inA || !inB) {
      ++missing;
      if (!o.quiet) out << name << ": MISSING from " << (inA ? o.b : o.a).string() << '\n';
      continue;
    }
    // The heat map is written only for pairs out of tolerance: compare first, then redo with
    // the path (cheap next to reading the PNGs twice would be; small frames dominate tests).
    PairResult r = comparePair(o.a / name, o.b / name, name, o, std::nullopt, out);
    if (!r.ok && !r.sizeMismatch && o.out) {
      const render::Image ia = render::readPng(o.a / name), ib = render::readPng(o.b / name);
      render::writePng(*o.out / name, render::diffHeatMap(ia, ib, o.threshold));
    }
    r.ok ? ++within : ++different;
  }
  out << "compared " << all.size() << " frame" << (all.size() == 1 ? "" : "s") << ": " << within
      << " within tolerance, " << different << " out of tolerance, " << missing
      << " missing (threshold " << o.threshold << ", max fraction " << o.maxFraction << ")\n";
  return different == 0 && missing == 0 ? 0 : 1;
}

}  // namespace sluice::app
