#include <cmath>
#include <sstream>
#include <string>

#include "sim/format.h"
#include "sim/params.h"

namespace sluice::sim {
namespace {

std::string fmt(double v) {
  return formatNumber(v);
}

std::string fmtVec(const Eigen::Vector3d& v, int dim) {
  return formatVector(v, dim);
}

bool finite(const Eigen::Vector3d& v, int dim) {
  for (int d = 0; d < dim; ++d) {
    if (!std::isfinite(v[d])) return false;
  }
  return true;
}

}  // namespace

std::vector<std::string> SimParams::validate() const {
  std::vector<std::string> errors;
  auto add = [&](const std::string& path, const std::string& what) {
    errors.push_back(path + ": " + what);
  };
  // Positive and finite: NaN fails every comparison, so it is rejected too.
  auto positive = [&](const std::string& path, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) add(path, "must be > 0, got " + fmt(v));
  };
  auto nonNegative = [&](const std::string& path, double v) {
    if (!(v >= 0.0) || !std::isfinite(v)) add(path, "must be >= 0, got " + fmt(v));
  };

  const bool dimensionOk = dimension == 2 || dimension == 3;
  if (!dimensionOk) add("/dimension", "must be 2 or 3, got " + std::to_string(dimension));
  const int dim = dimensionOk ? dimension : 3;

  if (!finite(gravity, dim)) add("/gravity", "must be finite, got " + fmtVec(gravity, dim));
  if (!finite(bodyForce, dim)) {
    add("/physics/body_force", "must be finite, got " + fmtVec(bodyForce, dim));
  }

  bool containerOk = finite(container.min, dim) && finite(container.max, dim);
  if (!containerOk) {
    add("/container", "must be finite");
  } else {
    for (int d = 0; d < dim; ++d) {
      if (!(container.max[d] > container.min[d])) containerOk = false;
    }
    if (!containerOk) {
      add("/container/max", "must be greater than /container/min in every axis, got min " +
                                fmtVec(container.min, dim) + ", max " + fmtVec(container.max, dim));
    }
  }

