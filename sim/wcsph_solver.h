#pragma once
/// @file
/// The weakly compressible SPH solver, templated on dimension and kernel (instantiated once in
/// Simulation::create(), so the pair loops carry no runtime branches on options). Formulation of
/// SPHysics / DualSPHysics (Crespo et al. 2015, Dominguez et al. 2022):
/// - continuity:  drho_a/dt = sum_b m_b v_ab . grad_a W_ab
/// - momentum:    dv_a/dt = -sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab + g
/// - Monaghan (1992) artificial viscosity: for v_ab . r_ab < 0,
///     Pi_ab = (-alpha c0 mu_ab + beta mu_ab^2) / rho_ab,  mu_ab = h v_ab.r_ab / (r_ab^2 + eta^2),
///     eta^2 = 0.01 h^2, rho_ab = (rho_a + rho_b)/2 (c_ab taken as c0)
/// - Tait or linear equation of state (eos.h)
/// - dynamic boundary particles (Crespo et al. 2007): fixed particles whose density follows the
///   continuity equation and whose pressure follows the EOS; their density is kept >= rho0 as
///   in DualSPHysics, so that walls never pull fluid in
/// - obstacles and moving bodies (sim/boundary.h) are boundary particles like the walls; a moving
///   body's particles follow its prescribed pose and carry its velocity into the continuity
///   and viscosity terms; the boundary range is then re-sorted into cells every step
/// - or repulsive boundary particles (Monaghan 1994): for r_ab < r0 = dp a central force
///     f_a = D ((r0/r)^12 - (r0/r)^4) r_ab / r^2
///   on the fluid particle only; walls then take no part in the continuity or momentum sums
/// - periodic axes (minimum image): the neighbour search compares against the image of each row
///   of cells (NeighborGrid), the pair loops wrap r_ab to the nearest image, and positions wrap
///   into the container after every step; a compile-time flag, so scenes without periodicity
///   pay nothing
/// - constant body force added to gravity
/// - symplectic position-Verlet time stepping (Leimkuhler 1996, as in DualSPHysics) with the
///   variable time step of Monaghan & Kos (1999):
///     dt = CFL min(min_a sqrt(h/|f_a|), h / (c0 + max_ab |h v_ab.r_ab/(r_ab^2+eta^2)|)).
///
/// Options, each a template flag of the fluid pair loop (dispatched once per evaluation):
/// - laminar viscosity (Lo & Shao 2002) and laminar + SPS turbulence (Dalrymple & Rogers 2006,
///   sps.h; the strain rate comes from a per-particle pre-pass over the neighbour lists);
/// - delta-SPH density diffusion, Molteni & Colagrossi (2009) or Fourtakas et al. (2019), whose
///   form subtracts the hydrostatic density difference so that a still tank is not diffused;
/// - kernel gradient correction (Bonet & Lok 1999, kernel_correction.h), in the symmetrised
///   pair form grad~_ab = (L_a + L_b)/2 grad_a W_ab, which keeps the pair force antisymmetric
///   (linear momentum exact);
/// - a Shepard or MLS density filter every N steps (density_filter.h), a stage of its own.
///
/// Pair arithmetic is float (positions are double in the state and converted once per force
/// evaluation; the domain is metres, so float keeps ~1e-7 m); time and positions integrate in
/// double.

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include "common/errors.h"
#include "sim/density_filter.h"
#include "sim/eos.h"
#include "sim/integrators.h"
#include "sim/kernel_correction.h"
#include "sim/neighbor_grid.h"
#include "sim/particles.h"
#include "sim/simd.h"
#include "sim/sps.h"
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include "sim/simulation.h"

namespace sluice::sim {

/// What the pair loop reads of a neighbour: one 32-byte record per particle, so that eight
/// records load and transpose as one 8x8 block. In 2D the spare floats carry the mass; in 3D the
/// record is full and the mass comes from the mass array.
template <int Dim>
struct PairRecord;
template <>
struct alignas(32) PairRecord<3> {
  float x[3];
  float v[3];
  float rho;
  float pTerm;  ///< p / rho^2
};
template <>
struct alignas(32) PairRecord<2> {
  float x[2];
  float v[2];
  float rho;
  float pTerm;  ///< p / rho^2
  float mass;
  float unused;
};

/// out = S x for a symmetric matrix packed as xx, yy[, zz], xy[, xz, yz] (kernel correction and
/// SPS stress in the pair loop); the third component of x and out is unused in 2D.
template <int Kinds>
inline void symTimes(const float* s, const float* x, float* out) {
  if constexpr (Kinds == 3) {
    out[0] = s[0] * x[0] + s[2] * x[1];
    out[1] = s[2] * x[0] + s[1] * x[1];
  } else {
    out[0] = s[0] * x[0] + s[3] * x[1] + s[4] * x[2];
    out[1] = s[3] * x[0] + s[1] * x[1] + s[5] * x[2];
    out[2] = s[4] * x[0] + s[5] * x[1] + s[2] * x[2];
  }
}

template <int Dim, class Kernel>
class WcsphSolver final : public Simulation {
 public:
  using VecD = Eigen::Matrix<double, Dim, 1>;
  using VecF = Eigen::Matrix<float, Dim, 1>;

  explicit WcsphSolver(const SimParams& params);

  void advanceTo(double t) override;
  void step() override {
    mArena.execute([&] { stepImpl(std::numeric_limits<double>::infinity()); });
  }
  ParticleFrame frame() const override;
  ParticleFrame lastGoodFrame() const override { return frame(); }
  const SimStats& stats() const override { return mStats; }
  double estimateTimeStep() const override { return mDtEstimate; }
  double soundSpeed() const override { return mEos.c0; }
  double smoothingLength() const override { return mH; }
  std::size_t memoryBytes() const override;
  void setFluidVelocity(std::size_t index, const Eigen::Vector3d& velocity) override;
  SolverState saveState() const override;
  void restoreState(const SolverState& state) override;
  BoundaryForce boundaryForce(const Box& region) const override;

 private:
  /// One 32-byte record per particle (see PairRecord).
  using PairData = PairRecord<Dim>;
  static_assert(sizeof(PairData) == 32);
  struct Rates {
    float maxMu = 0.0f;    ///< max |h v_ab.r_ab/(r^2+eta^2)|, m/s
    float maxAcc2 = 0.0f;  ///< max |dv/dt|^2, m^2/s^4
  };
  struct Failure {
    std::size_t index = std::numeric_limits<std::size_t>::max();
    const char* quantity = "";
    double value[3] = {0, 0, 0};
    int components = 1;
    const char* reason = "is not finite";
  };
  struct Check {
    Failure failure;
    double deviationSum = 0, deviationMax = 0;
  };

  using Clock = std::chrono::steady_clock;
  void addStage(const char* name, Clock::time_point since) {
    mStats.stageSeconds[name] += std::chrono::duration<double>(Clock::now() - since).count();
  }

  void createParticles();
  /// Perturbed start: random offsets of the fluid positions (SimParams::positionJitter).
  void jitterFluid();
  void stepImpl(double maxDt);
  void sortFluid();
  void findActiveCells();
  void packFluid(const std::vector<VecD>& x, const std::vector<VecF>& v,
                 const std::vector<float>& rho);
  void packBoundary(const std::vector<float>& rho);
  /// Viscous term of the pair loop.
  /// Artificial also runs Monaghan's (2005) laminar form (central, with its own coefficients);
  /// Laminar is Lo & Shao (2002), Morris is Morris et al. (1997), Sps is Lo & Shao plus SPS.
  enum class Visc { Artificial, Laminar, Morris, Sps };
  /// Density diffusion term of the pair loop.
  enum class Diff { Off, Molteni, Fourtakas };
  /// Symmetric Dim x Dim matrix, packed: xx, yy[, zz], xy[, xz, yz].
  static constexpr int kSym = Dim * (Dim + 1) / 2;
  struct Sym {
    float v[kSym];
  };
  /// The fluid pair loop, dispatched once per call on the viscosity model, the density
  /// diffusion form and the kernel correction, so that an unused term costs nothing per pair.
  Rates interactFluid() {
    if (mParams.kernelCorrection || mParams.viscosity == ViscosityType::LaminarSps) {
      mParams.viscosity == ViscosityType::LaminarSps ? correctionPass<true>()
                                                     : correctionPass<false>();
    }
    Rates rates;
    switch (mParams.viscosity) {
      case ViscosityType::Laminar:
        // Monaghan's (2005) form is the artificial viscosity's pair term with alpha c0 =
        // 2 (d + 2) nu / h on every pair (interactFluidWith): no loop of its own.
        rates = mParams.laminarForm == LaminarForm::Morris ? dispatchDiffusion<Visc::Morris>()
                : mParams.laminarForm == LaminarForm::Monaghan
                    ? dispatchDiffusion<Visc::Artificial>()
                    : dispatchDiffusion<Visc::Laminar>();
        break;
      case ViscosityType::LaminarSps:
        rates = dispatchDiffusion<Visc::Sps>();
        break;
      default:
        rates = dispatchDiffusion<Visc::Artificial>();
    }
    if (mRepulsive) repelFromBoundary(rates);
    return rates;
  }
  /// Repulsive boundary: adds the Monaghan (1994) wall force to every fluid acceleration near a
  /// boundary particle and raises rates.maxAcc2 to the new accelerations.
  void repelFromBoundary(Rates& rates);
  /// Moving bodies: boundary particles to their pose at time t, re-sorted into cells, records
  /// and SoA positions repacked (at the start of a step).
  void moveBoundary(double t);
  /// Moving bodies: the pair records of moving boundary particles to their pose at time t,
  /// keeping the cell order and neighbour lists (the stage evaluations within a step).
  void poseBoundaryRecords(double t);
  /// Coefficients of the pair term Pi_ab = (-alphaC0 mu' + beta mu'^2) 2 / (rho_a + rho_b),
  /// mu' = min(mu_ab, muCap): Monaghan's artificial viscosity (muCap 0: approaching pairs only),
  /// or Monaghan's (2005) laminar form, alphaC0 = 2 (d + 2) nu0 / h on every pair (muCap +inf),
  /// which is -4 (d + 2) nu0 m_b (v_ab . r_ab) F / ((rho_a + rho_b)(r^2 + eta^2)) r_ab; else 0.
  struct Viscous {
    float alphaC0 = 0, beta = 0, muCap = 0;
  };
  Viscous viscousCoefficients() const {
    Viscous v;
    if (mParams.viscosity == ViscosityType::Artificial) {
      v.alphaC0 = static_cast<float>(mParams.alpha * mEos.c0);
      v.beta = static_cast<float>(mParams.beta);
    } else if (mParams.viscosity == ViscosityType::Laminar &&
               mParams.laminarForm == LaminarForm::Monaghan) {
      v.alphaC0 = static_cast<float>(2.0 * (Dim + 2) * mParams.laminarViscosity / mH);
      v.muCap = std::numeric_limits<float>::infinity();
    }
    return v;
  }
  template <Visc V>
  Rates dispatchDiffusion() {
    if (!(mParams.densityDiffusion > 0.0)) return dispatchCorrection<V, Diff::Off>();
    return mParams.densityDiffusionForm == DensityDiffusion::Fourtakas
               ? dispatchCorrection<V, Diff::Fourtakas>()
               : dispatchCorrection<V, Diff::Molteni>();
  }
  template <Visc V, Diff D>
  Rates dispatchCorrection() {
    if (mGrid.anyPeriodic()) {
      return mParams.kernelCorrection ? interactFluidWith<V, D, true, true>()
                                      : interactFluidWith<V, D, false, true>();
    }
    return mParams.kernelCorrection ? interactFluidWith<V, D, true, false>()
                                    : interactFluidWith<V, D, false, false>();
  }
  template <Visc V, Diff D, bool Kgc, bool Periodic>
  Rates interactFluidWith();
  /// Per fluid particle, from the packed records: the kernel correction matrix L_a (when on)
  /// and, for SPS, tau_a / rho_a^2 from the (corrected) velocity gradient.
  template <bool Sps>
  void correctionPass();
  /// Particle shifting (stage "shifting", only when on): the shift direction and size per fluid
  /// particle at t^n, mShift = -A h U grad C_a (times dt at the commit), on the lists of t^n.
  void shiftingPass();
  /// Shepard or MLS filter of the fluid densities (stage "density"), on the lists of t^n.
  void filterDensity();
  /// The filtered density of every fluid particle from the densities `rho` (global index).
  void filteredDensities(const std::vector<float>& rho, std::vector<float>& out);
  /// The boundary pair loop (densities), dispatched once per call on periodicity and on
  /// SimParams::boundaryForces (with it, the loop also sums the boundary particles'
  /// accelerations).
  void interactBoundary() {
    if (mGrid.anyPeriodic())
      interactBoundaryPeriodic<true>();
    else
      interactBoundaryPeriodic<false>();
  }
  template <bool Periodic>
  void interactBoundaryPeriodic() {
    if (!mParams.boundaryForces) return interactBoundaryWith<false, false, Periodic>();
    if ((mParams.viscosity == ViscosityType::Laminar &&
         mParams.laminarForm != LaminarForm::Monaghan) ||
        mParams.viscosity == ViscosityType::LaminarSps)
      return interactBoundaryWith<true, true, Periodic>();
    return interactBoundaryWith<true, false, Periodic>();
  }
  template <bool Forces, bool Laminar, bool Periodic>
  void interactBoundaryWith();
  void buildNeighbourLists() {
    if (mGrid.anyPeriodic())
      buildNeighbourListsWith<true>();
    else
      buildNeighbourListsWith<false>();
  }
  template <bool Periodic>
  void buildNeighbourListsWith();
  /// Wraps the fluid positions on the periodic axes into [container min, max).
  void wrapPositions();
  /// Sort, neighbour lists and rates (accelerations, density rates) at the current state; sets
  /// the time step estimate.
  Rates evaluateAtCurrentState();
  /// Packs the stage state given per fluid particle (a State) and per active boundary particle
  /// (a density, kept >= rho0), and evaluates the rates there on the lists of t^n.
  template <class FluidStage, class BoundaryStage>
  void evaluateStage(FluidStage fluidStage, BoundaryStage boundaryStage, Clock::time_point t0);
  /// Computes the new state per particle, checks every value, and commits only if all pass.
  template <class FluidNew, class BoundaryNew>
  Check correctAndCommit(FluidNew fluidNew, BoundaryNew boundaryNew);
  double timeStepFrom(const Rates& r) const;
  [[noreturn]] void fail(const Failure& f, bool boundary) const;

  SimParams mParams;
  Kernel mKernel;
  Eos mEos;
  double mDp = 0, mH = 0, mMass = 0;
  float mEta2 = 0;
  NeighborGrid mGrid;
  float mPeriod[Dim] = {};     ///< m, period per axis; 0 on non-periodic axes
  float mInvPeriod[Dim] = {};  ///< 1/m; 0 on non-periodic axes
  tbb::task_arena mArena;

  ParticleSet<Dim> mSet;
  std::size_t mInitialFluid = 0;
  std::vector<std::uint32_t> mBoundaryStart;           ///< per cell, global index; static
  std::vector<std::uint32_t> mFluidStart;              ///< per cell, global index; per step
  std::vector<std::uint32_t> mActiveCells;             ///< cells with fluid, or boundary near fluid
  std::vector<std::uint8_t> mNearFluid;                ///< per cell: active (fluid, or near it)
  std::vector<std::uint32_t> mBlockActive;             ///< active cells per block of cells
  std::vector<std::vector<std::uint32_t>> mCellLists;  ///< per cell: neighbour lists, back to back
  std::vector<std::uint32_t> mListBegin, mListEnd;     ///< per particle, into its cell's list
  struct ListScratch {
    std::vector<std::uint32_t> hits, blockMask, blockStart;
  };
  tbb::enumerable_thread_specific<ListScratch> mListScratch;

  // Step scratch (recomputed every step after the reordering).
  std::vector<std::uint32_t> mKeys, mOrder;
  std::vector<PairData> mPair;
  std::vector<float> mSoA[Dim];    ///< positions at t^n per axis, for the neighbour search
  std::vector<VecF> mAcc;          ///< per fluid particle
  std::vector<float> mDrho;        ///< per particle
  std::vector<float> mRhoHalf;     ///< per particle
  std::vector<VecD> mNewPosition;  ///< per fluid particle
  std::vector<VecF> mNewVelocity;  ///< per fluid particle
  std::vector<float> mNewDensity;  ///< per fluid particle
  std::vector<VecF> mAccN;         ///< Beeman: a^n per fluid particle
  std::vector<float> mDrhoN;       ///< Beeman: drho^n per particle
  std::vector<Sym> mCorr;          ///< kernel correction L per particle (identity: boundary)
  std::vector<Sym> mTau;           ///< SPS tau / rho^2 per particle (zero: boundary)
  float mMaxEddyViscosity = 0;     ///< SPS: max nu_t of the last correction pass, m^2/s
  std::vector<VecF> mShift;        ///< per fluid particle: shift per unit time step, m/s
  std::vector<VecF> mBoundaryAcc;  ///< per boundary particle, only with boundaryForces
  bool mHistoryValid = false;      ///< Beeman: the previous-rate arrays hold t^{n-1}

  // Obstacles and moving bodies, indexed by boundary creation id (mSet.id of a boundary particle).
  std::vector<int> mBoundaryBody;   ///< obstacle index, -1 for the container walls
  std::vector<VecD> mBoundaryRest;  ///< position at the rest pose
  bool mMoving = false;             ///< some obstacle has a prescribed motion
  std::vector<std::uint32_t> mBoundaryKeys, mBoundaryOrder;
  std::vector<RigidPose> mPoses;  ///< per obstacle, scratch of moveBoundary()
  bool mRepulsive = false;
  float mRepulseD = 0, mRepulseR0 = 0;  ///< m^2/s^2 and m