  const bool spacingOk = spacing > 0.0 && std::isfinite(spacing);
  static constexpr const char* kAxis = "xyz";
  for (int d = dim; d < 3; ++d) {
    if (periodic[d]) add("/container/periodic", std::string("axis ") + kAxis[d] + " in 2D");
  }
  if (containerOk && spacingOk && smoothingRatio >= 1.0 && smoothingRatio <= 3.0) {
    // Three neighbour cells per period: distinct neighbour rows and a unique nearest image.
    const double support = (kernel == KernelType::Gaussian ? 3.0 : 2.0) * smoothingRatio * spacing;
    for (int d = 0; d < dim; ++d) {
      const double length = container.max[d] - container.min[d];
      if (periodic[d] && length < 3.0 * support) {
        add("/container/periodic", std::string("the period along ") + kAxis[d] + " (" +
                                       fmt(length) + " m) must be at least 3 kernel supports (" +
                                       fmt(3.0 * support) + " m)");
      }
    }
  }
  positive("/solver/spacing", spacing);
  if (!(smoothingRatio >= 1.0 && smoothingRatio <= 3.0)) {
    add("/solver/smoothing_ratio", "must be in [1, 3], got " + fmt(smoothingRatio));
  }
  positive("/physics/rest_density", restDensity);
  nonNegative("/physics/sound_speed", soundSpeed);
  nonNegative("/physics/background_pressure", backgroundPressure);
  if (!(taitGamma >= 1.0 && taitGamma <= 10.0)) {
    add("/physics/tait_gamma", "must be in [1, 10], got " + fmt(taitGamma));
  }
  if (integrator == Integrator::Verlet && (verletEulerEvery < 1 || verletEulerEvery > 100000)) {
    add("/solver/verlet_euler_every",
        "must be in [1, 100000], got " + std::to_string(verletEulerEvery));
  }
  if (!(cfl > 0.0 && cfl <= 1.0)) add("/solver/cfl", "must be in (0, 1], got " + fmt(cfl));
  if (viscosity == ViscosityType::Artificial) {
    nonNegative("/solver/viscosity/alpha", alpha);
    nonNegative("/solver/viscosity/beta", beta);
  }
  if (viscosity == ViscosityType::Laminar || viscosity == ViscosityType::LaminarSps) {
    positive("/solver/viscosity/nu", laminarViscosity);
  }
  if (laminarForm != LaminarForm::LoShao &&
      (viscosity != ViscosityType::Laminar || method != SolverMethod::Wcsph)) {
    add("/solver/viscosity/form",
        "only applies with viscosity type 'laminar' and /solver/method 'wcsph' ('laminar_sps' "
        "uses the Lo & Shao form)");
  }
  if (viscosity == ViscosityType::LaminarSps) {
    if (!(spsSmagorinsky >= 0.0 && spsSmagorinsky <= 1.0)) {
      add("/solver/viscosity/smagorinsky", "must be in [0, 1], got " + fmt(spsSmagorinsky));
    }
    if (!(spsBlin >= 0.0 && spsBlin <= 1.0)) {
      add("/solver/viscosity/blin", "must be in [0, 1], got " + fmt(spsBlin));
    }
  }
  if (shifting != ParticleShifting::None) {
    if (!(shiftingCoefficient >= 0.0 && shiftingCoefficient <= 100.0)) {
      add("/solver/particle_shifting/coefficient",
          "must be in [0, 100], got " + fmt(shiftingCoefficient));
    }
    if (!(shiftingFreeSurface >= 0.0 && shiftingFreeSurface <= dimension)) {
      add("/solver/particle_shifting/free_surface",
          "must be in [0, " + std::to_string(dimension) + "] (div r is " +
              std::to_string(dimension) + " inside the fluid), got " + fmt(shiftingFreeSurface));
    }
  }
  if (densityFilter != DensityFilter::None &&
      (densityFilterEvery < 1 || densityFilterEvery > 100000)) {
    add("/solver/density_filter/every",
        "must be in [1, 100000], got " + std::to_string(densityFilterEvery));
  }
  if (method == SolverMethod::Dfsph) {
    // The weakly compressible options have no meaning for the incompressible solver.
    if (viscosity == ViscosityType::Artificial) {
      add("/solver/viscosity/type",
          "'artificial' needs a speed of sound and does not apply with /solver/method 'dfsph' "
          "(use 'xsph', 'laminar' or 'none')");
    }
    if (densityDiffusion != 0.0)
      add("/solver/density_diffusion", "does not apply with /solver/method 'dfsph'");
    if (densityFilter != DensityFilter::None)
      add("/solver/density_filter", "does not apply with /solver/method 'dfsph'");
    if (kernelCorrection)
      add("/solver/kernel_correction", "does not apply with /solver/method 'dfsph'");
    if (shifting != ParticleShifting::None)
      add("/solver/particle_shifting", "does not apply with /solver/method 'dfsph'");
    if (viscosity == ViscosityType::LaminarSps) {
      add("/solver/viscosity/type",
          "'laminar_sps' does not apply with /solver/method 'dfsph' (use 'laminar')");
    }
    // Not built for the incompressible solver yet (docs/solver.md): refused, not ignored.
    if (!obstacles.empty())
      add("/obstacles",
          "obstacles and moving bodies are not supported with /solver/method 'dfsph'");
    if (boundaryType == BoundaryType::Repulsive)
      add("/solver/boundary_type", "'repulsive' does not apply with /solver/method 'dfsph'");
    if (periodic[0] || periodic[1] || periodic[2])
      add("/container/periodic", "periodic axes are not supported with /solver/method 'dfsph'");
    const DfsphParams& d = dfsph;
    if (!(d.maxDensityError > 0.0 && d.maxDensityError <= 0.1))
      add("/solver/dfsph/max_density_error", "must be in (0, 0.1], got " + fmt(d.maxDensityError));
    if (!(d.maxDivergenceError > 0.0 && d.maxDivergenceError <= 0.1)) {
      add("/solver/dfsph/max_divergence_error",
          "must be in (0, 0.1], got " + fmt(d.maxDivergenceError));
    }
    if (d.minIterations < 0 || d.minIterations > 1000)
      add("/solver/dfsph/min_iterations",
          "must be in [0, 1000], got " + std::to_string(d.minIterations));
    if (d.maxIterations < 1 || d.maxIterations > 10000 || d.maxIterations < d.minIterations) {
      add("/solver/dfsph/max_iterations",
          "must be in [max(1, min_iterations), 10000], got " + std::to_string(d.maxIterations));
    }
    if (d.maxDivergenceIterations < 1 || d.maxDivergenceIterations > 10000) {
      add("/solver/dfsph/max_divergence_iterations",
          "must be in [1, 10000], got " + std::to_string(d.maxDivergenceIterations));
    }
    if (!(d.maxTimeStep > 0.0 && d.maxTimeStep <= 1.0))
      add("/solver/dfsph/max_time_step", "must be in (0, 1] s, got " + fmt(d.maxTimeStep));
    if (positionJitter != 0.0)
      add("/solver/method", "the perturbed start (position jitter) is not implemented for 'dfsph'");
    if (viscosity == ViscosityType::Xsph && !(xsphEpsilon >= 0.0 && xsphEpsilon <= 1.0))
      add("/solver/viscosity/epsilon", "must be in [0, 1], got " + fmt(xsphEpsilon));
  } else if (viscosity == ViscosityType::Xsph) {
    add("/solver/viscosity/type", "'xsph' only applies with /solver/method 'dfsph'");
  }
  if (!(densityDiffusion >= 0.0 && densityDiffusion <= 1.0)) {
    add("/solver/density_diffusion/delta", "must be in [0, 1], got " + fmt(densityDiffusion));
  }
  if (boundaryLayers < 1 || boundaryLayers > 16) {
    add("/solver/boundary_layers", "must be in [1, 16], got " + std::to_string(boundaryLayers));
  }
  if (!(repulsiveStrength >= 0.0) || !std::isfinite(repulsiveStrength)) {
    add("/solver/repulsive_strength", "must be >= 0, got " + fmt(repulsiveStrength));
  }
  if (boundaryForces && boundaryType == BoundaryType::Repulsive) {
    // The repulsive force acts on the fluid only; the boundary particles carry no acceleration.
    add("/solver/boundary_type",
        "wall-force probes need 'dynamic' boundary particles (repulsive ones carry no force)");
  }
  if (!(positionJitter >= 0.0 && positionJitter <= 0.25)) {
    add("positionJitter", "must be in [0, 0.25] spacings, got " + fmt(positionJitter));
  }
  positive("/time/end", endTime);
  if (threads < 0) add("/threads", "must be >= 0 (0: all cores), got " + std::to_string(threads));