  SimStats mStats;
  double mDtEstimate = 0;
  double mStepDt = 0;        ///< s, the step being taken (particle shifting at the commit)
  double mDeviationSum = 0;  ///< sum over steps of the mean deviation
};

// ------------------------------------------------------------------------------------------------

template <int Dim, class Kernel>
WcsphSolver<Dim, Kernel>::WcsphSolver(const SimParams& params)
    : mParams(params),
      mKernel(params.smoothingRatio * params.spacing),
      mArena(params.threads > 0 ? params.threads : tbb::task_arena::automatic) {
  mDp = params.spacing;
  mH = params.smoothingRatio * params.spacing;
  mMass = params.restDensity * std::pow(mDp, Dim);
  mEta2 = static_cast<float>(0.01 * mH * mH);
  double c0 = params.soundSpeed;
  if (!(c0 > 0.0)) {
    // c0 = factor * sqrt(2 g H): the largest speed of a free fall from the top of the fluid, so
    // that the Mach number stays about 1/factor and density varies about 1/factor^2 (Monaghan
    // 1994). H is measured from the container floor to the highest fluid block top.
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& b : params.fluid)
      top = std::max(top, b.box.max[1]);
    const double height = top - params.container.min[1];
    c0 = params.soundSpeedFactor * std::sqrt(2.0 * params.gravity.head(Dim).norm() * height);
  }
  mEos = Eos(params.restDensity, c0, params.taitGamma, params.eos);
  mRepulsive = params.boundaryType == BoundaryType::Repulsive;
  if (mRepulsive) {
    // Monaghan (1994): D of the order of the largest squared speed, 5 g H for a dam break; with
    // no gravity the acoustic scale c0^2 / 100 (the squared speed at Mach 0.1) instead.
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& b : params.fluid)
      top = std::max(top, b.box.max[1]);
    const double height = std::max(0.0, top - params.container.min[1]);
    double strength = params.repulsiveStrength;
    if (!(strength > 0.0))
      strength = std::max(5.0 * params.gravity.head(Dim).norm() * height, 0.01 * c0 * c0);
    mRepulseD = static_cast<float>(strength);
    mRepulseR0 = static_cast<float>(mDp);
  }
  for (const auto& o : params.obstacles)
    mMoving = mMoving || o.motion.type != MotionType::None;

  // Domain: the container expanded by the boundary layers and one support radius; upward it
  // reaches four container heights above the top, since run-up jets rise far above the walls
  // and come back (the 2D dam break at 5 mm throws a thin jet to 3.6 times the column height).
  // Empty cells up there cost a few bytes each.
  // A periodic axis spans exactly the container: one period, no walls.
  const double support = mKernel.supportRadius();
  const double pad = params.boundaryLayers * mDp + support;
  Eigen::Vector3d lower = params.container.min, upper = params.container.max;
  for (int d = 0; d < Dim; ++d) {
    if (params.periodic[d]) continue;
    lower[d] -= pad;
    upper[d] += pad;
  }
  if (!params.periodic[1]) {
    upper[1] =
        params.container.max[1] + 4.0 * (params.container.max[1] - params.container.min[1]) + pad;
  }
  mGrid = NeighborGrid(Dim, lower, upper, support, params.periodic);
  for (int d = 0; d < Dim; ++d) {
    if (!params.periodic[d]) continue;
    mPeriod[d] = static_cast<float>(mGrid.period(d));
    mInvPeriod[d] = static_cast<float>(1.0 / mGrid.period(d));
  }

  mArena.execute([&] {
    createParticles();
    if (params.positionJitter > 0.0) jitterFluid();
    if (params.integrator == Integrator::Verlet) {
      mSet.previousVelocity = mSet.velocity;
      mSet.previousDensity = mSet.density;
    } else if (params.integrator == Integrator::Beeman) {
      mSet.previousAcceleration.assign(mSet.size(), VecF::Zero());
      mSet.previousDensityRate.assign(mSet.size(), 0.0f);
    }
    evaluateAtCurrentState();
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::jitterFluid() {
  // Offsets up to a quarter spacing keep every particle inside its lattice cell, so none starts
  // in a wall; the density keeps its hydrostatic lattice value.
  std::mt19937_64 rng(mParams.jitterSeed);
  std::uniform_real_distribution<double> offset(-mParams.positionJitter * mDp,
                                                mParams.positionJitter * mDp);
  for (std::size_t i = mSet.boundaryCount; i < mSet.size(); ++i) {
    for (int d = 0; d < Dim; ++d)
      mSet.position[i][d] += offset(rng);
  }
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::createParticles() {
  const SimParams& p = mParams;
  const Box& c = p.container;
  const int layers = p.boundaryLayers;
  const double gy = std::max(0.0, -p.gravity[1]);

  // Hydrostatic initial density under the highest fluid top at this horizontal position, so that
  // the column does not start with a pressure wave.
  auto hydrostatic = [&](const VecD& x) {
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& b : p.fluid) {
      bool over = true;
      for (int d = 0; d < Dim; ++d) {
        if (d == 1) continue;
        const double xd = std::clamp(x[d], c.min[d], c.max[d]);
        over = over && xd >= b.box.min[d] && xd <= b.box.max[d];
      }
      if (over) top = std::max(top, b.box.max[1]);
    }
    const double depth = std::isfinite(top) ? std::max(0.0, top - x[1]) : 0.0;
    return static_cast<float>(mEos.density(p.restDensity * gy * depth));
  };

  // Boundary: every lattice point of the container expanded by `layers` spacings (sides and
  // floor, open top) that lies outside the interior. Along each axis the interior points sit at
  // min + (i + 1/2) dp and the layers at min - (k + 1/2) dp and max + (k + 1/2) dp, so the wall
  // particles are one spacing from the first fluid layer and the corners are filled.
  std::array<std::vector<double>, Dim> axis;
  for (int d = 0; d < Dim; ++d) {
    const int inside = std::max(1, static_cast<int>(std::lround((c.max[d] - c.min[d]) / mDp)));
    const double step = (c.max[d] - c.min[d]) / inside;  // = dp when the box is a multiple of it
    // A periodic axis has no walls: the interior lattice alone, which tiles the period.
    for (int k = layers - 1; k >= 0 && !p.periodic[d]; --k)
      axis[d].push_back(c.min[d] - (k + 0.5) * mDp);
    for (int i = 0; i < inside; ++i)
      axis[d].push_back(c.min[d] + (i + 0.5) * step);
    if ((d != 1 || p.lid) && !p.periodic[d]) {
      for (int k = 0; k < layers; ++k)
        axis[d].push_back(c.max[d] + (k + 0.5) * mDp);
    }
  }
  std::vector<VecD> boundary;
  auto outside = [&](const VecD& x) {
    for (int d = 0; d < Dim; ++d) {
      if (!p.periodic[d] && (x[d] < c.min[d] || x[d] > c.max[d])) return true;
    }
    return false;
  };
  if constexpr (Dim == 2) {
    for (double y : axis[1]) {
      for (double x : axis[0]) {
        const VecD q(x, y);
        if (outside(q)) boundary.push_back(q);
      }
    }
  } else {
    for (double z : axis[2]) {
      for (double y : axis[1]) {
        for (double x : axis[0]) {
          const VecD q(x, y, z);
          if (outside(q)) boundary.push_back(q);
        }
      }
    }
  }
  // Obstacles (sim/boundary.h), after the walls.
  std::vector<int> body(boundary.size(), -1);
  {
    const ObstacleParticles op = obstacleParticles(p.obstacles, c, mDp, layers, Dim);
    for (std::size_t i = 0; i < op.positions.size(); ++i) {
      boundary.push_back(op.positions[i].template head<Dim>());
      body.push_back(op.body[i]);
    }
  }
  // Boundary particles of the walls and static obstacles never move: sort them by cell once
  // (moving bodies re-sort the range every step, moveBoundary()).
  {
    std::vector<std::uint32_t> keys(boundary.size()), order;
    for (std::size_t i = 0; i < boundary.size(); ++i)
      keys[i] = mGrid.cellOf(boundary[i].data());
    mGrid.countingSort(keys, order, mBoundaryStart);
    for (std::uint32_t i : order) {
      mBoundaryBody.push_back(body[i]);
      mBoundaryRest.push_back(boundary[i]);
      mSet.add(boundary[i], VecF::Zero(),
               std::max(static_cast<float>(p.restDensity), hydrostatic(boundary[i])),
               static_cast<float>(mMass), static_cast<std::uint32_t>(mSet.size()));
    }
    mSet.boundaryCount = mSet.size();
  }

  // Fluid: each block on its lattice, n whole cells per axis stretched to fill the extent, so
  // that the block's mass is rho0 times its volume (and a block that fills a periodic axis tiles
  // it). Simple cubic: one particle per cell at its centre; body-centred cubic: cells of side
  // 2^(1/d) dp (the same volume dp^d per particle) with particles at (i + 1/4) and (i + 3/4).
  std::uint32_t fluidId = 0;
  for (const auto& block : p.fluid) {
    const bool bcc = block.lattice == Lattice::BodyCentredCubic;
    const double side = bcc ? mDp * std::pow(2.0, 1.0 / Dim) : mDp;
    std::array<int, 3> n{1, 1, 1};
    VecD step;
    bool whole = true;
    for (int d = 0; d < Dim; ++d) {
      const double cells = (block.box.max[d] - block.box.min[d]) / side;
      n[d] = std::max(1, static_cast<int>(std::lround(cells)));
      // A whole number of cells keeps the side exact (bit for bit the lattice of before).
      whole = whole && std::abs(cells - n[d]) < 1e-6;
      step[d] = std::abs(cells - n[d]) < 1e-6 ? side : (block.box.max[d] - block.box.min[d]) / n[d];
    }
    const int perCell = bcc ? 2 : 1;
    double volume = 1.0;
    for (int d = 0; d < Dim; ++d)
      volume *= step[d] * n[d];
    const std::size_t count = static_cast<std::size_t>(n[0]) * n[1] * n[2] * perCell;
    const float mass = static_cast<float>(
        whole && !bcc ? mMass : p.restDensity * volume / static_cast<double>(count));
    const VecF v = block.velocity.head<Dim>().template cast<float>();
    // Taylor-Green vortex (Taylor & Green 1937) of period L in x and y, z-independent in 3D:
    //   u = -U cos(k x) sin(k y), v = U sin(k x) cos(k y),
    //   p = -rho0 U^2 / 4 (cos(2 k x) + cos(2 k y)),  k = 2 pi / L,
    // the density from the equation of state, so the start carries no pressure wave.
    const double tg = block.taylorGreenSpeed;
    const double k = 2.0 * std::numbers::pi / (c.max[0] - c.min[0]);
    for (int sub = 0; sub < perCell; ++sub) {
      const double offset = bcc ? 0.25 + 0.5 * sub : 0.5;
      for (int kz = 0; kz < n[2]; ++kz) {
        for (int j = 0; j < n[1]; ++j) {
          for (int i = 0; i < n[0]; ++i) {
            VecD x;
            const int idx[3] = {i, j, kz};
            for (int d = 0; d < Dim; ++d)
              x[d] = block.box.min[d] + (idx[d] + offset) * step[d];
            if (tg > 0.0) {
              const double kx = k * (x[0] - c.min[0]), ky = k * (x[1] - c.min[1]);
              VecF u = v;
              u[0] += static_cast<float>(-tg * std::cos(kx) * std::sin(ky));
              u[1] += static_cast<float>(tg * std::sin(kx) * std::cos(ky));
              const double pressure =
                  -0.25 * p.restDensity * tg * tg * (std::cos(2.0 * kx) + std::cos(2.0 * ky));
              mSet.add(x, u, static_cast<float>(mEos.density(pressure)), mass, fluidId++);
            } else {
              mSet.add(x, v, hydrostatic(x), mass, fluidId++);
            }
          }
        }
      }
    }
  }
  mInitialFluid = fluidId;
  mStats.fluidParticles = mInitialFluid;
  mStats.boundaryParticles = mSet.boundaryCount;

  // Boundary records of the pair loop: positions and zero velocity are fixed for good.
  mPair.resize(mSet.size());
  for (std::size_t i = 0; i < mSet.boundaryCount; ++i) {
    PairData& d = mPair[i];
    for (int k = 0; k < Dim; ++k) {
      d.x[k] = static_cast<float>(mSet.position[i][k]);
      d.v[k] = 0.0f;
    }
    if constexpr (Dim == 2) d.mass = mSet.mass[i];
  }
  for (auto& coords : mSoA)
    coords.resize(mSet.size() + 16);
  for (std::size_t i = 0; i < mSet.boundaryCount; ++i) {
    for (int k = 0; k < Dim; ++k)
      mSoA[k][i] = mPair[i].x[k];
  }
  mNearFluid.assign(mGrid.cellCount(), 0);
  mCellLists.resize(mGrid.cellCount());
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::sortFluid() {
  const std::size_t nb = mSet.boundaryCount;
  const std::size_t nf = mSet.fluidCount();
  mKeys.resize(nf);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      mKeys[i] = mGrid.cellOf(mSet.position[nb + i].data());
    }
  });
  mGrid.countingSort(mKeys, mOrder, mFluidStart, static_cast<std::uint32_t>(nb));
  // Fluid outside the domain got no cell: the permutation drops it, and it is counted.
  mStats.removedParticles += nf - mOrder.size();
  mSet.permuteFluid(mOrder);
  mStats.fluidParticles = mSet.fluidCount();

  const std::size_t n = mSet.size();
  mPair.resize(n);
  for (auto& axis : mSoA)
    axis.resize(n + 16);  // + 16: room for masked SIMD tails
  mAcc.resize(n - nb);
  mDrho.resize(n);
  mRhoHalf.resize(n);
  mListBegin.resize(n);
  mListEnd.resize(n);
  mNewPosition.resize(n - nb);
  mNewVelocity.resize(n - nb);
  mNewDensity.resize(n - nb);
  if (mParams.integrator == Integrator::Beeman) {
    mAccN.resize(n - nb);
    mDrhoN.resize(n);
  }
  if (mParams.kernelCorrection || mParams.viscosity == ViscosityType::LaminarSps) {
    if (mCorr.size() < nb) {
      // Boundary particles keep L = I and tau = 0 for good (they are never recomputed).
      Sym identity{}, zero{};
      for (int d = 0; d < Dim; ++d)
        identity.v[d] = 1.0f;
      mCorr.assign(nb, identity);
      mTau.assign(nb, zero);
    }
    mCorr.resize(n);
    mTau.resize(n);
  }
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::findActiveCells() {
  // Parallel over blocks of cells (the grid has more cells than particles in 2D): each cell
  // decides for itself (a row of three neighbour cells is one contiguous run, so "fluid
  // nearby" is 3^(Dim-1) comparisons), then the active cells are compacted block by block in
  // cell order, so the list does not depend on the thread count.
  // Boundary cells with no fluid within one cell cost nothing: their density cannot change.
  const std::size_t cells = mGrid.cellCount();
  constexpr std::size_t kBlock = 4096;
  const std::size_t blocks = (cells + kBlock - 1) / kBlock;
  mBlockActive.resize(blocks + 1);
  auto overBlocks = [&](auto&& body) {
    tbb::parallel_for(std::size_t(0), blocks, [&](std::size_t b) {
      body(b, b * kBlock, std::min(cells, (b + 1) * kBlock));
    });
  };
  overBlocks([&](std::size_t b, std::size_t begin, std::size_t end) {
    std::uint32_t count = 0;
    for (std::size_t c = begin; c < end; ++c) {
      std::uint8_t active = mFluidStart[c + 1] > mFluidStart[c];
      if (!active && mBoundaryStart[c + 1] > mBoundaryStart[c]) {
        mGrid.forEachNeighbourRow(static_cast<std::uint32_t>(c),
                                  [&](std::uint32_t first, std::uint32_t last) {
                                    active |= mFluidStart[last] > mFluidStart[first];
                                  });
      }
      mNearFluid[c] = active;
      count += active;
    }
    mBlockActive[b + 1] = count;
  });
  mBlockActive[0] = 0;
  for (std::size_t b = 0; b < blocks; ++b)
    mBlockActive[b + 1] += mBlockActive[b];
  mActiveCells.resize(mBlockActive[blocks]);
  overBlocks([&](std::size_t b, std::size_t begin, std::size_t end) {
    std::uint32_t out = mBlockActive[b];
    for (std::size_t c = begin; c < end; ++c) {
      if (mNearFluid[c]) mActiveCells[out++] = static_cast<std::uint32_t>(c);
    }
  });
}

template <int Dim, class Kernel>
template <bool Periodic>
void WcsphSolver<Dim, Kernel>::buildNeighbourListsWith() {
  const float support2 = static_cast<float>(mKernel.supportRadius() * mKernel.supportRadius());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 8), [&](const auto& r) {
    struct Range {
      std::uint32_t begin, end;
      float shift[Dim];  ///< the centre minus this is compared with the range (periodic images)
    };
    // Per-thread scratch kept between steps: a step allocates nothing here.
    ListScratch& scratch = mListScratch.local();
    std::vector<std::uint32_t>& hits = scratch.hits;
    std::vector<std::uint32_t>& blockMask = scratch.blockMask;
    std::vector<std::uint32_t>& blockStart = scratch.blockStart;
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const std::uint32_t cell = mActiveCells[k];
      // Candidate runs: the fluid rows first, then the boundary rows, straight from the sorted
      // SoA positions (no copy).
      // 9 rows, of up to two pieces where a periodic x axis wraps, for fluid and boundary.
      Range ranges[Periodic ? 36 : 18];
      int fluidRanges = 0, allRanges = 0;
      std::size_t total = 0;
      auto collectRanges = [&](const std::vector<std::uint32_t>& start) {
        mGrid.forEachNeighbourRowImage(
            cell, [&](std::uint32_t first, std::uint32_t end, const std::array<int, 3>& image) {
              if (start[end] > start[first]) {
                Range& range = ranges[allRanges++];
                range.begin = start[first];
                range.end = start[end];
                for (int d = 0; d < Dim; ++d)
                  range.shift[d] = static_cast<float>(image[d]) * mPeriod[d];
                total += start[end] - start[first];
              }
            });
      };
      collectRanges(mFluidStart);
      fluidRanges = allRanges;
      collectRanges(mBoundaryStart);
      hits.resize(total + 16);
      blockMask.resize(total / 16 + 20);
      blockStart.resize(total / 16 + 20);

      auto& list = mCellLists[cell];
      list.clear();
      auto collect = [&](std::uint32_t a, int rangeCount) {
        const PairData& pa = mPair[a];
        std::size_t found = 0;
#if defined(__AVX512F__)
        // Two passes: the distance masks of all 16-candidate blocks (independent, so they
        // pipeline), then the compress of the hits. A single pass serialises on the running
        // count of hits.
        __m512 centre[Dim];
        for (int d = 0; d < Dim; ++d)
          centre[d] = _mm512_set1_ps(pa.x[d]);
        const __m512 limit = _mm512_set1_ps(support2);
        const __m512i self = _mm512_set1_epi32(static_cast<int>(a));
        const __m512i lanes =
            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        std::size_t blocks = 0;
        for (int q = 0; q < rangeCount; ++q) {
          const Range range = ranges[q];
          if constexpr (Periodic) {
            for (int d = 0; d < Dim; ++d)
              centre[d] = _mm512_set1_ps(pa.x[d] - range.shift[d]);
          }
          for (std::uint32_t j = range.begin; j < range.end; j += 16) {
            const std::uint32_t left = range.end - j;
            const __mmask16 valid = left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1u);
            __m512 s = _mm512_setzero_ps();
            for (int d = 0; d < Dim; ++d) {
              const __m512 dx =
                  _mm512_sub_ps(centre[d], _mm512_maskz_loadu_ps(valid, mSoA[d].data() + j));
              s = _mm512_fmadd_ps(dx, dx, s);
            }
            const __m512i idx = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(j)), lanes);
            blockMask[blocks] = _mm512_mask_cmp_ps_mask(valid, s, limit, _CMP_LT_OQ) &
                                _mm512_cmpneq_epi32_mask(idx, self);
            blockStart[blocks++] = j;
          }
        }
        for (std::size_t b = 0; b < blocks; ++b) {
          const __mmask16 hit = static_cast<__mmask16>(blockMask[b]);
          const __m512i idx =
              _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(blockStart[b])), lanes);
          // Compress in a register and store all 16 lanes (hits has 16 spare entries): a
          // compress straight to memory is microcoded and slow on Intel cores.
          _mm512_storeu_si512(&hits[found], _mm512_maskz_compress_epi32(hit, idx));
          found += static_cast<std::size_t>(__builtin_popcount(hit));
        }
#else
        for (int q = 0; q < rangeCount; ++q) {
          float centre[Dim];
          for (int d = 0; d < Dim; ++d)
            centre[d] = Periodic ? pa.x[d] - ranges[q].shift[d] : pa.x[d];
          for (std::uint32_t j = ranges[q].begin; j < ranges[q].end; ++j) {
            float s = 0.0f;
            for (int d = 0; d < Dim; ++d) {
              const float dx = centre[d] - mSoA[d][j];
              s += dx * dx;
            }
            hits[found] = j;
            found += (s < support2) & (j != a);
          }
        }
#endif
        mListBegin[a] = static_cast<std::uint32_t>(list.size());
        list.insert(list.end(), hits.begin(), hits.begin() + static_cast<std::ptrdiff_t>(found));
        mListEnd[a] = static_cast<std::uint32_t>(list.size());
      };
      // Fluid particles see fluid and boundary; boundary particles need only fluid (the
      // boundary-boundary terms of the continuity equation vanish: both velocities are zero).
      // Repulsive walls act outside the pair loop (repelFromBoundary()): no boundary
      // neighbours at all, and empty lists for the boundary particles.
      const int fluidSees = mRepulsive ? fluidRanges : allRanges;
      const int boundarySees = mRepulsive ? 0 : fluidRanges;
      for (std::uint32_t a = mFluidStart[cell]; a < mFluidStart[cell + 1]; ++a) {
        collect(a, fluidSees);
      }
      for (std::uint32_t a = mBoundaryStart[cell]; a < mBoundaryStart[cell + 1]; ++a) {
        collect(a, boundarySees);
      }
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::packFluid(const std::vector<VecD>& x, const std::vector<VecF>& v,
                                         const std::vector<float>& rho) {
  const std::size_t nb = mSet.boundaryCount;
  const Eos eos = mEos;
  const float pb = static_cast<float>(mParams.backgroundPressure);
  // x, v are per fluid particle when their size is the fluid count, else global.
  const std::size_t offset = x.size() == mSet.size() ? nb : 0;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(nb, mSet.size(), 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      PairData& d = mPair[i];
      const std::size_t j = i - nb + offset;
      for (int k = 0; k < Dim; ++k) {
        d.x[k] = static_cast<float>(x[j][k]);
        d.v[k] = v[j][k];
        mSoA[k][i] = d.x[k];
      }
      d.rho = rho[i];
      d.pTerm = (eos.pressure(d.rho) + pb) / (d.rho * d.rho);
      if constexpr (Dim == 2) d.mass = mSet.mass[i];
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::packBoundary(const std::vector<float>& rho) {
  const Eos eos = mEos;
  const float pb = static_cast<float>(mParams.backgroundPressure);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 64),
                    [&](const auto& r) {
                      for (std::size_t k = r.begin(); k < r.end(); ++k) {
                        const std::uint32_t c = mActiveCells[k];
                        for (std::uint32_t i = mBoundaryStart[c]; i < mBoundaryStart[c + 1]; ++i) {
                          PairData& d = mPair[i];
                          d.rho = rho[i];
                          d.pTerm = (eos.pressure(d.rho) + pb) / (d.rho * d.rho);
                        }
                      }
                    });
}

template <int Dim, class Kernel>
template <typename WcsphSolver<Dim, Kernel>::Visc V, typename WcsphSolver<Dim, Kernel>::Diff D,
          bool Kgc, bool Periodic>
typename WcsphSolver<Dim, Kernel>::Rates WcsphSolver<Dim, Kernel>::interactFluidWith() {
  constexpr bool Laminar = V != Visc::Artificial;
  constexpr bool Morris = V == Visc::Morris;
  constexpr bool Sps = V == Visc::Sps;
  constexpr bool Diffusion = D != Diff::Off;
  constexpr bool Fourtakas = D == Diff::Fourtakas;
  // The tensor terms (SPS, corrected gradients) read two more per-neighbour arrays: they take
  // the plain loop below, which the compiler vectorises with gathers.
  constexpr bool Blocked = !Sps && !Kgc;
  const Kernel kernel = mKernel;
  // Fourtakas et al. (2019): the diffusion acts on rho_a - rho_b minus its hydrostatic part
  // rho^H_ab = rho0 ((1 + dp^H/B)^(1/gamma) - 1), dp^H = rho0 g . r_ab, expanded to second order
  // (|dp^H / B| < 1e-2 within a support, so the dropped cube is below float rounding):
  // rho^H_ab = q (1 + (1 - gamma) q / (2 rho0)), q = rho0 g . r_ab / c0^2 (linear EOS: q).
  float hydro[3] = {0.0f, 0.0f, 0.0f};
  for (int d = 0; d < Dim; ++d)
    hydro[d] = static_cast<float>(mParams.restDensity * mParams.gravity[d] / (mEos.c0 * mEos.c0));
  const float hydro2 = static_cast<float>(mParams.eos == EquationOfState::Linear
                                              ? 0.0
                                              : (1.0 - mEos.gamma) / (2.0 * mParams.restDensity));
  const Sym* corr = mCorr.data();
  const Sym* tau = mTau.data();
  // Delta-SPH density diffusion of Molteni & Colagrossi (2009), fluid-fluid pairs only:
  // drho_a/dt += delta h c0 sum_b 2 (rho_a - rho_b) (r_ab . grad_a W_ab) / (r_ab^2 + eta^2)
  // m_b/rho_b (r_ab . grad W = F r^2 < 0, so density flows from the denser particle).
  const float diff2 = static_cast<float>(2.0 * mParams.densityDiffusion * mH * mEos.c0);
  // Laminar viscosity of Lo & Shao (2002): 4 nu0 m_b (r_ab . grad W) / ((rho_a + rho_b)
  // (r_ab^2 + eta^2)) v_ab, with r_ab . grad W = F r_ab^2.
  // Morris et al. (1997): (mu_a + mu_b) m_b (r_ab . grad W) / (rho_a rho_b (r_ab^2 + eta^2)) v_ab
  // with mu = rho nu0, i.e. nu0 m_b F r^2 (rho_a + rho_b) / (rho_a rho_b (r^2 + eta^2)) v_ab.
  const float nu4 = static_cast<float>(4.0 * mParams.laminarViscosity);
  const float nu1 = static_cast<float>(mParams.laminarViscosity);
  const float h = static_cast<float>(mH);
  const float eta2 = mEta2;
  const Viscous vc = viscousCoefficients();
  const float alphaC0 = vc.alphaC0, beta = vc.beta, muCap = vc.muCap;
  VecF g;
  for (int d = 0; d < Dim; ++d)
    g[d] = static_cast<float>(mParams.gravity[d] + mParams.bodyForce[d]);
  float period[3] = {0.0f, 0.0f, 0.0f}, invPeriod[3] = {0.0f, 0.0f, 0.0f};
  for (int d = 0; d < Dim; ++d) {
    period[d] = mPeriod[d];
    invPeriod[d] = mInvPeriod[d];
  }
  const std::size_t nb = mSet.boundaryCount;
  const float* mass = mSet.mass.data();
  const PairData* pd = mPair.data();

  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 8), Rates{},
      [&](const auto& r, Rates rates) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t cell = mActiveCells[k];
          const std::uint32_t* list = mCellLists[cell].data();
          for (std::uint32_t a = mFluidStart[cell]; a < mFluidStart[cell + 1]; ++a) {
            const PairData pa = pd[a];
            const std::uint32_t* neighbours = list + mListBegin[a];
            const int count = static_cast<int>(mListEnd[a] - mListBegin[a]);
            float acc0 = 0.0f, acc1 = 0.0f, acc2 = 0.0f;
            float drho = 0.0f, maxMu = 0.0f;
            int first = 0;
#if defined(SLUICE_SIM_HAVE_AVX2)
            if constexpr (Blocked) {
              // Eight neighbours at a time: their 32-byte records are loaded whole and
              // transposed, which is much cheaper than eight gathers.
              const Float8 xa(pa.x[0]), ya(pa.x[1]), za(Dim == 3 ? pa.x[Dim - 1] : 0.0f);
              const Float8 ua(pa.v[0]), va(pa.v[1]), wa(Dim == 3 ? pa.v[Dim - 1] : 0.0f);
              const Float8 rhoA(pa.rho), pTermA(pa.pTerm);
              const Float8 hv(h), eta2v(eta2), alphaC0v(alphaC0), betav(beta), zero(0.0f),
                  two(2.0f), muCapv(muCap);
              Float8 sx(0.0f), sy(0.0f), sz(0.0f), sd(0.0f), smu(0.0f);
              // The last block is padded with the particle itself: a self pair has r_ab = 0 and
              // v_ab = 0, so every term it adds is exactly zero.
              std::uint32_t padded[8];
              for (; first < count; first += 8) {
                const std::uint32_t* idx = neighbours + first;
                if (first + 8 > count) {
                  for (int lane = 0; lane < 8; ++lane) {
                    padded[lane] = first + lane < count ? idx[lane] : a;
                  }
                  idx = padded;
                }
                __m256 rec[8];
                for (int lane = 0; lane < 8; ++lane) {
                  rec[lane] = _mm256_load_ps(reinterpret_cast<const float*>(pd + idx[lane]));
                }
                transpose8(rec);
                Float8 dx, dy, dz, vdotr, mb;
                const Float8 rhoB = rec[2 * Dim], pTermB = rec[2 * Dim + 1];
                dx = xa - rec[0];
                dy = ya - rec[1];
                if constexpr (Periodic) {
                  // The nearest image: r_ab - L round(r_ab / L) (0 on non-periodic axes).
                  auto image = [](Float8 rab, float l, float invL) {
                    const __m256 n = _mm256_round_ps(_mm256_mul_ps(rab.v, _mm256_set1_ps(invL)),
                                                     _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
                    return Float8(_mm256_fnmadd_ps(n, _mm256_set1_ps(l), rab.v));
                  };
                  dx = image(dx, period[0], invPeriod[0]);
                  dy = image(dy, period[1], invPeriod[1]);
                  if constexpr (Dim == 3) dz = image(za - rec[2], period[2], invPeriod[2]);
                }
                if constexpr (Dim == 3) {
                  if constexpr (!Periodic) dz = za - rec[2];
                  vdotr = (ua - rec[3]) * dx + (va - rec[4]) * dy + (wa - rec[5]) * dz;
                  mb = _mm256_i32gather_ps(
                      mass, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx)), 4);
                } else {
                  dz = zero;
                  vdotr = (ua - rec[2]) * dx + (va - rec[3]) * dy;
                  mb = rec[6];
                }
                const Float8 r2 = dx * dx + dy * dy + dz * dz;
                const Float8 f = kernel.gradientFactor(sqrt(r2));
                sd = sd + mb * vdotr * f;
                const Float8 mu = hv * vdotr / (r2 + eta2v);
                smu = max(smu, abs(mu));
                const Float8 muNeg = min(mu, muCapv);
                const Float8 pi = (-alphaC0v * muNeg + betav * muNeg * muNeg) * two / (rhoA + rhoB);
                const Float8 sc = mb * (pTermA + pTermB + pi) * f;
                sx = sx - sc * dx;
                sy = sy - sc * dy;
                sz = sz - sc * dz;
                if constexpr (Diffusion) {
                  const __m256i ids = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx));
                  const Mask8 fluidB{_mm256_castsi256_ps(
                      _mm256_cmpgt_epi32(ids, _mm256_set1_epi32(static_cast<int>(nb) - 1)))};
                  Float8 drhoAB = rhoA - rhoB;
                  if constexpr (Fourtakas) {
                    Float8 q = Float8(hydro[0]) * dx + Float8(hydro[1]) * dy;
                    if constexpr (Dim == 3) q = q + Float8(hydro[2]) * dz;
                    drhoAB = drhoAB - q * (Float8(1.0f) + Float8(hydro2) * q);
                  }
                  const Float8 term = Float8(diff2) * drhoAB * f * r2 / (r2 + eta2v) * mb / rhoB;
                  sd = sd + select(fluidB, term, zero);
                }
                if constexpr (Laminar) {
                  const Float8 lam =
                      Morris
                          ? Float8(nu1) * mb * f * r2 * (rhoA + rhoB) / (rhoA * rhoB * (r2 + eta2v))
                          : Float8(nu4) * mb * f * r2 / ((rhoA + rhoB) * (r2 + eta2v));
                  if constexpr (Dim == 3) {
                    sx = sx + lam * (ua - rec[3]);
                    sy = sy + lam * (va - rec[4]);
                    sz = sz + lam * (wa - rec[5]);
                  } else {
                    sx = sx + lam * (ua - rec[2]);
                    sy = sy + lam * (va - rec[3]);
                  }
                }
              }
              acc0 = sx.sum();
              acc1 = sy.sum();
              acc2 = sz.sum();
              drho = sd.sum();
              maxMu = smu.max();
            }