  if (fluid.empty()) add("/fluid", "needs at least one fluid block");
  double fluidTop = -INFINITY;
  double particles = 0.0;
  for (std::size_t i = 0; i < fluid.size(); ++i) {
    const std::string path = "/fluid/" + std::to_string(i);
    const Box& b = fluid[i].box;
    if (!finite(b.min, dim) || !finite(b.max, dim)) {
      add(path, "must be finite");
      continue;
    }
    if (!finite(fluid[i].velocity, dim)) add(path + "/velocity", "must be finite");
    const double tg = fluid[i].taylorGreenSpeed;
    if (!(tg >= 0.0) || !std::isfinite(tg)) {
      add(path + "/taylor_green_speed", "must be >= 0, got " + fmt(tg));
    } else if (tg > 0.0 && containerOk) {
      const double lx = container.max[0] - container.min[0];
      const double ly = container.max[1] - container.min[1];
      const double tol = 1e-9 * std::max(lx, ly);
      if (!periodic[0] || !periodic[1] || std::abs(lx - ly) > tol) {
        add(path + "/taylor_green_speed",
            "needs /container/periodic in x and y with equal periods (got " + fmt(lx) + " x " +
                fmt(ly) + " m)");
      } else if (std::abs(b.min[0] - container.min[0]) > tol ||
                 std::abs(b.max[0] - container.max[0]) > tol ||
                 std::abs(b.min[1] - container.min[1]) > tol ||
                 std::abs(b.max[1] - container.max[1]) > tol) {
        add(path + "/taylor_green_speed", "needs the block to fill the container in x and y");
      }
    }
    bool ordered = true;
    for (int d = 0; d < dim; ++d)
      ordered = ordered && b.max[d] > b.min[d];
    if (!ordered) {
      add(path + "/max", "must be greater than " + path + "/min in every axis, got min " +
                             fmtVec(b.min, dim) + ", max " + fmtVec(b.max, dim));
      continue;
    }
    fluidTop = std::max(fluidTop, b.max[1]);
    if (containerOk) {
      const double tol = spacingOk ? 1e-9 + 1e-6 * spacing : 1e-9;
      bool inside = true;
      for (int d = 0; d < dim; ++d) {
        inside = inside && b.min[d] >= container.min[d] - tol && b.max[d] <= container.max[d] + tol;
      }
      if (!inside) {
        add(path, "must lie inside the container " + fmtVec(container.min, dim) + " - " +
                      fmtVec(container.max, dim) + ", got " + fmtVec(b.min, dim) + " - " +
                      fmtVec(b.max, dim));
      }
    }
    if (spacingOk) {
      double count = 1.0;
      for (int d = 0; d < dim; ++d) {
        const double n = std::floor((b.max[d] - b.min[d]) / spacing + 1e-6);
        if (n < 1.0) {
          add(path + "/max", "block is thinner than one spacing (" + fmt(spacing) + " m)");
        }
        count *= std::max(1.0, n);
      }
      particles += count;  // the same for both lattices: each particle fills dp^dim
    }
    for (std::size_t j = 0; j < i; ++j) {
      const Box& o = fluid[j].box;
      bool overlap = true;
      for (int d = 0; d < dim; ++d)
        overlap = overlap && b.min[d] < o.max[d] && o.min[d] < b.max[d];
      if (overlap) add(path, "overlaps /fluid/" + std::to_string(j));
    }
  }
  if (containerOk) {
    std::vector<Box> blocks;
    for (const auto& f : fluid)
      blocks.push_back(f.box);
    validateObstacles(obstacles, container, blocks, spacing, dim, errors);
  }
  // A guard against a typo in the spacing turning into an out-of-memory crash.
  constexpr double kMaxParticles = 5.0e7;
  if (particles > kMaxParticles) {
    add("/solver/spacing",
        "would create " + fmt(particles) + " fluid particles (limit " + fmt(kMaxParticles) + ")");
  }
  if (soundSpeed == 0.0 && method == SolverMethod::Wcsph) {
    positive("/physics/sound_speed_factor", soundSpeedFactor);
    const double g = gravity.head(dim).norm();
    const double height = containerOk && std::isfinite(fluidTop) ? fluidTop - container.min[1] : 0;
    if (std::isfinite(g) && containerOk && !fluid.empty() && !(g * height > 0.0)) {
      add("/physics/sound_speed",
          "must be given (> 0) when gravity or the fluid height is zero: the default "
          "sound_speed_factor * sqrt(2 g H) would be 0");
    }
  }
  return errors;
}

}  // namespace sluice::sim