#endif
        // Branch-free so that it vectorises (gathers); the reductions are reassociated by
        // "omp simd" only, the rest of the file keeps strict IEEE semantics.
#pragma omp simd reduction(+ : acc0, acc1, acc2, drho) reduction(max : maxMu)
            for (int n = first; n < count; ++n) {
              const std::uint32_t b = neighbours[n];
              const PairData& pb = pd[b];
              float dx[3] = {0.0f, 0.0f, 0.0f}, dv[3] = {0.0f, 0.0f, 0.0f};
              float r2 = 0.0f, vdotr = 0.0f;
              for (int d = 0; d < Dim; ++d) {
                dx[d] = pa.x[d] - pb.x[d];
                if constexpr (Periodic) dx[d] -= period[d] * std::nearbyint(dx[d] * invPeriod[d]);
                dv[d] = pa.v[d] - pb.v[d];
                r2 += dx[d] * dx[d];
                vdotr += dv[d] * dx[d];
              }
              const float f = kernel.gradientFactor(std::sqrt(r2));  // grad W = f r_ab
              const float mb = mass[b];
              // The gradient the pressure, artificial viscosity and continuity terms use:
              // f r_ab, or with the correction (L_a + L_b)/2 f r_ab.
              float grad[3] = {f * dx[0], f * dx[1], f * dx[2]};
              if constexpr (Kgc) {
                float l[kSym];
                for (int e = 0; e < kSym; ++e)
                  l[e] = 0.5f * (corr[a].v[e] + corr[b].v[e]);
                symTimes<kSym>(l, dx, grad);
                for (int d = 0; d < Dim; ++d)
                  grad[d] *= f;
                float vg = 0.0f;
                for (int d = 0; d < Dim; ++d)
                  vg += dv[d] * grad[d];
                drho += mb * vg;
              } else {
                drho += mb * vdotr * f;
              }
              const float mu = h * vdotr / (r2 + eta2);
              maxMu = std::max(maxMu, std::abs(mu));
              // Artificial viscosity acts on approaching pairs only (muCap 0); Monaghan's
              // laminar form on every pair (muCap +inf).
              const float muNeg = std::min(mu, muCap);
              const float pi = (-alphaC0 * muNeg + beta * muNeg * muNeg) * 2.0f / (pa.rho + pb.rho);
              const float sp = mb * (pa.pTerm + pb.pTerm + pi);
              acc0 -= sp * grad[0];
              acc1 -= sp * grad[1];
              acc2 -= sp * grad[2];
              if constexpr (Diffusion) {
                float drhoAB = pa.rho - pb.rho;
                if constexpr (Fourtakas) {
                  float q = 0.0f;
                  for (int d = 0; d < Dim; ++d)
                    q += hydro[d] * dx[d];
                  drhoAB -= q * (1.0f + hydro2 * q);
                }
                const float term = diff2 * drhoAB * f * r2 / (r2 + eta2) * mb / pb.rho;
                drho += b >= nb ? term : 0.0f;
              }
              if constexpr (Laminar) {
                const float lam =
                    Morris ? nu1 * mb * f * r2 * (pa.rho + pb.rho) / (pa.rho * pb.rho * (r2 + eta2))
                           : nu4 * mb * f * r2 / ((pa.rho + pb.rho) * (r2 + eta2));
                acc0 += lam * dv[0];
                acc1 += lam * dv[1];
                acc2 += lam * dv[2];
              }
              if constexpr (Sps) {
                // m_b (tau_a/rho_a^2 + tau_b/rho_b^2) . grad_a W_ab (uncorrected gradient).
                float t[kSym], gw[3] = {f * dx[0], f * dx[1], f * dx[2]}, out[3] = {0, 0, 0};
                for (int e = 0; e < kSym; ++e)
                  t[e] = mb * (tau[a].v[e] + tau[b].v[e]);
                symTimes<kSym>(t, gw, out);
                acc0 += out[0];
                acc1 += out[1];
                acc2 += out[2];
              }
            }
            const float acc[3] = {acc0, acc1, acc2};
            VecF& out = mAcc[a - nb];
            float a2 = 0.0f;
            for (int d = 0; d < Dim; ++d) {
              out[d] = acc[d] + g[d];
              a2 += out[d] * out[d];
            }
            mDrho[a] = drho;
            rates.maxMu = std::max(rates.maxMu, maxMu);
            rates.maxAcc2 = std::max(rates.maxAcc2, a2);
          }
        }
        return rates;
      },
      [](Rates x, const Rates& y) {
        x.maxMu = std::max(x.maxMu, y.maxMu);
        x.maxAcc2 = std::max(x.maxAcc2, y.maxAcc2);
        return x;
      });
}

template <int Dim, class Kernel>
template <bool Forces, bool Laminar, bool Periodic>
void WcsphSolver<Dim, Kernel>::interactBoundaryWith() {
  const Kernel kernel = mKernel;
  const float* mass = mSet.mass.data();
  const PairData* pd = mPair.data();
  // The force terms are those of the fluid loop with a and b swapped (the same pair sums, so
  // the walls receive exactly the opposite of what they exert on the fluid): for boundary a,
  // dv_a/dt = -sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab (+ the laminar term).
  const float h = static_cast<float>(mH);
  const float eta2 = mEta2;
  const Viscous vc = viscousCoefficients();
  const float alphaC0 = vc.alphaC0, beta = vc.beta, muCap = vc.muCap;
  const float nu4 = static_cast<float>(4.0 * mParams.laminarViscosity);
  const float nu1 = static_cast<float>(mParams.laminarViscosity);
  // Wall-force probes only (Forces): a predictable branch on the form, not a template.
  const bool morris = mParams.laminarForm == LaminarForm::Morris;
  if constexpr (Forces) {
    // Boundary particles far from the fluid are skipped below: their force is zero.
    mBoundaryAcc.assign(mSet.boundaryCount, VecF::Zero());
  }
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 16), [&](const auto& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t cell = mActiveCells[k];
          const std::uint32_t* list = mCellLists[cell].data();
          for (std::uint32_t a = mBoundaryStart[cell]; a < mBoundaryStart[cell + 1]; ++a) {
            const PairData pa = pd[a];
            float drho = 0.0f;
            VecF acc = VecF::Zero();
            for (std::uint32_t n = mListBegin[a]; n < mListEnd[a]; ++n) {
              const std::uint32_t b = list[n];
              const PairData& pb = pd[b];
              float r2 = 0.0f, vdotr = 0.0f;
              float dx[Dim];
              for (int d = 0; d < Dim; ++d) {
                dx[d] = pa.x[d] - pb.x[d];
                if constexpr (Periodic) dx[d] -= mPeriod[d] * std::nearbyint(dx[d] * mInvPeriod[d]);
                r2 += dx[d] * dx[d];
                vdotr += (pa.v[d] - pb.v[d]) * dx[d];  // v_a: zero, or a moving body's
              }
              const float f = kernel.gradientFactor(std::sqrt(r2));
              drho += mass[b] * vdotr * f;
              if constexpr (Forces) {
                const float mu = h * vdotr / (r2 + eta2);
                const float muNeg = std::min(mu, muCap);
                const float pi =
                    (-alphaC0 * muNeg + beta * muNeg * muNeg) * 2.0f / (pa.rho + pb.rho);
                const float sc = mass[b] * (pa.pTerm + pb.pTerm + pi) * f;
                for (int d = 0; d < Dim; ++d)
                  acc[d] -= sc * dx[d];
                if constexpr (Laminar) {
                  const float lam =
                      morris ? nu1 * mass[b] * f * r2 * (pa.rho + pb.rho) /
                                   (pa.rho * pb.rho * (r2 + eta2))
                             : nu4 * mass[b] * f * r2 / ((pa.rho + pb.rho) * (r2 + eta2));
                  for (int d = 0; d < Dim; ++d)
                    acc[d] += lam * (pa.v[d] - pb.v[d]);  // v_a: zero, or a moving body's
                }
              }
            }
            mDrho[a] = drho;
            if constexpr (Forces) mBoundaryAcc[a] = acc;
          }
        }
      });
}

template <int Dim, class Kernel>
double WcsphSolver<Dim, Kernel>::timeStepFrom(const Rates& r) const {
  const double acc = std::sqrt(static_cast<double>(r.maxAcc2));
  const double dtForce = acc > 0.0 ? std::sqrt(mH / acc) : std::numeric_limits<double>::infinity();
  const double dtCv = mH / (mEos.c0 + static_cast<double>(r.maxMu));
  // Laminar viscosity: the explicit diffusion limit 0.125 h^2 / nu (Morris et al. 1997), a
  // stability bound in itself (not scaled by the CFL number; 5 times it grows a layer-by-layer
  // oscillation at no-slip walls within a few hundred steps); with SPS the eddy viscosity adds
  // to nu (its largest value of the last evaluation).
  const bool laminar =
      mParams.viscosity == ViscosityType::Laminar || mParams.viscosity == ViscosityType::LaminarSps;
  const double nu = mParams.laminarViscosity + (mParams.viscosity == ViscosityType::LaminarSps
                                                    ? static_cast<double>(mMaxEddyViscosity)
                                                    : 0.0);
  const double dtVisc = laminar ? 0.125 * mH * mH / nu : std::numeric_limits<double>::infinity();
  return std::min(mParams.cfl * std::min(dtForce, dtCv), dtVisc);
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::repelFromBoundary(Rates& rates) {
  const std::size_t nb = mSet.boundaryCount;
  const float d0 = mRepulseD, r0 = mRepulseR0, r02 = r0 * r0;
  const PairData* pd = mPair.data();
  const float maxAcc2 = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 16), rates.maxAcc2,
      [&](const auto& r, float best) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t cell = mActiveCells[k];
          if (mFluidStart[cell + 1] == mFluidStart[cell]) continue;
          for (std::uint32_t a = mFluidStart[cell]; a < mFluidStart[cell + 1]; ++a) {
            const PairData& pa = pd[a];
            VecF f = VecF::Zero();
            bool touched = false;
            mGrid.forEachNeighbourRow(cell, [&](std::uint32_t first, std::uint32_t end) {
              for (std::uint32_t b = mBoundaryStart[first]; b < mBoundaryStart[end]; ++b) {
                const PairData& pb = pd[b];
                VecF dx;
                for (int d = 0; d < Dim; ++d)
                  dx[d] = pa.x[d] - pb.x[d];
                const float r2 = dx.squaredNorm();
                if (!(r2 < r02) || !(r2 > 0.0f)) continue;
                // Monaghan (1994), p1 = 12, p2 = 4: repulsive for r < r0 only.
                const float q2 = r02 / r2, q4 = q2 * q2;
                f += (d0 * (q4 * q4 * q4 - q4) / r2) * dx;
                touched = true;
              }
            });
            if (!touched) continue;
            VecF& acc = mAcc[a - nb];
            acc += f;
            best = std::max(best, acc.squaredNorm());
          }
        }
        return best;
      },
      [](float x, float y) { return std::max(x, y); });
  rates.maxAcc2 = maxAcc2;
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::moveBoundary(double t) {
  const std::size_t nb = mSet.boundaryCount;
  mPoses.resize(mParams.obstacles.size());
  for (std::size_t k = 0; k < mParams.obstacles.size(); ++k)
    mPoses[k] = poseAt(mParams.obstacles[k].motion, t);
  mBoundaryKeys.resize(nb);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const std::uint32_t id = mSet.id[i];
      const int body = mBoundaryBody[id];
      if (body >= 0 && mParams.obstacles[body].motion.type != MotionType::None) {
        Eigen::Vector3d x0 = Eigen::Vector3d::Zero();
        x0.head<Dim>() = mBoundaryRest[id];
        const RigidPose& pose = mPoses[body];
        const Eigen::Vector3d x = pose.apply(x0);
        mSet.position[i] = x.head<Dim>();
        mSet.velocity[i] = pose.velocityAt(x).head<Dim>().template cast<float>();
      }
      mBoundaryKeys[i] = mGrid.cellOf(mSet.position[i].data());
    }
  });
  mGrid.countingSort(mBoundaryKeys, mBoundaryOrder, mBoundaryStart);
  if (mBoundaryOrder.size() != nb) {
    Failure f;
    f.quantity = "moving boundary position";
    f.reason = "left the neighbour grid";
    f.value[0] = static_cast<double>(nb - mBoundaryOrder.size());
    fail(f, true);
  }
  mSet.permuteBoundary(mBoundaryOrder);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      PairData& d = mPair[i];
      for (int k = 0; k < Dim; ++k) {
        d.x[k] = static_cast<float>(mSet.position[i][k]);
        d.v[k] = mSet.velocity[i][k];
        mSoA[k][i] = d.x[k];
      }
      if constexpr (Dim == 2) d.mass = mSet.mass[i];
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::poseBoundaryRecords(double t) {
  const std::size_t nb = mSet.boundaryCount;
  for (std::size_t k = 0; k < mParams.obstacles.size(); ++k)
    mPoses[k] = poseAt(mParams.obstacles[k].motion, t);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const std::uint32_t id = mSet.id[i];
      const int body = mBoundaryBody[id];
      if (body < 0 || mParams.obstacles[body].motion.type == MotionType::None) continue;
      Eigen::Vector3d x0 = Eigen::Vector3d::Zero();
      x0.head<Dim>() = mBoundaryRest[id];
      const RigidPose& pose = mPoses[body];
      const Eigen::Vector3d x = pose.apply(x0);
      PairData& d = mPair[i];
      const Eigen::Vector3d v = pose.velocityAt(x);
      for (int k = 0; k < Dim; ++k) {
        d.x[k] = static_cast<float>(x[k]);
        d.v[k] = static_cast<float>(v[k]);
      }
    }
  });
}

template <int Dim, class Kernel>
typename WcsphSolver<Dim, Kernel>::Rates WcsphSolver<Dim, Kernel>::evaluateAtCurrentState() {
  auto t0 = Clock::now();
  if (mMoving) moveBoundary(mStats.time);
  sortFluid();
  findActiveCells();
  packFluid(mSet.position, mSet.velocity, mSet.density);
  packBoundary(mSet.density);
  buildNeighbourLists();
  addStage("neighbours", t0);
  t0 = Clock::now();
  // The continuity equation's rate is part of the force pair loop (one pass over the pairs);
  // this stage is the density filter, due every N steps (never at the start: the initial
  // densities are hydrostatic already).
  if (mParams.densityFilter != DensityFilter::None && mStats.steps > 0 &&
      mStats.steps % static_cast<std::uint64_t>(mParams.densityFilterEvery) == 0) {
    filterDensity();
  }
  addStage("density", t0);
  if (mParams.shifting != ParticleShifting::None) {
    t0 = Clock::now();
    shiftingPass();
    addStage("shifting", t0);
  }
  t0 = Clock::now();
  const Rates rates = interactFluid();
  addStage("forces", t0);
  t0 = Clock::now();
  interactBoundary();
  addStage("boundaries", t0);
  mDtEstimate = timeStepFrom(rates);
  return rates;
}

template <int Dim, class Kernel>
template <bool Sps>
void WcsphSolver<Dim, Kernel>::correctionPass() {
  const bool periodic = mGrid.anyPeriodic();
  double period[Dim], invPeriod[Dim];
  for (int d = 0; d < Dim; ++d) {
    period[d] = mPeriod[d];
    invPeriod[d] = mInvPeriod[d];
  }
  using Vd = Eigen::Matrix<double, Dim, 1>;
  using Md = Eigen::Matrix<double, Dim, Dim>;
  const Kernel kernel = mKernel;
  const float* mass = mSet.mass.data();
  const PairData* pd = mPair.data();
  const bool correct = mParams.kernelCorrection;
  const double smag = mParams.spsSmagorinsky, blin = mParams.spsBlin;
  auto pack = [](const Md& m, Sym& out) {
    for (int d = 0; d < Dim; ++d)
      out.v[d] = static_cast<float>(m(d, d));
    out.v[Dim] = static_cast<float>(m(0, 1));
    if constexpr (Dim == 3) {
      out.v[4] = static_cast<float>(m(0, 2));
      out.v[5] = static_cast<float>(m(1, 2));
    }
  };
  mMaxEddyViscosity = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 8), 0.0f,
      [&](const auto& r, float maxNu) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t cell = mActiveCells[k];
          const std::uint32_t* list = mCellLists[cell].data();
          for (std::uint32_t a = mFluidStart[cell]; a < mFluidStart[cell + 1]; ++a) {
            const PairData& pa = pd[a];
            // One walk over the neighbours gathers x_ab, grad W and V_b; both sums below reuse it.
            auto forEach = [&](auto&& visit) {
              for (std::uint32_t n = mListBegin[a]; n < mListEnd[a]; ++n) {
                const std::uint32_t b = list[n];
                const PairData& pb = pd[b];
                Vd x, dv;
                for (int d = 0; d < Dim; ++d) {
                  x[d] = static_cast<double>(pa.x[d]) - pb.x[d];
                  // The nearest image (an optional pass: a predictable branch, not a template).
                  if (periodic) x[d] -= period[d] * std::nearbyint(x[d] * invPeriod[d]);
                  dv[d] = static_cast<double>(pb.v[d]) - pa.v[d];
                }
                const double f = kernel.gradientFactor(x.norm());
                visit(x, Vd(f * x), static_cast<double>(mass[b]) / pb.rho, dv);
              }
            };
            Md l = Md::Identity();
            if (correct) {
              l = kernelCorrectionMatrix<Dim>([&](auto&& visit) {
                forEach([&](const Vd& x, const Vd& g, double vol, const Vd&) { visit(x, g, vol); });
              });
              pack(l, mCorr[a]);
            }
            if constexpr (Sps) {
              // grad v_a = sum_b V_b (v_b - v_a) (grad_a W_ab)^T, corrected by L_a when on.
              Md gradV = Md::Zero();
              forEach([&](const Vd&, const Vd& g, double vol, const Vd& dv) {
                gradV += vol * dv * g.transpose();
              });
              if (correct) gradV = gradV * l;
              const Md t = spsStressOverDensity<Dim, double>(gradV, smag, blin, mDp);
              pack(t / static_cast<double>(pa.rho), mTau[a]);  // t is tau / rho
              const Md strain = 0.5 * (gradV + gradV.transpose());
              const double nuT =
                  smag * smag * mDp * mDp * std::sqrt(2.0 * strain.cwiseProduct(strain).sum());
              maxNu = std::max(maxNu, static_cast<float>(nuT));
            }
          }
        }
        return maxNu;
      },
      [](float x, float y) { return std::max(x, y); });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::shiftingPass() {
  // Skillen et al. (2013), eq. (18)-(20): dr_a = -D grad C_a, D = A h U dt, with the
  // concentration gradient in the form of Sun et al. (2017), eq. (9), which adds Monaghan's (2000)
  // tensile term: grad C_a = sum_b V_b (1 + R (W_ab / W(dp))^n) grad_a W_ab, R = 0.2, n = 4
  // (it keeps pairs from clumping below dp). U = |u_a| (Skillen) or the largest fluid speed
  // (Sun: CFL Ma (2h)^2 = 4 h U_max dt). Fluid and dynamic boundary neighbours both count, so
  // particles are not drawn into a wall. Double sums; once per step, not per evaluation.
  const std::size_t nb = mSet.boundaryCount;
  const bool periodic = mGrid.anyPeriodic();
  double period[Dim], invPeriod[Dim];
  for (int d = 0; d < Dim; ++d) {
    period[d] = mPeriod[d];
    invPeriod[d] = mInvPeriod[d];
  }
  const bool sun = mParams.shifting == ParticleShifting::Sun;
  const double a = mParams.shiftingCoefficient > 0.0 ? mParams.shiftingCoefficient
                   : sun                             ? 4.0
                                                     : 2.0;
  const double surface = mParams.shiftingFreeSurface;
  double maxSpeed = 0.0;
  if (sun) {
    maxSpeed = std::sqrt(tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(nb, mSet.size(), 4096), 0.0,
        [&](const auto& r, double m) {
          for (std::size_t i = r.begin(); i < r.end(); ++i)
            m = std::max(m, static_cast<double>(mSet.velocity[i].squaredNorm()));
          return m;
        },
        [](double x, double y) { return std::max(x, y); }));
  }
  const double scale = -a * mH;
  const Kernel kernel = mKernel;
  const double invWdp = 1.0 / kernel.value(mDp);
  constexpr double kR = 0.2;
  const float* mass = mSet.mass.data();
  const PairData* pd = mPair.data();
  mShift.resize(mSet.fluidCount());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 8), [&](const auto& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const std::uint32_t cell = mActiveCells[k];
      const std::uint32_t* list = mCellLists[cell].data();
      for (std::uint32_t i = mFluidStart[cell]; i < mFluidStart[cell + 1]; ++i) {
        const PairData& pa = pd[i];
        Eigen::Matrix<double, Dim, 1> grad = Eigen::Matrix<double, Dim, 1>::Zero();
        double divR = 0.0;
        for (std::uint32_t n = mListBegin[i]; n < mListEnd[i]; ++n) {
          const std::uint32_t b = list[n];
          const PairData& pb = pd[b];
          Eigen::Matrix<double, Dim, 1> x;
          for (int d = 0; d < Dim; ++d) {
            x[d] = static_cast<double>(pa.x[d]) - pb.x[d];
            if (periodic) x[d] -= period[d] * std::nearbyint(x[d] * invPeriod[d]);
          }
          const double rr = x.norm();
          const double f = kernel.gradientFactor(rr);
          const double vol = static_cast<double>(mass[b]) / pb.rho;
          const double w = kernel.value(rr) * invWdp;
          grad += vol * (1.0 + kR * (w * w) * (w * w)) * f * x;
          divR -= vol * f * rr * rr;
        }
        const double u = sun ? maxSpeed : static_cast<double>(mSet.velocity[i].norm());
        const bool free = surface > 0.0 && divR < surface;
        mShift[i - nb] = free ? VecF::Zero() : VecF((scale * u * grad).template cast<float>());
      }
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::filteredDensities(const std::vector<float>& rho,
                                                 std::vector<float>& out) {
  using Vd = Eigen::Matrix<double, Dim, 1>;
  const bool periodic = mGrid.anyPeriodic();
  double period[Dim], invPeriod[Dim];
  for (int d = 0; d < Dim; ++d) {
    period[d] = mPeriod[d];
    invPeriod[d] = mInvPeriod[d];
  }
  const Kernel kernel = mKernel;
  const float* mass = mSet.mass.data();
  const PairData* pd = mPair.data();
  const std::size_t nb = mSet.boundaryCount;
  const double w0 = kernel.value(0.0);
  const bool mls = mParams.densityFilter == DensityFilter::Mls;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 8), [&](const auto& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const std::uint32_t cell = mActiveCells[k];
      const std::uint32_t* list = mCellLists[cell].data();
      for (std::uint32_t a = mFluidStart[cell]; a < mFluidStart[cell + 1]; ++a) {
        const PairData& pa = pd[a];
        // Fluid and boundary neighbours both carry mass and density: a wall's particles fill
        // the support, so a particle at the wall is not filtered towards a lower density.
        auto forEach = [&](auto&& visit) {
          for (std::uint32_t n = mListBegin[a]; n < mListEnd[a]; ++n) {
            const std::uint32_t b = list[n];
            Vd x;
            for (int d = 0; d < Dim; ++d) {
              x[d] = static_cast<double>(pa.x[d]) - pd[b].x[d];
              if (periodic) x[d] -= period[d] * std::nearbyint(x[d] * invPeriod[d]);
            }
            visit(x, kernel.value(x.norm()), static_cast<double>(mass[b]),
                  static_cast<double>(rho[b]));
          }
        };
        const double value = mls ? mlsDensity<Dim>(w0, mass[a], rho[a], forEach)
                                 : shepardDensity<Dim>(w0, mass[a], rho[a], forEach);
        out[a - nb] = static_cast<float>(value);
      }
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::filterDensity() {
  const std::size_t nb = mSet.boundaryCount;
  const auto fluidBegin = static_cast<std::ptrdiff_t>(nb);
  // mNewDensity is free until the step's commit.
  filteredDensities(mSet.density, mNewDensity);
  if (mParams.integrator == Integrator::Verlet) {
    // Verlet steps from rho^{n-1}: it is filtered too, or the next step would undo the filter.
    std::vector<float>& previous = mSet.previousDensity;
    std::vector<float> filtered(mSet.fluidCount());
    filteredDensities(previous, filtered);
    std::copy(filtered.begin(), filtered.end(), previous.begin() + fluidBegin);
  }
  std::copy(mNewDensity.begin(), mNewDensity.end(), mSet.density.begin() + fluidBegin);
  const Eos eos = mEos;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(nb, mSet.size(), 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      PairData& d = mPair[i];
      d.rho = mSet.density[i];
      d.pTerm = eos.pressure(d.rho) / (d.rho * d.rho);
    }
  });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::fail(const Failure& f, bool boundary) const {
  std::ostringstream s;
  s.precision(9);
  s << "step " << (mStats.steps + 1) << ", t = " << mStats.time << " s: ";
  if (f.index == std::numeric_limits<std::size_t>::max()) {
    s << f.quantity << " " << f.reason << " (" << f.value[0] << ")";
    throw NumericalError(s.str());
  }
  s << (boundary ? "boundary" : "fluid") << " particle " << mSet.id[f.index] << " (creation index) "
    << f.quantity << " " << f.reason << ": ";
  if (f.components > 1) s << "(";
  for (int d = 0; d < f.components; ++d)
    s << (d ? ", " : "") << f.value[d];
  if (f.components > 1) s << ")";
  throw NumericalError(s.str());
}

template <int Dim, class Kernel>
template <class FluidStage, class BoundaryStage>
void WcsphSolver<Dim, Kernel>::evaluateStage(FluidStage fluidStage, BoundaryStage boundaryStage,
                                             Clock::time_point t0) {
  const std::size_t nb = mSet.boundaryCount;
  const float rho0 = static_cast<float>(mParams.restDensity);
  const Eos eos = mEos;
  const float pb = static_cast<float>(mParams.backgroundPressure);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(nb, mSet.size(), 2048), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      PairData& d = mPair[i];
      const auto s = fluidStage(i);
      for (int k = 0; k < Dim; ++k) {
        d.x[k] = static_cast<float>(s.x[k]);
        d.v[k] = s.v[k];
      }
      d.rho = s.rho;
      d.pTerm = (eos.pressure(d.rho) + pb) / (d.rho * d.rho);
      if constexpr (Dim == 2) d.mass = mSet.mass[i];
      mRhoHalf[i] = d.rho;
    }
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 64),
                    [&](const auto& r) {
                      for (std::size_t k = r.begin(); k < r.end(); ++k) {
                        const std::uint32_t c = mActiveCells[k];
                        for (std::uint32_t i = mBoundaryStart[c]; i < mBoundaryStart[c + 1]; ++i) {
                          PairData& d = mPair[i];
                          d.rho = std::max(rho0, static_cast<float>(boundaryStage(i)));
                          d.pTerm = (eos.pressure(d.rho) + pb) / (d.rho * d.rho);
                          mRhoHalf[i] = d.rho;
                        }
                      }
                    });
  addStage("integrate", t0);
  t0 = Clock::now();
  interactFluid();
  addStage("forces", t0);
  t0 = Clock::now();
  interactBoundary();
  addStage("boundaries", t0);
}

template <int Dim, class Kernel>
template <class FluidNew, class BoundaryNew>
typename WcsphSolver<Dim, Kernel>::Check WcsphSolver<Dim, Kernel>::correctAndCommit(
    FluidNew fluidNew, BoundaryNew boundaryNew) {
  const std::size_t nb = mSet.boundaryCount;
  const float rho0 = static_cast<float>(mParams.restDensity);
  const double maxSpeed = 10.0 * mEos.c0;  // a WCSPH flow never reaches Mach 10: a blow-up
  const bool shifting = mParams.shifting != ParticleShifting::None;
  const double dt = mStepDt;
  auto join = [](Check x, const Check& y) {
    if (y.failure.index < x.failure.index) x.failure = y.failure;
    x.deviationSum += y.deviationSum;
    x.deviationMax = std::max(x.deviationMax, y.deviationMax);
    return x;
  };
  const Check fluidCheck = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(nb, mSet.size(), 2048), Check{},
      [&](const auto& r, Check check) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const std::size_t f = i - nb;
          const auto s = fluidNew(i);
          VecD xNew = s.x;
          // The shift moves the particle only: velocity and density keep their values
          // (no Taylor correction of the carried fields, as in DualSPHysics).
          if (shifting) xNew += dt * mShift[f].template cast<double>();
          const VecF vNew = s.v;
          const float rhoNew = s.rho;
          mNewPosition[f] = xNew;
          mNewVelocity[f] = vNew;
          mNewDensity[f] = rhoNew;
          const double deviation = std::abs(static_cast<double>(rhoNew) / rho0 - 1.0);
          check.deviationSum += deviation;
          check.deviationMax = std::max(check.deviationMax, deviation);
          if (i >= check.failure.index) continue;
          Failure bad;
          bad.index = i;
          if (!xNew.allFinite()) {
            bad.quantity = "position";
            bad.components = Dim;
            for (int d = 0; d < Dim; ++d)
              bad.value[d] = xNew[d];
          } else if (!vNew.allFinite() || !(vNew.norm() <= maxSpeed)) {
            bad.quantity = "velocity";
            bad.components = Dim;
            if (vNew.allFinite()) bad.reason = "exceeds 10 times the speed of sound (blow-up)";
            for (int d = 0; d < Dim; ++d)
              bad.value[d] = vNew[d];
          } else if (!std::isfinite(rhoNew) || !(rhoNew > 0.1f * rho0 && rhoNew < 10.0f * rho0)) {
            bad.quantity = "density";
            if (std::isfinite(rhoNew)) bad.reason = "left [rho0/10, 10 rho0] (blow-up)";
            bad.value[0] = rhoNew;
          } else {
            continue;
          }
          check.failure = bad;
        }
        return check;
      },
      join);
  if (fluidCheck.failure.quantity[0] != '\0') fail(fluidCheck.failure, false);

  // Boundary densities: computed in place of the stage values, committed below.
  const Failure boundaryFailure = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 64), Failure{},
      [&](const auto& r, Failure failure) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t c = mActiveCells[k];
          for (std::uint32_t i = mBoundaryStart[c]; i < mBoundaryStart[c + 1]; ++i) {
            const float rhoNew = std::max(rho0, static_cast<float>(boundaryNew(i)));
            mRhoHalf[i] = rhoNew;
            if (!std::isfinite(rhoNew) && i < failure.index) {
              failure.index = i;
              failure.quantity = "density";
              failure.value[0] = rhoNew;
            }
          }
        }
        return failure;
      },
      [](Failure x, const Failure& y) { return y.index < x.index ? y : x; });
  if (boundaryFailure.quantity[0] != '\0') fail(boundaryFailure, true);

  // Commit, in parallel (a serial copy of the state was a tenth of the step on one thread);
  // the multi-step integrators keep the state (Verlet) or rates (Beeman) of t^n.
  const bool verlet = mParams.integrator == Integrator::Verlet;
  const bool beeman = mParams.integrator == Integrator::Beeman;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(nb, mSet.size(), 4096), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const std::size_t f = i - nb;
      if (verlet) {
        mSet.previousVelocity[i] = mSet.velocity[i];
        mSet.previousDensity[i] = mSet.density[i];
      } else if (beeman) {
        mSet.previousAcceleration[i] = mAccN[f];
        mSet.previousDensityRate[i] = mDrhoN[i];
      }
      mSet.position[i] = mNewPosition[f];
      mSet.velocity[i] = mNewVelocity[f];
      mSet.density[i] = mNewDensity[f];
    }
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mActiveCells.size(), 64),
                    [&](const auto& r) {
                      for (std::size_t k = r.begin(); k < r.end(); ++k) {
                        const std::uint32_t c = mActiveCells[k];
                        for (std::uint32_t i = mBoundaryStart[c]; i < mBoundaryStart[c + 1]; ++i) {
                          if (verlet) mSet.previousDensity[i] = mSet.density[i];
                          if (beeman) mSet.previousDensityRate[i] = mDrhoN[i];
                          mSet.density[i] = mRhoHalf[i];
                        }
                      }
                    });
  if (mGrid.anyPeriodic()) wrapPositions();
  return fluidCheck;
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::wrapPositions() {
  const Box& c = mParams.container;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(mSet.boundaryCount, mSet.size(), 4096),
                    [&](const auto& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i) {
                        VecD& x = mSet.position[i];
                        for (int d = 0; d < Dim; ++d) {
                          if (!mParams.periodic[d]) continue;
                          const double length = c.max[d] - c.min[d];
                          // A step moves a particle far less than a period: one shift is enough;
                          // floor covers the rest (and lands x = max on min).
                          x[d] -= length * std::floor((x[d] - c.min[d]) / length);
                          if (x[d] >= c.max[d]) x[d] = c.min[d];
                        }
                      }
                    });
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::stepImpl(double maxDt) {
  const std::size_t nb = mSet.boundaryCount;

  // Forces at t^n, and the time step from them.
  const Rates rates = evaluateAtCurrentState();
  auto t0 = Clock::now();

  double dt = timeStepFrom(rates);
  mDtEstimate = dt;
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    Failure f;
    f.quantity = "time step";
    f.reason = "is not a positive finite number";
    f.value[0] = dt;
    fail(f, false);
  }
  mStats.minTimeStep = mStats.steps == 0 ? dt : std::min(mStats.minTimeStep, dt);
  // Land exactly on the target; halve the last two steps instead of leaving a sliver.
  if (dt >= maxDt) {
    dt = maxDt;
  } else if (2.0 * dt > maxDt) {
    dt = 0.5 * maxDt;
  }
  mStepDt = dt;
  t0 = Clock::now();
  namespace in = integration;
  using State = in::State<VecD, VecF, float>;
  Check check;
  switch (mParams.integrator) {
    case Integrator::Symplectic:
    case Integrator::PredictorCorrector: {
      // Predictor: half step from the rates at t^n; rates at the prediction on the lists of t^n
      // (particles move far less than the support radius in one step, as in DualSPHysics).
      if (mMoving) poseBoundaryRecords(mStats.time + 0.5 * dt);
      evaluateStage(
          [&](std::size_t i) {
            return in::predictHalf(mSet.position[i], mSet.velocity[i], mSet.density[i],
                                   mAcc[i - nb], mDrho[i], dt);
          },
          [&](std::size_t i) { return mSet.density[i] + static_cast<float>(0.5 * dt) * mDrho[i]; },
          t0);
      t0 = Clock::now();
      if (mParams.integrator == Integrator::Symplectic) {
        check = correctAndCommit(
            [&](std::size_t i) {
              return in::symplecticCorrect(mSet.position[i], mSet.velocity[i], mSet.density[i],
                                           mAcc[i - nb], mDrho[i], mRhoHalf[i], dt);
            },
            [&](std::size_t i) {
              return in::symplecticDensity(mSet.density[i], mDrho[i], mRhoHalf[i], dt);
            });
      } else {
        check = correctAndCommit(
            [&](std::size_t i) {
              return in::predictorCorrectorCorrect(mSet.position[i], mSet.velocity[i],
                                                   mSet.density[i], mAcc[i - nb], mDrho[i], dt);
            },
            [&](std::size_t i) {
              return in::predictorCorrectorDensity(mSet.density[i], mDrho[i], dt);
            });
      }
      break;
    }
    case Integrator::Verlet: {
      // One evaluation per step; every N-th step (and the first) an Euler step.
      const bool euler =
          mStats.steps % static_cast<decltype(mStats.steps)>(mParams.verletEulerEvery) == 0;
      const double dtPrev = euler ? dt : mStats.lastTimeStep;
      check = correctAndCommit(
          [&](std::size_t i) {
            return in::verletStep(mSet.position[i], mSet.velocity[i], mSet.previousVelocity[i],
                                  mSet.density[i], mSet.previousDensity[i], mAcc[i - nb], mDrho[i],
                                  dt, dtPrev, euler);
          },
          [&](std::size_t i) {
            return in::verletDensity(mSet.density[i], mSet.previousDensity[i], mDrho[i], dt, dtPrev,
                                     euler);
          });
      break;
    }
    case Integrator::Beeman: {
      // Rates of t^n are kept (the second evaluation overwrites mAcc, mDrho); the first step
      // has no t^{n-1} and takes the rates of t^n for it.
      std::copy(mAcc.begin(), mAcc.end(), mAccN.begin());
      std::copy(mDrho.begin(), mDrho.end(), mDrhoN.begin());
      if (!mHistoryValid) {
        std::copy(mAcc.begin(), mAcc.end(),
                  mSet.previousAcceleration.begin() + static_cast<std::ptrdiff_t>(nb));
        std::copy(mDrho.begin(), mDrho.end(), mSet.previousDensityRate.begin());
      }
      if (mMoving) poseBoundaryRecords(mStats.time + dt);
      evaluateStage(
          [&](std::size_t i) {
            return in::beemanPredict(mSet.position[i], mSet.velocity[i], mSet.density[i],
                                     mAccN[i - nb], mSet.previousAcceleration[i], mDrhoN[i],
                                     mSet.previousDensityRate[i], dt);
          },
          [&](std::size_t i) {
            return in::beemanPredictDensity(mSet.density[i], mDrhoN[i], mSet.previousDensityRate[i],
                                            dt);
          },
          t0);
      t0 = Clock::now();
      check = correctAndCommit(
          [&](std::size_t i) {
            // The predictor's x^{n+1} is final; recomputing it is cheaper than storing it.
            const State p = in::beemanPredict(mSet.position[i], mSet.velocity[i], mSet.density[i],
                                              mAccN[i - nb], mSet.previousAcceleration[i],
                                              mDrhoN[i], mSet.previousDensityRate[i], dt);
            return in::beemanCorrect(p.x, mSet.velocity[i], mSet.density[i], mAcc[i - nb],
                                     mAccN[i - nb], mSet.previousAcceleration[i], mDrho[i],
                                     mDrhoN[i], mSet.previousDensityRate[i], dt);
          },
          [&](std::size_t i) {
            return in::beemanCorrectDensity(mSet.density[i], mDrho[i], mDrhoN[i],
                                            mSet.previousDensityRate[i], dt);
          });
      break;
    }
  }
  mHistoryValid = true;
  const Check& fluidCheck = check;
  addStage("integrate", t0);

  const std::size_t nf = mSet.fluidCount();
  mStats.steps += 1;
  mStats.time += dt;
  mStats.lastTimeStep = dt;
  mStats.maxDensityDeviation = std::max(mStats.maxDensityDeviation, fluidCheck.deviationMax);
  mDeviationSum += nf > 0 ? fluidCheck.deviationSum / static_cast<double>(nf) : 0.0;
  mStats.meanDensityDeviation = mDeviationSum / static_cast<double>(mStats.steps);
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::advanceTo(double t) {
  mArena.execute([&] {
    const double start = mStats.time;
    while (mStats.time < t) {
      const double remaining = t - mStats.time;
      // A remainder at round-off level is not worth a step.
      if (remaining <= 1e-12 * std::max(1.0, std::abs(t))) break;
      stepImpl(remaining);
      if (mStats.lastTimeStep == remaining) break;
    }
    if (t > start) mStats.time = t;
  });
}

template <int Dim, class Kernel>
ParticleFrame WcsphSolver<Dim, Kernel>::frame() const {
  ParticleFrame f;
  f.dimension = Dim;
  f.time = mStats.time;
  f.spacing = mDp;
  f.smoothingLength = mH;
  f.restDensity = mParams.restDensity;
  f.particleMass = mMass;
  f.container = mParams.container;
  const std::size_t nb = mSet.boundaryCount;
  const std::size_t nf = mSet.fluidCount();
  // Creation order, so that a frame does not depend on the cell sort.
  std::vector<std::uint32_t> byId(mInitialFluid, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = nb; i < mSet.size(); ++i)
    byId[mSet.id[i]] = static_cast<std::uint32_t>(i);
  f.positions.reserve(nf);
  f.velocities.reserve(nf);
  f.densities.reserve(nf);
  f.pressures.reserve(nf);
  for (std::uint32_t i : byId) {
    if (i == std::numeric_limits<std::uint32_t>::max()) continue;
    Eigen::Vector3f x = Eigen::Vector3f::Zero(), v = Eigen::Vector3f::Zero();
    x.head<Dim>() = mSet.position[i].template cast<float>();
    v.head<Dim>() = mSet.velocity[i];
    f.positions.push_back(x);
    f.velocities.push_back(v);
    f.densities.push_back(mSet.density[i]);
    f.pressures.push_back(mEos.pressure(mSet.density[i]));
  }
  return f;
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::setFluidVelocity(std::size_t index, const Eigen::Vector3d& v) {
  std::size_t seen = 0;
  std::vector<std::uint32_t> byId(mInitialFluid, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = mSet.boundaryCount; i < mSet.size(); ++i) {
    byId[mSet.id[i]] = static_cast<std::uint32_t>(i);
  }
  for (std::uint32_t i : byId) {
    if (i == std::numeric_limits<std::uint32_t>::max()) continue;
    if (seen++ == index) {
      mSet.velocity[i] = v.head<Dim>().template cast<float>();
      return;
    }
  }
  throw InputError("setFluidVelocity: fluid particle index " + std::to_string(index) +
                   " out of range (" + std::to_string(mSet.fluidCount()) + " fluid particles)");
}

template <int Dim, class Kernel>
SolverState WcsphSolver<Dim, Kernel>::saveState() const {
  static_assert(sizeof(VecD) == Dim * sizeof(double) && sizeof(VecF) == Dim * sizeof(float));
  SolverState s;
  s.putScalar<std::uint32_t>("dimension", Dim);
  s.putScalar<std::uint32_t>("integrator", static_cast<std::uint32_t>(mParams.integrator));
  s.putScalar<std::uint64_t>("boundary_count", mSet.boundaryCount);
  s.putScalar<std::uint64_t>("initial_fluid", mInitialFluid);
  // Eigen's fixed-size vectors are Dim packed scalars (asserted above): one flat array each.
  auto putVec = [&](const char* name, const auto& values) {
    using Scalar = typename std::decay_t<decltype(values)>::value_type::Scalar;
    s.put(name, reinterpret_cast<const Scalar*>(values.data()), values.size() * Dim);
  };
  putVec("position", mSet.position);
  putVec("velocity", mSet.velocity);
  s.put("density", mSet.density);
  s.put("mass", mSet.mass);
  s.put("id", mSet.id);
  putVec("previous_velocity", mSet.previousVelocity);
  s.put("previous_density", mSet.previousDensity);
  putVec("previous_acceleration", mSet.previousAcceleration);
  s.put("previous_density_rate", mSet.previousDensityRate);
  // Wall-force probes read the boundary accelerations of the last step: a probe sampled right
  // after a restore must see what the saving run saw.
  putVec("boundary_acceleration", mBoundaryAcc);
  s.putScalar<std::uint8_t>("history_valid", mHistoryValid ? 1 : 0);
  s.putScalar<std::uint64_t>("steps", mStats.steps);
  s.putScalar<std::uint64_t>("removed_particles", mStats.removedParticles);
  s.putScalar("time", mStats.time);
  s.putScalar("last_time_step", mStats.lastTimeStep);
  s.putScalar("min_time_step", mStats.minTimeStep);
  s.putScalar("max_density_deviation", mStats.maxDensityDeviation);
  s.putScalar("mean_density_deviation", mStats.meanDensityDeviation);
  s.putScalar("deviation_sum", mDeviationSum);
  s.putScalar("time_step_estimate", mDtEstimate);
  return s;
}

template <int Dim, class Kernel>
void WcsphSolver<Dim, Kernel>::restoreState(const SolverState& s) {
  auto mismatch = [](const std::string& what) {
    throw InputError("checkpoint does not fit this scene: " + what);
  };
  if (s.getScalar<std::uint32_t>("dimension") != Dim) mismatch("another dimension");
  if (s.getScalar<std::uint32_t>("integrator") != static_cast<std::uint32_t>(mParams.integrator))
    mismatch("another integrator");
  const std::size_t nb = mSet.boundaryCount;
  if (s.getScalar<std::uint64_t>("boundary_count") != nb) mismatch("another boundary count");
  if (s.getScalar<std::uint64_t>("initial_fluid") != mInitialFluid)
    mismatch("another initial fluid particle count");
  const StateArray* positions = s.find("position");
  if (!positions || positions->count % Dim != 0) mismatch("no whole position array");
  const std::size_t n = positions->count / Dim;
  if (n < nb || n - nb > mInitialFluid) mismatch("a particle count out of range");

  ParticleSet<Dim> set;
  set.boundaryCount = nb;
  auto getVec = [&](const char* name, auto& values, std::size_t count) {
    using Scalar = typename std::decay_t<decltype(values)>::value_type::Scalar;
    values.resize(count);
    s.get(name, reinterpret_cast<Scalar*>(values.data()), count * Dim);
  };
  auto getScalars = [&](const char* name, auto& values, std::size_t count) {
    values.resize(count);
    s.get(name, values.data(), count);
  };
  getVec("position", set.position, n);
  getVec("velocity", set.velocity, n);
  getScalars("density", set.density, n);
  getScalars("mass", set.mass, n);
  getScalars("id", set.id, n);
  const bool verlet = mParams.integrator == Integrator::Verlet;
  const bool beeman = mParams.integrator == Integrator::Beeman;
  getVec("previous_velocity", set.previousVelocity, verlet ? n : 0);
  getScalars("previous_density", set.previousDensity, verlet ? n : 0);
  getVec("previous_acceleration", set.previousAcceleration, beeman ? n : 0);
  getScalars("previous_density_rate", set.previousDensityRate, beeman ? n : 0);
  std::vector<VecF> boundaryAcc;
  getVec("boundary_acceleration", boundaryAcc, mBoundaryAcc.size());
  // The boundary is rebuilt from the scene: the saved one must be the same, bit for bit.
  for (std::size_t i = 0; i < nb; ++i) {
    if (set.position[i] != mSet.position[i] || set.id[i] != mSet.id[i])
      mismatch("another boundary (container, spacing or layers changed)");
  }
  // frame() indexes by fluid id: each must be a distinct creation index.
  std::vector<std::uint8_t> seen(mInitialFluid, 0);
  for (std::size_t i = nb; i < n; ++i) {
    if (set.id[i] >= mInitialFluid || seen[set.id[i]]++) mismatch("a bad fluid particle id");
  }
  mSet.position = std::move(set.position);
  mSet.velocity = std::move(set.velocity);
  mSet.density = std::move(set.density);
  mSet.mass = std::move(set.mass);
  mSet.id = std::move(set.id);
  mSet.previousVelocity = std::move(set.previousVelocity);
  mSet.previousDensity = std::move(set.previousDensity);
  mSet.previousAcceleration = std::move(set.previousAcceleration);
  mSet.previousDensityRate = std::move(set.previousDensityRate);
  mBoundaryAcc = std::move(boundaryAcc);
  mHistoryValid = s.getScalar<std::uint8_t>("history_valid") != 0;
  mStats.steps = s.getScalar<std::uint64_t>("steps");
  mStats.removedParticles = s.getScalar<std::uint64_t>("removed_particles");
  mStats.time = s.getScalar<double>("time");
  mStats.lastTimeStep = s.getScalar<double>("last_time_step");
  mStats.minTimeStep = s.getScalar<double>("min_time_step");
  mStats.maxDensityDeviation = s.getScalar<double>("max_density_deviation");
  mStats.meanDensityDeviation = s.getScalar<double>("mean_density_deviation");
  mDeviationSum = s.getScalar<double>("deviation_sum");
  mDtEstimate = s.getScalar<double>("time_step_estimate");
  mStats.fluidParticles = mSet.fluidCount();
  // The next step starts by sorting the fluid and sizing every scratch array from the state,
  // exactly as it does after a step of the saving run.
}

template <int Dim, class Kernel>
BoundaryForce WcsphSolver<Dim, Kernel>::boundaryForce(const Box& region) const {
  if (!mParams.boundaryForces)
    throw Error("boundaryForce: the simulation was created without SimParams::boundaryForces");
  BoundaryForce out;
  for (std::size_t i = 0; i < mSet.boundaryCount; ++i) {
    const VecD& x = mSet.position[i];
    bool inside = true;
    for (int d = 0; d < Dim; ++d)
      inside = inside && x[d] >= region.min[d] && x[d] <= region.max[d];
    if (!inside) continue;
    ++out.particles;
    for (int d = 0; d < Dim; ++d)
      out.force[d] += static_cast<double>(mSet.mass[i]) * static_cast<double>(mBoundaryAcc[i][d]);
  }
  return out;
}

template <int Dim, class Kernel>
std::size_t WcsphSolver<Dim, Kernel>::memoryBytes() const {
  std::size_t bytes = mSet.memoryBytes();
  auto add = [&](const auto& v) { bytes += v.capacity() * sizeof(v[0]); };
  add(mBoundaryStart);
  add(mFluidStart);
  add(mActiveCells);
  add(mNearFluid);
  add(mListBegin);
  add(mListEnd);
  add(mKeys);
  add(mOrder);
  add(mPair);
  for (const auto& axis : mSoA)
    add(axis);
  add(mAcc);
  add(mDrho);
  add(mRhoHalf);
  add(mNewPosition);
  add(mNewVelocity);
  add(mNewDensity);
  add(mAccN);
  add(mDrhoN);
  add(mCorr);
  add(mTau);
  add(mBoundaryAcc);
  bytes += mCellLists.capacity() * sizeof(mCellLists[0]);
  for (const auto& l : mCellLists)
    bytes += l.capacity() * sizeof(std::uint32_t);
  return bytes;
}

}  // namespace sluice::sim
