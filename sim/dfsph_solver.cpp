// Divergence-free SPH (Bender & Koschier 2015, "Divergence-free smoothed particle hydrodynamics",
// SCA; 2017, "Divergence-free SPH for incompressible and viscous fluids", IEEE TVCG 23(3)), with
// the boundary particles of Akinci et al. (2012, "Versatile rigid-fluid coupling for
// incompressible SPH", ACM TOG 31(4)). Notation (docs/solver.md has the derivation):
//   rho^_i = rho_i / rho0 = V sum_j W_ij + sum_b V_b W_ib        V = dp^d, V_b = 1 / sum_k W_bk
//   S_i = V sum_j grad W_ij + s_i,   s_i = sum_b V_b grad W_ib    (boundary part, fixed per step)
//   alpha_i = 1 / (|S_i + (c - 1) s_i|^2 + V^2 sum_j |grad W_ij|^2)
//   pressure velocity update: v_i -= dt (V sum_j (k_i + k_j) grad W_ij + c k_i s_i),  k = p / rho0
//     (c = 2 on thick walls, pressure mirroring, whose hydrostatic extrapolation into the wall adds
//     a_i = sum_b V_b (g . x_ib) grad W_ib to the velocity with gravity; c = 1 on thin walls)
//   density solve: rho*_i = rho^_i + dt div_i,  k_i = max(rho*_i - 1, 0) alpha_i / dt^2
//     (Algorithm 3's Jacobi update; solved here by preconditioned conjugate gradients on the same
//     system, see densityConjugateGradient)
//   divergence solve: k_i = max(div_i, 0) alpha_i / dt,  div_i = V sum_j v_ij.grad W_ij + c v_i.s_i
//     (the wall term with the pressure's factor c: a mirrored wall particle moves with -v_i, and
//     the divergence stays the adjoint of the pressure term, wall pairs included)
// Every pair loop reads the neighbour lists built once per step: the solves iterate many times
// over the same neighbours.
// Determinism: results are bit-identical from run to run and for any thread count. Every loop
// over particles runs on the fixed ranges of forRanges() and every sum over particles is a
// tbb::parallel_deterministic_reduce (a split tree fixed by the range and the grain). With
// TBB's default partitioner the range boundaries followed the scheduler, and the compiler
// builds a particle's update differently at a range's start than in its body (unrolled copies
// contract multiply-adds differently), so the velocities differed in the last bit from run to
// run; the average density error then stopped a solve an iteration earlier or later, and a
// still tank's floor pressure varied by several percent.
#include "sim/dfsph_solver.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <utility>

#include "common/errors.h"
#include "sim/kernels.h"
#include "sim/neighbor_grid.h"
#include "sim/simd.h"
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace sluice::sim {
namespace {

/// One particle as the pair loops read it: 16 bytes, so that eight load and transpose as four
/// 8-wide registers. Fluid records carry k (the pressure of the current solve) in w, boundary
/// records their Akinci volume V_b.
struct alignas(16) Rec4 {
  float x = 0, y = 0, z = 0, w = 0;
};

// A padding entry of the neighbour lists: a record so far away that every kernel term is 0.
constexpr float kFar = 1.0e18f;
// Fraction of the last step's pressure a solve starts from (SPlisHSPlasH's warm start).
constexpr float kWarmStart = 0.5f;
// A step is taken again when the speed after its density solve moves a particle further than
// kRejectFactor times the CFL distance cfl dp (see stepImpl), at most kMaxRetries times a step.
constexpr double kRejectFactor = 2.0;
constexpr int kMaxRetries = 3;
// The density solve's conjugate gradients restart (the active set grows) when the particles
// outside the active set carry more than this fraction of the average density error. Measured on
// the first 0.15 s of the 3D dam break (session 6, warm start from half the last pressure):
// 0.15 / 0.3 / 0.4 / 0.5 / 0.8 took 12.1 / 12.7 / 12.3 / 12.7 / 18.1 iterations a step; without
// restarts the solve missed its bound in a third of the steps. With the line-searched warm start,
// over the whole second: 0.1 / 0.2 / 0.3 / 0.5 / 0.8 / 1.5 took 3.53 / 3.59 / 3.51 / 3.86 / 4.66
// / 21.8 iterations a step (1.5: 190 solves missed the bound).
constexpr double kRestartOutside = 0.2;
// The density solve confirms its stopping test on a residual recomputed from the velocities (one
// pair pass) only after this many updates of the residual since it was last recomputed: the
// updated residual agreed with the recomputed one to six digits in every solve checked, and the
// check never changed a solve's outcome in the 1 s dam break (docs/benchmarks.md); after a few
// updates it was a tenth of the solve's passes.
constexpr int kConfirmAfter = 8;
// Particles per task of the solves' pair passes (the range boundaries depend on n and this
// only: see the determinism note above). 1024 gave the same figures as 256 on the loaded
// machine (the bench got about one core), so it stays at 256.
constexpr std::size_t kPairGrain = 256;

#if defined(SLUICE_SIM_HAVE_AVX2)
using Lane = Float8;
constexpr int kLanes = 8;
inline float laneSum(Lane a) {
  return a.sum();
}
inline Lane laneSqrt(Lane a) {
  return sqrt(a);
}
#if defined(__F16C__)
using GradStore = std::uint16_t;  // IEEE half precision (see mGradF)
inline Lane laneLoad(const GradStore* p) {
  return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
}
inline void laneStore(GradStore* p, Lane a) {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm256_cvtps_ph(a.v, _MM_FROUND_TO_NEAREST_INT));
}
#else
using GradStore = float;
inline Lane laneLoad(const GradStore* p) {
  return _mm256_loadu_ps(p);
}
inline void laneStore(GradStore* p, Lane a) {
  _mm256_storeu_ps(p, a.v);
}
#endif
/// Eight records by index (an absolute index, or an offset from base), transposed to x, y, z, w
/// registers.
template <class Index>
inline void gather(const Rec4* base, const Index* idx, Lane& x, Lane& y, Lane& z, Lane& w) {
  auto pair = [&](int a, int b) {
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(&base[idx[a]].x)),
                                _mm_load_ps(&base[idx[b]].x), 1);
  };
  const __m256 r0 = pair(0, 4), r1 = pair(1, 5), r2 = pair(2, 6), r3 = pair(3, 7);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpacklo_ps(r2, r3);
  const __m256 t2 = _mm256_unpackhi_ps(r0, r1), t3 = _mm256_unpackhi_ps(r2, r3);
  x = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  y = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  z = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
  w = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
}
#else
using Lane = float;
constexpr int kLanes = 1;
inline float laneSum(float a) {
  return a;
}
inline float laneSqrt(float a) {
  return std::sqrt(a);
}
using GradStore = float;
inline float laneLoad(const float* p) {
  return *p;
}
inline void laneStore(float* p, float a) {
  *p = a;
}
template <class Index>
inline void gather(const Rec4* base, const Index* idx, Lane& x, Lane& y, Lane& z, Lane& w) {
  const Rec4& r = base[idx[0]];
  x = r.x;
  y = r.y;
  z = r.z;
  w = r.w;
}
#endif

using Clock = std::chrono::steady_clock;

/// Grows `v` to `size` elements, asking Linux for transparent huge pages for new storage before
/// it is first touched: the pair lists and factors (about 30 MB at 60k particles) are streamed
/// by every pass of the solves, and with 4 KB pages each pass walks thousands of pages.
template <class T>
void growHuge(std::vector<T>& v, std::size_t size) {
  if (v.size() >= size) return;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (v.capacity() < size) {
    std::vector<T> fresh;
    fresh.reserve(size);
    constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
    const auto begin = reinterpret_cast<std::uintptr_t>(fresh.data());
    const std::uintptr_t end = begin + size * sizeof(T);
    const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
    const std::uintptr_t last = end & ~(kHuge - 1);
    if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
    fresh.assign(v.begin(), v.end());
    v.swap(fresh);
  }
#endif
  v.resize(size);
}

/// body(blocked_range) over [0, n) in ranges that depend on n and grain only (the simple
/// partitioner splits to at most `grain`, in halves, whatever the scheduling): see the
/// determinism note at the top.
template <class F>
void forRanges(std::size_t n, std::size_t grain, F&& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), std::forward<F>(body),
                    tbb::simple_partitioner());
}

template <int Dim, class Kernel>
class DfsphSolver final : public Simulation {
 public:
  explicit DfsphSolver(const SimParams& params);

  void advanceTo(double t) override;
  void step() override {
    mArena.execute([&] { stepImpl(std::numeric_limits<double>::infinity()); });
  }
  ParticleFrame frame() const override;
  ParticleFrame lastGoodFrame() const override { return frame(); }
  const SimStats& stats() const override { return mStats; }
  double estimateTimeStep() const override { return mNextDt; }
  double soundSpeed() const override { return std::numeric_limits<double>::quiet_NaN(); }
  double smoothingLength() const override { return mH; }
  BoundaryForce boundaryForce(const Box& region) const override;
  std::size_t memoryBytes() const override;
  void setFluidVelocity(std::size_t index, const Eigen::Vector3d& velocity) override;
  SolverState saveState() const override;
  void restoreState(const SolverState& state) override;

 private:
  struct Failure {
    std::size_t index = std::numeric_limits<std::size_t>::max();
    const char* quantity = "";
    const char* reason = "is not finite";
    double value[3] = {0, 0, 0};
    int components = 1;
  };
  struct SolveResult {
    int iterations = 0;
    double averageError = 0.0;
    double maxResidual = 0.0;
    bool converged = true;
  };
  struct ErrorSum {
    double sum = 0.0;
    double max = 0.0;
  };

  void addStage(const char* name, Clock::time_point since) {
    mStats.stageSeconds[name] += std::chrono::duration<double>(Clock::now() - since).count();
  }
  std::size_t fluidCount() const { return mX.size(); }

  void createParticles();
  void computeBoundaryVolumes();
  /// sum_j W(|x_j|) over a simple cubic lattice of spacing dp around the origin, 1/m^d.
  double latticeKernelSum() const;
  void sortFluid();
  /// Neighbour lists, summation density, alpha, the boundary gradient sums s_i and the viscous
  /// term at the current positions and velocities.
  void computeFactors();
  bool computeFactorsOnce(std::size_t stride);
  template <ViscosityType Visc>
  bool computeFactorsWith(std::size_t stride);
  /// The velocity divergence sum of one particle (the first half of an iteration), of the
  /// velocities mV or of another per-particle vector field (the conjugate-gradient solve's
  /// G p), with the same wall term.
  float divergenceOf(std::size_t i) const { return divergenceOf(i, mV.data()); }
  [[gnu::always_inline]] inline float divergenceOf(std::size_t i, const Rec4* field) const;
  /// divergenceOf() over the list `list` of indices into `rec` and `vel` (absolute, or offsets
  /// from particle i's own records); `vi` is particle i's own vector.
  template <class Index>
  [[gnu::always_inline]] inline float divergenceSum(std::size_t i, const Rec4* rec, const Rec4* vel,
                                                    const Index* list, Rec4 vi) const;
  /// Applies the pressures k in mRec[.].w to the velocities (the second half): v -= dt G k.
  /// With `store`, writes G k there instead (the conjugate-gradient solve's direction).
  void applyPressure(float dt, Rec4* store = nullptr);
  template <bool Store, class Index>
  void applyPressureRange(std::size_t begin, std::size_t end, float dt, const Index* lists,
                          bool relative, Rec4* store);
  /// Writes k into the pair records and adds it to the accumulated pressure `total`.
  void packPressure(const std::vector<float>& k, std::vector<float>* total, float scale);
  SolveResult densitySolve(double dt);
  /// The density solve's iterations as preconditioned conjugate gradients on the linearised
  /// system (see densitySolve), from the pressure already applied to the velocities.
  SolveResult densityConjugateGradient(double dt, double tolerance, int minIterations,
                                       int maxIterations, bool warmStart);
  SolveResult divergenceSolve(double dt);
  /// The Jacobi iterations both solves share (Bender & Koschier 2017, Algorithms 2 and 3):
  /// `residual(i, e)` sets particle i's pressure step in mStep and adds its error to `e`; each
  /// iteration adds mStep into `*kappa` and applies it, until the average error over the `n`
  /// fluid particles is at most `tolerance` after at least `minIterations`, or `maxIterations`
  /// have run.
  template <class Residual>
  SolveResult iterate(std::size_t n, float dtf, std::vector<float>* kappa, double tolerance,
                      int minIterations, int maxIterations, Residual residual);
  void stepImpl(double maxDt);
  /// Keeps the state at the start of a step, to roll a failed step back (fail() reports it).
  void keepStepStart();
  void rollBack();
  [[noreturn]] void fail(const Failure& f);

  SimParams mParams;
  Kernel mKernel;
  tbb::task_arena mArena;
  NeighborGrid mGrid;
  double mDp = 0, mH = 0, mMass = 0, mVolume = 0, mSupport = 0;
  double mMaxSpeed = 0;  ///< m/s; faster than this is a blow-up
  Eigen::Vector3f mGravity = Eigen::Vector3f::Zero();
  int mSurfaceNeighbours = 0;  ///< fewer neighbours: a free-surface particle (divergence solve)

  // Boundary (static, sorted by cell once): records x, y, z, V_b; one far record at the end.
  std::vector<Rec4> mB;
  std::vector<std::uint32_t> mBStart;
  std::array<std::vector<float>, 3> mBSoA;
  std::size_t mBoundaryCount = 0;
  /// Boundary pressure term k_b = factor k_i: 2 on thick walls (pressure mirroring, both terms
  /// of the symmetric pressure force), 1 on thin walls (Akinci et al. 2012, eq. 10).
  float mBoundaryFactor = 1.0f;
  /// Thick walls mirror the pressure with its hydrostatic extrapolation into the wall,
  /// k_b = k_i + g . (x_b - x_i) (Adami et al. 2012, eq. 27, pairwise): see mWallHydro.
  bool mHydro = false;

  // Fluid state, sorted by cell every step.
  std::vector<Eigen::Vector3d> mX;  ///< m
  std::vector<Rec4> mV;             ///< m/s (w unused); one far record at the end
  std::vector<float> mKappa;        ///< density-solve pressure k = p / rho0, m^2/s^2
  std::vector<float> mKappaV;       ///< divergence-solve pressure, m^2/s^2
  std::vector<std::uint32_t> mId;
  std::size_t mInitialFluid = 0;

  // Per step, in the sorted order.
  std::vector<Rec4> mRec;  ///< x, y, z (float), w = k of the current solve; far record at end
  std::array<std::vector<float>, 3> mSoA;
  std::vector<std::uint32_t> mKeys, mOrder, mFluidStart, mCell;
  std::vector<std::uint32_t> mCursor;  ///< sortFluid()'s write positions per cell
  std::vector<float> mRho;             ///< rho / rho0
  std::vector<float> mAlpha;           ///< m^-2 ... see alpha above (units m^2)
  std::vector<Eigen::Vector3f> mSb;    ///< s_i, 1/m
  /// a_i = sum_b V_b (g . x_ib) grad W_ib, m/s^2: the hydrostatic part of the mirrored wall
  /// pressure (thick walls; zero otherwise), added to the velocity with gravity each step.
  std::vector<Eigen::Vector3f> mWallHydro;
  std::vector<Eigen::Vector3f> mVisc;      ///< laminar: acceleration; XSPH: velocity increment
  std::vector<std::uint16_t> mNeighbours;  ///< fluid + boundary neighbours, self excluded
  std::vector<std::uint32_t> mList;        ///< stride entries per particle, padded to 8
  std::vector<std::uint32_t> mListCount;   ///< padded count per particle
  /// The same lists as offsets j - i, padded with 0 (the particle itself, whose pair terms are
  /// exact zeros: x_ii = 0, v_ii = 0): half the bytes of mList, which every pass of both solves
  /// streams (the pair passes are bound by that stream: docs/benchmarks.md). Used when every
  /// offset of the step fits (mShortList); a scene whose neighbours lie further apart in the
  /// cell order falls back to mList.
  std::vector<std::int16_t> mList16;
  bool mShortList = false;
  bool mWriteWide = false;  ///< computeFactors() writes mList (some offset needs 32 bits)
  std::size_t mStride = 0;
  /// Where particle i's list starts in mList, mList16 and mGradF. The lists of a range of
  /// computeFactors() are packed one after the other in the range's slots [begin, end) * stride
  /// (each needs at most stride), so a pass streams the entries in use only: the slots of a
  /// particle held 36-40 entries of 64, and the hardware prefetch fetched the rest too.
  std::vector<std::size_t> mListStart;
  /// The kernel gradient factor (1/r) dW/dr of every listed pair in units of mGradUnit, in the
  /// order of the lists (padding: the particle itself, whose pair terms vanish with x_ii = 0):
  /// the solves' pair passes read it instead of evaluating a square root, a division and the
  /// kernel for each pair in each of their 15-30 passes a step. Half precision with AVX2 (F16C
  /// conversions; relative rounding 2^-11, the same for both sides of a pair, so the divergence
  /// stays the exact adjoint of the pressure term): the passes are bound by streaming these
  /// factors, and half the bytes took about 20 % off the density solve (docs/benchmarks.md).
  std::vector<GradStore> mGradF;
  float mGradUnit = 1.0f;    ///< mGradF holds the factor in this unit (of order one)
  float mPairScale = 1.0f;   ///< float(V) mGradUnit: the pair passes' factor on their sums
  std::vector<float> mStep;  ///< k of the current iteration
  /// Velocity divergence per particle at the positions and velocities of computeFactors(), i.e.
  /// at the start of the divergence solve (its warm start reads it instead of a pair pass).
  std::vector<float> mDiv;
  // The density solve's conjugate gradients: residual r = rho* - 1, direction p, its velocity
  // change G p (far record at the end), dt^2 D G p, and the active set (particles whose
  // constraint rho* = 1 the solve enforces).
  std::vector<float> mRes, mDir, mDirDensity;
  std::vector<Rec4> mDirVelocity;
  std::vector<std::uint8_t> mActive;

  // Permutation buffers of sortFluid().
  std::vector<Eigen::Vector3d> mSortX;
  std::vector<Rec4> mSortV;
  std::vector<float> mSortF, mSortF2;
  std::vector<std::uint32_t> mSortI;

  // The state at the start of the step, restored when the step fails.
  std::vector<Eigen::Vector3d> mSaveX;
  std::vector<Rec4> mSaveV;
  std::vector<float> mSaveKappa, mSaveKappaV, mSaveRho;
  std::vector<std::uint32_t> mSaveId;

  SimStats mStats;
  double mNextDt = 0;
  double mDtCap = 0;
  double mLastDt = 0;
  double mCompressionSum = 0;  ///< sum over steps of the mean measured compression
};

// ------------------------------------------------------------------------------------------------

template <int Dim, class Kernel>
DfsphSolver<Dim, Kernel>::DfsphSolver(const SimParams& params)
    : mParams(params),
      mKernel(params.smoothingRatio * params.spacing),
      mArena(params.threads > 0 ? params.threads : tbb::task_arena::automatic) {
  mDp = params.spacing;
  mH = params.smoothingRatio * params.spacing;
  mSupport = mKernel.supportRadius();
  mGradUnit = static_cast<float>(std::abs(mKernel.gradientFactor(mH)));
  // Particle volume: the inverse kernel sum of the initial lattice, so that the lattice is at
  // rest density exactly (dp^d would leave it 0.01-0.1 % denser or lighter, depending on kernel
  // and h / dp). A constant-density solver drives every particle to rho0: a lattice that starts
  // off it is pushed against the walls every step, which injects energy into a still tank.
  // SPlisHSPlasH makes the same point with a mass of 0.8 dp^3 rho0 for its kernel.
  mVolume = 1.0 / latticeKernelSum();
  mPairScale = static_cast<float>(mVolume) * mGradUnit;
  mMass = params.restDensity * mVolume;
  for (int d = 0; d < Dim; ++d)
    mGravity[d] = static_cast<float>(params.gravity[d]);
  // SPlisHSPlasH's surface criterion for the divergence solve (20 neighbours in 3D, 7 in 2D at a
  // support of 2 dp), scaled with the support volume.
  const double ratio = mSupport / (2.0 * mDp);
  mSurfaceNeighbours =
      static_cast<int>(std::lround((Dim == 3 ? 20.0 : 7.0) * std::pow(ratio, Dim)));

  // Blow-up guard: no flow in these scenes approaches 100 times the free-fall speed from the top
  // of the fluid (or of the fastest initial block), nor 100 m/s.
  double top = -std::numeric_limits<double>::infinity();
  double v0 = 0.0;
  for (const auto& b : params.fluid) {
    top = std::max(top, b.box.max[1]);
    v0 = std::max(v0, b.velocity.head<Dim>().norm());
  }
  const double height = std::max(top - params.container.min[1], mDp);
  const double g = params.gravity.head<Dim>().norm();
  mMaxSpeed = std::max(100.0, 100.0 * std::sqrt(2.0 * g * height + v0 * v0));

  // The domain of the weakly compressible solver: the container plus the boundary layers and a
  // support, and four container heights of air above it for jets.
  const double pad = params.boundaryLayers * mDp + mSupport;
  Eigen::Vector3d lower = params.container.min, upper = params.container.max;
  for (int d = 0; d < Dim; ++d) {
    lower[d] -= pad;
    upper[d] += pad;
  }
  upper[1] =
      params.container.max[1] + 4.0 * (params.container.max[1] - params.container.min[1]) + pad;
  mGrid = NeighborGrid(Dim, lower, upper, mSupport);

  mStats.dfsph.active = true;
  mStats.dfsph.maxDensityError = params.dfsph.maxDensityError;
  mStats.dfsph.maxDivergenceError = params.dfsph.maxDivergenceError;

  // Neighbour list stride: 1.6 times the lattice neighbour count, rounded to the SIMD width;
  // computeFactors() grows it when a compressed region needs more.
  const double expected =
      Dim == 3 ? 4.18879 * std::pow(mSupport / mDp, 3) : 3.14159 * std::pow(mSupport / mDp, 2);
  mStride = (static_cast<std::size_t>(1.6 * expected) + 16) / 8 * 8;

  mArena.execute([&] {
    createParticles();
    computeBoundaryVolumes();
    sortFluid();
    computeFactors();
  });
  mDtCap = params.dfsph.maxTimeStep;
  // First step: the fluid starts at its initial speed and gains g dt.
  double vmax = 0.0;
  for (const Rec4& v : mV)
    vmax = std::max(vmax, std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z));
  double dt = params.dfsph.maxTimeStep;
  if (vmax + g * dt > 0.0) dt = std::min(dt, params.cfl * mDp / (vmax + g * dt));
  mNextDt = dt;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::createParticles() {
  const SimParams& p = mParams;
  const Box& c = p.container;
  const int layers = p.boundaryLayers;

  // The lattice of the weakly compressible solver: every point of the container expanded by
  // `layers` spacings (sides and floor, open top) outside the interior, one spacing from the
  // first fluid layer.
  std::array<std::vector<double>, 3> axis;
  for (int d = 0; d < Dim; ++d) {
    const int inside = std::max(1, static_cast<int>(std::lround((c.max[d] - c.min[d]) / mDp)));
    const double step = (c.max[d] - c.min[d]) / inside;
    for (int k = layers - 1; k >= 0; --k)
      axis[d].push_back(c.min[d] - (k + 0.5) * mDp);
    for (int i = 0; i < inside; ++i)
      axis[d].push_back(c.min[d] + (i + 0.5) * step);
    if (d != 1) {
      for (int k = 0; k < layers; ++k)
        axis[d].push_back(c.max[d] + (k + 0.5) * mDp);
    }
  }
  if constexpr (Dim == 2) axis[2].push_back(0.0);
  std::vector<Eigen::Vector3d> boundary;
  for (double z : axis[2]) {
    for (double y : axis[1]) {
      for (double x : axis[0]) {
        const Eigen::Vector3d q(x, y, z);
        bool outside = false;
        for (int d = 0; d < Dim; ++d)
          outside = outside || q[d] < c.min[d] || q[d] > c.max[d];
        if (outside) boundary.push_back(q);
      }
    }
  }
  std::vector<std::uint32_t> keys(boundary.size()), order;
  for (std::size_t i = 0; i < boundary.size(); ++i)
    keys[i] = mGrid.cellOf(boundary[i].data());
  mGrid.countingSort(keys, order, mBStart);
  mBoundaryCount = order.size();
  mB.resize(mBoundaryCount + 1);
  for (auto& a : mBSoA)
    a.assign(mBoundaryCount + 16, kFar);
  for (std::size_t k = 0; k < mBoundaryCount; ++k) {
    const Eigen::Vector3d& q = boundary[order[k]];
    mB[k] = Rec4{static_cast<float>(q[0]), static_cast<float>(q[1]), static_cast<float>(q[2]), 0};
    for (int d = 0; d < 3; ++d)
      mBSoA[d][k] = static_cast<float>(q[d]);
  }
  mB[mBoundaryCount] = Rec4{kFar, kFar, kFar, 0.0f};
  mStats.boundaryParticles = mBoundaryCount;

  // Fluid: each block on the lattice min + (i + 1/2) dp, at its initial velocity.
  std::uint32_t id = 0;
  for (const auto& block : p.fluid) {
    std::array<int, 3> n{1, 1, 1};
    for (int d = 0; d < Dim; ++d)
      n[d] = static_cast<int>(std::floor((block.box.max[d] - block.box.min[d]) / mDp + 1e-6));
    const Rec4 v{static_cast<float>(block.velocity[0]), static_cast<float>(block.velocity[1]),
                 Dim == 3 ? static_cast<float>(block.velocity[2]) : 0.0f, 0.0f};
    for (int k = 0; k < n[2]; ++k) {
      for (int j = 0; j < n[1]; ++j) {
        for (int i = 0; i < n[0]; ++i) {
          Eigen::Vector3d x = Eigen::Vector3d::Zero();
          const int idx[3] = {i, j, k};
          for (int d = 0; d < Dim; ++d)
            x[d] = block.box.min[d] + (idx[d] + 0.5) * mDp;
          mX.push_back(x);
          mV.push_back(v);
          mId.push_back(id++);
        }
      }
    }
  }
  mInitialFluid = id;
  // The density solve starts from the hydrostatic pressure under the highest fluid top at each
  // horizontal position (k = p / rho0 = g depth), as the weakly compressible solver starts from
  // the hydrostatic density: the lowest pressure mode is the slowest for the Jacobi iteration, and
  // building it from zero would take hundreds of iterations in the first steps.
  const double gy = std::max(0.0, -p.gravity[1]);
  mKappa.resize(id);
  for (std::uint32_t i = 0; i < id; ++i) {
    double topHere = -std::numeric_limits<double>::infinity();
    for (const auto& b : p.fluid) {
      bool over = true;
      for (int d = 0; d < Dim; ++d) {
        if (d != 1) over = over && mX[i][d] >= b.box.min[d] && mX[i][d] <= b.box.max[d];
      }
      if (over) topHere = std::max(topHere, b.box.max[1]);
    }
    mKappa[i] =
        std::isfinite(topHere) ? static_cast<float>(gy * std::max(0.0, topHere - mX[i][1])) : 0.0f;
  }
  mKappaV.assign(id, 0.0f);
  mV.push_back(Rec4{});  // the far record's velocity
  mStats.fluidParticles = id;
}

template <int Dim, class Kernel>
double DfsphSolver<Dim, Kernel>::latticeKernelSum() const {
  const int reach = static_cast<int>(std::ceil(mSupport / mDp));
  const double s2 = mSupport * mSupport;
  double sum = 0.0;
  for (int k = (Dim == 3 ? -reach : 0); k <= (Dim == 3 ? reach : 0); ++k) {
    for (int j = -reach; j <= reach; ++j) {
      for (int i = -reach; i <= reach; ++i) {
        const double r2 = mDp * mDp * (i * i + j * j + k * k);
        if (r2 < s2) sum += mKernel.value(std::sqrt(r2));
      }
    }
  }
  return sum;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::computeBoundaryVolumes() {
  // Akinci et al. 2012, eq. 4: V_b = 1 / sum_k W_bk over the boundary particles k (b included),
  // so that any sampling of a wall contributes like fluid. The sum is meant for a wall of one
  // layer; over a wall thick enough for the kernel support it falls short at the layer facing
  // the fluid (half its neighbourhood is fluid, not wall), which overweights that layer and
  // leaves the fluid beside it compressed by a few percent at rest: each step the density solve
  // pushes it off the wall again. So for a thick wall the sum runs over the lattice continued
  // through the wall, i.e. every boundary particle gets V_b = 1 / sum_lattice W (the volume at
  // which a fluid particle on the same lattice has rho = rho0); a thinner wall keeps Akinci's sum
  // over the particles it has, which makes up for the missing layers.
  const Kernel kernel = mKernel;
  const double s2 = mSupport * mSupport;
  if (mParams.boundaryLayers * mDp >= mSupport - 1e-9 * mDp) {
    for (std::size_t b = 0; b < mBoundaryCount; ++b)
      mB[b].w = static_cast<float>(mVolume);
    mBoundaryFactor = 2.0f;
    mHydro = true;
    return;
  }
  forRanges(mBoundaryCount, 256, [&](const auto& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      const Rec4 pb = mB[b];
      const float xb[3] = {pb.x, pb.y, pb.z};
      double sum = 0.0;
      mGrid.forEachNeighbourRow(mGrid.cellOf(xb), [&](std::uint32_t first, std::uint32_t end) {
        for (std::uint32_t k = mBStart[first]; k < mBStart[end]; ++k) {
          const double dx = double(pb.x) - mB[k].x, dy = double(pb.y) - mB[k].y,
                       dz = double(pb.z) - mB[k].z;
          const double r2 = dx * dx + dy * dy + dz * dz;
          if (r2 < s2) sum += kernel.value(std::sqrt(r2));
        }
      });
      mB[b].w = static_cast<float>(1.0 / sum);
    }
  });
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::sortFluid() {
  const std::size_t n = fluidCount();
  mKeys.resize(n);
  forRanges(n, 2048, [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i)
      mKeys[i] = mGrid.cellOf(mX[i].data());
  });
  // The grid's stable counting sort, with one histogram and serial passes: the grid spans
  // four container heights of air (about 126k cells for the 60k particles of the solver-bench
  // dam break), and NeighborGrid::countingSort's per-chunk histograms (4 x 126k counters
  // zeroed and scanned three times a step) took 4 % of the run's CPU; these passes over one
  // histogram cost a fraction of that. The same order (by cell, then by index) and starts.
  {
    const std::size_t cells = mGrid.cellCount();
    mFluidStart.assign(cells + 1, 0u);
    std::uint32_t* start = mFluidStart.data();
    std::size_t total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (mKeys[i] == NeighborGrid::kOutside) continue;
      ++start[mKeys[i] + 1];
      ++total;
    }
    for (std::size_t c = 1; c <= cells; ++c)
      start[c] += start[c - 1];
    mCursor.assign(start, start + cells);
    mOrder.resize(total);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t key = mKeys[i];
      if (key != NeighborGrid::kOutside) mOrder[mCursor[key]++] = static_cast<std::uint32_t>(i);
    }
  }
  const std::size_t kept = mOrder.size();
  mStats.removedParticles += n - kept;
  // One pass applies the permutation to every attribute and writes the float records of the
  // new order (seven passes over the particles did the same), into buffers kept from step to
  // step (no allocation and first touch of fresh pages each step); mV's far record goes back at
  // the end.
  mSortX.resize(kept);
  mSortV.resize(kept + 1);
  mSortF.resize(kept);
  mSortF2.resize(kept);
  mSortI.resize(kept);
  mCell.resize(kept);
  mRec.resize(kept + 1);
  for (auto& a : mSoA)
    a.resize(kept + 16);
  forRanges(kept, 2048, [&](const auto& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const std::uint32_t from = mOrder[k];
      mSortX[k] = mX[from];
      mSortV[k] = mV[from];
      mSortF[k] = mKappa[from];
      mSortF2[k] = mKappaV[from];
      mSortI[k] = mId[from];
      mCell[k] = mKeys[from];
      const Eigen::Vector3f x = mSortX[k].template cast<float>();
      mRec[k] = Rec4{x[0], x[1], x[2], 0.0f};
      for (int d = 0; d < 3; ++d)
        mSoA[d][k] = x[d];
    }
  });
  mSortV[kept] = Rec4{};
  mX.swap(mSortX);
  mV.swap(mSortV);
  mKappa.swap(mSortF);
  mKappaV.swap(mSortF2);
  mId.swap(mSortI);
  mStats.fluidParticles = kept;
  mRec[kept] = Rec4{kFar, kFar, kFar, 0.0f};
  mRho.resize(kept);
  mAlpha.resize(kept);
  mSb.resize(kept);
  mWallHydro.resize(kept);
  mVisc.resize(kept);
  mNeighbours.resize(kept);
  mListCount.resize(kept);
  mStep.resize(kept);
  mDiv.resize(kept);
  mRes.resize(kept);
  mDir.resize(kept);
  mDirDensity.resize(kept);
  mDirVelocity.assign(kept + 1, Rec4{});
  mActive.resize(kept);
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::computeFactors() {
  // The 32-bit lists are written only for a step whose offsets do not all fit 16 bits (the
  // factors are computed again for it): writing them every step cost 4 bytes a pair.
  mWriteWide = false;
  for (;;) {
    if (!computeFactorsOnce(mStride)) {
      mStride = (mStride * 3 / 2 + 8) / 8 * 8;
      continue;
    }
    if (mShortList || mWriteWide) return;
    mWriteWide = true;
  }
}

template <int Dim, class Kernel>
bool DfsphSolver<Dim, Kernel>::computeFactorsOnce(std::size_t stride) {
  // The viscosity model is a template parameter of the loop: a model not used costs nothing.
  switch (mParams.viscosity) {
    case ViscosityType::Xsph:
      return computeFactorsWith<ViscosityType::Xsph>(stride);
    case ViscosityType::Laminar:
      return computeFactorsWith<ViscosityType::Laminar>(stride);
    default:
      return computeFactorsWith<ViscosityType::None>(stride);
  }
}

template <int Dim, class Kernel>
template <ViscosityType Visc>
bool DfsphSolver<Dim, Kernel>::computeFactorsWith(std::size_t stride) {
  const std::size_t n = fluidCount();
  if (mWriteWide) growHuge(mList, n * stride);
  growHuge(mList16, n * stride);
  growHuge(mGradF, n * stride);
  mListStart.resize(n);
  const Kernel kernel = mKernel;
  const float support2 = static_cast<float>(mSupport * mSupport);
  const float volume = static_cast<float>(mVolume);
  const float w0 = static_cast<float>(kernel.value(0.0));
  const float invGradUnit = 1.0f / mGradUnit;
  // Laminar viscosity of Monaghan (2005) / SPlisHSPlasH "standard": a_i = 2 (d + 2) nu
  // sum_j V_j (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij.
  const float lamScale = static_cast<float>(2.0 * (Dim + 2) * mParams.laminarViscosity);
  const float eta2 = static_cast<float>(0.01 * mH * mH);
  const float xsphScale = static_cast<float>(mParams.xsphEpsilon);
  const float minDenominator = static_cast<float>(1e-6 / (mH * mH));
  const float boundaryFactor = mBoundaryFactor;
  const bool hydro = mHydro;
  constexpr bool xsph = Visc == ViscosityType::Xsph;
  constexpr bool laminar = Visc == ViscosityType::Laminar;
  std::atomic<bool> overflow{false};
  std::atomic<bool> wide{false};
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

  forRanges(n, 128, [&](const auto& r) {
    // The candidates of a cell: the particles of its neighbour cells, copied once per cell into
    // one contiguous run (positions and indices, in row order, padded to 16 with far points),
    // which each particle of the cell scans without a per-row loop or a partial vector per row:
    // a row of three cells holds about 24 particles, so rows scanned one by one took 18 vectors
    // of 16 where the run takes 14. The hits and their order are the same.
    struct Candidates {
      std::array<std::vector<float>, 3> x;
      std::vector<std::uint32_t> id;
      std::size_t count = 0;
      void clear() { count = 0; }
      void add(const std::array<std::vector<float>, 3>& soa, std::uint32_t begin,
               std::uint32_t end) {
        const std::size_t need = count + (end - begin) + 16;
        if (id.size() < need) {
          for (auto& a : x)
            a.resize(need);
          id.resize(need);
        }
#if defined(__AVX512F__)
        // Sixteen at a time (a library copy per row and axis cost more than the scan saved): the
        // arrays are padded by 16, and what is written past the run is overwritten or unused.
        const __m512i lanes =
            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        for (std::uint32_t j = begin; j < end; j += 16) {
          const std::size_t at = count + (j - begin);
          for (int d = 0; d < 3; ++d)
            _mm512_storeu_ps(x[d].data() + at, _mm512_loadu_ps(soa[d].data() + j));
          _mm512_storeu_si512(id.data() + at,
                              _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(j)), lanes));
        }
        count += end - begin;
#else
        for (std::uint32_t j = begin; j < end; ++j) {
          for (int d = 0; d < 3; ++d)
            x[d][count] = soa[d][j];
          id[count++] = j;
        }
#endif
      }
      void pad() {
        for (std::size_t k = count; k % 16 != 0; ++k) {
          for (auto& a : x)
            a[k] = kFar;
          id[k] = kNone;
        }
      }
    };
    Candidates fluidCand, wallCand;
    std::vector<std::uint32_t> hits, bhits;
    std::uint32_t lastCell = NeighborGrid::kOutside;
    std::size_t cursor = r.begin() * stride;
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const std::uint32_t cell = mCell[i];
      if (cell != lastCell) {
        lastCell = cell;
        fluidCand.clear();
        wallCand.clear();
        mGrid.forEachNeighbourRow(cell, [&](std::uint32_t first, std::uint32_t end) {
          if (mFluidStart[end] > mFluidStart[first])
            fluidCand.add(mSoA, mFluidStart[first], mFluidStart[end]);
          if (mBStart[end] > mBStart[first]) wallCand.add(mBSoA, mBStart[first], mBStart[end]);
        });
        fluidCand.pad();
        wallCand.pad();
        hits.resize(fluidCand.count + 32);
        bhits.resize(wallCand.count + 32);
      }
      const Rec4 pi = mRec[i];
      std::int16_t* list16 = mList16.data() + cursor;
#if defined(__AVX512F__)
      // The fluid hits' offsets j - i, converted and stored as 16 bits by collect() while the
      // hits are in registers (converting them in a second loop read back the vectors just
      // compressed to memory, a store-forwarding stall each), and their range for the 16-bit
      // check.
      __m512i offsetLo = _mm512_setzero_si512(), offsetHi = offsetLo;
#endif
      auto collect = [&](const Candidates& c, std::uint32_t self, std::vector<std::uint32_t>& out,
                         auto withOffsets) {
        [[maybe_unused]] constexpr bool kOffsets = decltype(withOffsets)::value;
        std::size_t found = 0;
#if defined(__AVX512F__)
        const __m512 cx = _mm512_set1_ps(pi.x), cy = _mm512_set1_ps(pi.y),
                     cz = _mm512_set1_ps(pi.z);
        const __m512 limit = _mm512_set1_ps(support2);
        const __m512i selfv = _mm512_set1_epi32(static_cast<int>(self));
        for (std::size_t j = 0; j < c.count; j += 16) {
          const __m512 dx = _mm512_sub_ps(cx, _mm512_loadu_ps(c.x[0].data() + j));
          const __m512 dy = _mm512_sub_ps(cy, _mm512_loadu_ps(c.x[1].data() + j));
          const __m512 dz = _mm512_sub_ps(cz, _mm512_loadu_ps(c.x[2].data() + j));
          const __m512 s = _mm512_fmadd_ps(dx, dx, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dz, dz)));
          const __m512i idx = _mm512_loadu_si512(c.id.data() + j);
          const __mmask16 hit =
              _mm512_cmp_ps_mask(s, limit, _CMP_LT_OQ) & _mm512_cmpneq_epi32_mask(idx, selfv);
          const __m512i packed = _mm512_maskz_compress_epi32(hit, idx);
          _mm512_storeu_si512(&out[found], packed);
          const unsigned count = static_cast<unsigned>(__builtin_popcount(hit));
          if constexpr (kOffsets) {
            const __mmask16 first = static_cast<__mmask16>((1u << count) - 1u);
            const __m512i off = _mm512_maskz_sub_epi32(first, packed, selfv);
            offsetLo = _mm512_mask_min_epi32(offsetLo, __mmask16(0xFFFF), offsetLo, off);
            offsetHi = _mm512_mask_max_epi32(offsetHi, __mmask16(0xFFFF), offsetHi, off);
            // A particle with more than `stride` neighbours is listed again with a larger
            // stride (overflow): nothing is written past its slots.
            if (found + count <= stride)
              _mm512_mask_cvtepi32_storeu_epi16(list16 + found, first, off);
          }
          found += count;
        }
#else
        for (std::size_t j = 0; j < c.count; ++j) {
          const float dx = pi.x - c.x[0][j], dy = pi.y - c.x[1][j], dz = pi.z - c.x[2][j];
          out[found] = c.id[j];
          found += (dx * dx + dy * dy + dz * dz < support2) & (c.id[j] != self);
        }
#endif
        return found;
      };
      const std::size_t nf =
          collect(fluidCand, static_cast<std::uint32_t>(i), hits, std::true_type{});
      const std::size_t nb = collect(wallCand, kNone, bhits, std::false_type{});
      const std::size_t padded = (nf + 7) / 8 * 8;
      if (padded > stride) {
        overflow.store(true, std::memory_order_relaxed);
        continue;
      }
      const std::size_t at = cursor;
      cursor += padded;
      mListStart[i] = at;
      for (std::size_t k = nf; k < padded; ++k)
        hits[k] = static_cast<std::uint32_t>(n);  // the far record
      const std::uint32_t* list = hits.data();
      if (mWriteWide)
        std::copy(hits.begin(), hits.begin() + static_cast<std::ptrdiff_t>(padded),
                  mList.begin() + static_cast<std::ptrdiff_t>(at));
      bool fits = true;
#if defined(__AVX512F__)
      // The padding: offset 0, the particle itself.
      _mm512_mask_cvtepi32_storeu_epi16(
          list16 + nf, static_cast<__mmask16>((1u << (padded - nf)) - 1u), _mm512_setzero_si512());
      fits = (_mm512_cmplt_epi32_mask(offsetLo, _mm512_set1_epi32(-32768)) |
              _mm512_cmpgt_epi32_mask(offsetHi, _mm512_set1_epi32(32767))) == 0;
#else
      for (std::size_t k = 0; k < nf; ++k) {
        const std::ptrdiff_t offset =
            static_cast<std::ptrdiff_t>(hits[k]) - static_cast<std::ptrdiff_t>(i);
        fits = fits && offset >= std::numeric_limits<std::int16_t>::min() &&
               offset <= std::numeric_limits<std::int16_t>::max();
        list16[k] = static_cast<std::int16_t>(offset);
      }
      for (std::size_t k = nf; k < padded; ++k)
        list16[k] = 0;
#endif
      if (!fits) wide.store(true, std::memory_order_relaxed);
      mListCount[i] = static_cast<std::uint32_t>(padded);
      mNeighbours[i] = static_cast<std::uint16_t>(std::min<std::size_t>(nf + nb, 65535));
      const std::size_t bpadded = (nb + 7) / 8 * 8;
      for (std::size_t k = nb; k < bpadded; ++k)
        bhits[k] = static_cast<std::uint32_t>(mBoundaryCount);

      // Fluid sums.
      const Rec4 vi = mV[i];
      const Lane xi(pi.x), yi(pi.y), zi(pi.z), ui(vi.x), vvi(vi.y), wi(vi.z);
      const Lane zero(0.0f), eta2v(eta2);
      Lane rho = zero, gx = zero, gy = zero, gz = zero, sq = zero, ax = zero, ay = zero, az = zero;
      Lane div = zero;
      GradStore* gradF = mGradF.data() + at;
      for (std::size_t k = 0; k < padded; k += kLanes) {
        Lane X, Y, Z, K, U, V, W, unused;
        gather(mRec.data(), list + k, X, Y, Z, K);
        const Lane dx = xi - X, dy = yi - Y, dz = zi - Z;
        const Lane r2 = dx * dx + dy * dy + dz * dz;
        const Lane rr = laneSqrt(r2);
        const Lane f = kernel.gradientFactor(rr);
        laneStore(gradF + k, f * Lane(invGradUnit));
        rho = rho + kernel.value(rr);
        gx = gx + f * dx;
        gy = gy + f * dy;
        gz = gz + f * dz;
        sq = sq + f * f * r2;
        // The divergence of divergenceOf(), for the warm start of the divergence solve.
        gather(mV.data(), list + k, U, V, W, unused);
        div = div + f * ((ui - U) * dx + (vvi - V) * dy + (wi - W) * dz);
        if constexpr (xsph || laminar) {
          if constexpr (xsph) {
            const Lane wk = kernel.value(rr);
            ax = ax + wk * (U - ui);
            ay = ay + wk * (V - vvi);
            az = az + wk * (W - wi);
          } else {
            const Lane c = f * ((ui - U) * dx + (vvi - V) * dy + (wi - W) * dz) / (r2 + eta2v);
            ax = ax + c * dx;
            ay = ay + c * dy;
            az = az + c * dz;
          }
        }
      }
      // Boundary sums (V_b in w).
      Lane rhoB = zero, bx = zero, by = zero, bz = zero, lx = zero, ly = zero, lz = zero;
      Lane hx = zero, hy = zero, hz = zero;
      const Lane gxv(mGravity[0]), gyv(mGravity[1]), gzv(mGravity[2]);
      for (std::size_t k = 0; k < bpadded; k += kLanes) {
        Lane X, Y, Z, VB;
        gather(mB.data(), bhits.data() + k, X, Y, Z, VB);
        const Lane dx = xi - X, dy = yi - Y, dz = zi - Z;
        const Lane r2 = dx * dx + dy * dy + dz * dz;
        const Lane rr = laneSqrt(r2);
        const Lane f = kernel.gradientFactor(rr) * VB;
        rhoB = rhoB + VB * kernel.value(rr);
        bx = bx + f * dx;
        by = by + f * dy;
        bz = bz + f * dz;
        // The hydrostatic part of k_b: the pair term V_b (k_i + k_b) grad W_ib with
        // k_b = k_i - g . x_ib contributes -V_b (g . x_ib) grad W_ib, fixed for the step.
        const Lane gd = f * (gxv * dx + gyv * dy + gzv * dz);
        hx = hx + gd * dx;
        hy = hy + gd * dy;
        hz = hz + gd * dz;
        if constexpr (laminar) {
          // Walls at rest: v_ib = v_i.
          const Lane c = f * (ui * dx + vvi * dy + wi * dz) / (r2 + eta2v);
          lx = lx + c * dx;
          ly = ly + c * dy;
          lz = lz + c * dz;
        }
      }
      mRho[i] = volume * (laneSum(rho) + w0) + laneSum(rhoB);
      const Eigen::Vector3f sb(laneSum(bx), laneSum(by), laneSum(bz));
      const Eigen::Vector3f s =
          volume * Eigen::Vector3f(laneSum(gx), laneSum(gy), laneSum(gz)) + sb;
      // The own-pressure change of the predicted density: v_i moves by -dt k_i (S_i + (c - 1)
      // s_i) with c the boundary pressure factor, each neighbour by dt k_i V grad W_ij, and the
      // divergence weighs v_i with the same S_i + (c - 1) s_i (its wall term is c v_i . s_i).
      const float own = (s + (boundaryFactor - 1.0f) * sb).squaredNorm();
      const float denominator = std::max(own, 0.0f) + volume * volume * laneSum(sq);
      // |S|^2 is of order 1/h^2 inside the fluid; an isolated particle gets no pressure.
      mAlpha[i] = denominator > minDenominator ? 1.0f / denominator : 0.0f;
      mSb[i] = sb;
      mWallHydro[i] =
          hydro ? Eigen::Vector3f(laneSum(hx), laneSum(hy), laneSum(hz)) : Eigen::Vector3f::Zero();
      if constexpr (Dim == 2) mWallHydro[i][2] = 0.0f;
      if constexpr (xsph) {
        mVisc[i] = xsphScale * volume * Eigen::Vector3f(laneSum(ax), laneSum(ay), laneSum(az));
      } else if constexpr (laminar) {
        mVisc[i] = lamScale * (volume * Eigen::Vector3f(laneSum(ax), laneSum(ay), laneSum(az)) +
                               Eigen::Vector3f(laneSum(lx), laneSum(ly), laneSum(lz)));
      } else {
        mVisc[i].setZero();
      }
      if constexpr (Dim == 2) {
        mSb[i][2] = 0.0f;
        mVisc[i][2] = 0.0f;
      }
      const Eigen::Vector3f& si = mSb[i];
      mDiv[i] =
          volume * laneSum(div) + boundaryFactor * (vi.x * si[0] + vi.y * si[1] + vi.z * si[2]);
    }
  });
  mShortList = !wide.load();
  return !overflow.load();
}

template <int Dim, class Kernel>
float DfsphSolver<Dim, Kernel>::divergenceOf(std::size_t i, const Rec4* field) const {
  if (mShortList)
    return divergenceSum(i, mRec.data() + i, field + i, mList16.data() + mListStart[i], field[i]);
  return divergenceSum(i, mRec.data(), field, mList.data() + mListStart[i], field[i]);
}

template <int Dim, class Kernel>
template <class Index>
float DfsphSolver<Dim, Kernel>::divergenceSum(std::size_t i, const Rec4* rec, const Rec4* vel,
                                              const Index* list, Rec4 vi) const {
  const Rec4 pi = mRec[i];
  const Lane xi(pi.x), yi(pi.y), zi(pi.z), ui(vi.x), vvi(vi.y), wi(vi.z);
  Lane acc(0.0f);
  const GradStore* gradF = mGradF.data() + mListStart[i];
  const std::uint32_t count = mListCount[i];
  for (std::uint32_t k = 0; k < count; k += kLanes) {
    Lane X, Y, Z, K, U, V, W, unused;
    gather(rec, list + k, X, Y, Z, K);
    gather(vel, list + k, U, V, W, unused);
    const Lane dx = xi - X, dy = yi - Y, dz = zi - Z;
    const Lane f = laneLoad(gradF + k);
    acc = acc + f * ((ui - U) * dx + (vvi - V) * dy + (wi - W) * dz);
  }
  const Eigen::Vector3f& s = mSb[i];
  return mPairScale * laneSum(acc) + mBoundaryFactor * (vi.x * s[0] + vi.y * s[1] + vi.z * s[2]);
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::applyPressure(float dt, Rec4* store) {
  forRanges(fluidCount(), kPairGrain, [&](const auto& r) {
    if (store) {
      if (mShortList)
        applyPressureRange<true>(r.begin(), r.end(), dt, mList16.data(), true, store);
      else
        applyPressureRange<true>(r.begin(), r.end(), dt, mList.data(), false, store);
    } else if (mShortList) {
      applyPressureRange<false>(r.begin(), r.end(), dt, mList16.data(), true, nullptr);
    } else {
      applyPressureRange<false>(r.begin(), r.end(), dt, mList.data(), false, nullptr);
    }
  });
}

template <int Dim, class Kernel>
template <bool Store, class Index>
void DfsphSolver<Dim, Kernel>::applyPressureRange(std::size_t begin, std::size_t end, float dt,
                                                  const Index* lists, bool relative, Rec4* store) {
  const float boundaryFactor = mBoundaryFactor;
  const float volume = static_cast<float>(mVolume) * mGradUnit;
  for (std::size_t i = begin; i < end; ++i) {
    const Rec4 pi = mRec[i];
    const Lane xi(pi.x), yi(pi.y), zi(pi.z), ki(pi.w);
    Lane gx(0.0f), gy(0.0f), gz(0.0f);
    const Index* list = lists + mListStart[i];
    const Rec4* rec = relative ? mRec.data() + i : mRec.data();
    const GradStore* gradF = mGradF.data() + mListStart[i];
    const std::uint32_t count = mListCount[i];
    for (std::uint32_t k = 0; k < count; k += kLanes) {
      Lane X, Y, Z, K;
      gather(rec, list + k, X, Y, Z, K);
      const Lane dx = xi - X, dy = yi - Y, dz = zi - Z;
      const Lane s = (ki + K) * laneLoad(gradF + k);
      gx = gx + s * dx;
      gy = gy + s * dy;
      gz = gz + s * dz;
    }
    const Eigen::Vector3f& sb = mSb[i];
    const float kb = boundaryFactor * pi.w;
    const float g[3] = {volume * laneSum(gx) + kb * sb[0], volume * laneSum(gy) + kb * sb[1],
                        Dim == 3 ? volume * laneSum(gz) + kb * sb[2] : 0.0f};
    if constexpr (Store) {
      store[i] = Rec4{g[0], g[1], g[2], 0.0f};
    } else {
      Rec4& v = mV[i];
      v.x -= dt * g[0];
      v.y -= dt * g[1];
      if constexpr (Dim == 3) v.z -= dt * g[2];
    }
  }
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::packPressure(const std::vector<float>& k, std::vector<float>* total,
                                            float scale) {
  forRanges(fluidCount(), 4096, [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const float ki = scale * k[i];
      mRec[i].w = ki;
      if (total) (*total)[i] += ki;
    }
  });
}

template <int Dim, class Kernel>
typename DfsphSolver<Dim, Kernel>::SolveResult DfsphSolver<Dim, Kernel>::densitySolve(double dt) {
  // Bender & Koschier 2017, Algorithm 3 (constant density), with a warm start from the pressure
  // of the last step (k is independent of dt: the predicted compression grows as dt^2).
  const std::size_t n = fluidCount();
  const DfsphParams& opt = mParams.dfsph;
  const float dtf = static_cast<float>(dt);
  const float invDt2 = static_cast<float>(1.0 / (dt * dt));
  SolveResult result;
  if (n == 0) return result;
  // The warm start (the last step's pressure, scaled by a line search) is the conjugate
  // gradients' first step: see densityConjugateGradient.
  if (!opt.warmStart) std::fill(mKappa.begin(), mKappa.end(), 0.0f);
  SolveResult cg = densityConjugateGradient(dt, opt.maxDensityError, opt.minIterations,
                                            opt.maxIterations, opt.warmStart);
  if (cg.converged || cg.iterations >= opt.maxIterations) return cg;
  // The conjugate gradients broke down (a direction without curvature): Jacobi iterations
  // (Bender & Koschier 2017, Algorithm 3) finish from where they stopped.
  SolveResult rest = iterate(n, dtf, &mKappa, opt.maxDensityError, 0,
                             opt.maxIterations - cg.iterations, [&](std::size_t i, ErrorSum& e) {
                               const float predicted = mRho[i] + dtf * divergenceOf(i);
                               const float residual = std::max(predicted - 1.0f, 0.0f);
                               mStep[i] = residual * mAlpha[i] * invDt2;
                               e.sum += residual;
                               e.max = std::max(e.max, static_cast<double>(residual));
                             });
  rest.iterations += cg.iterations;
  return rest;
}

template <int Dim, class Kernel>
typename DfsphSolver<Dim, Kernel>::SolveResult DfsphSolver<Dim, Kernel>::densityConjugateGradient(
    double dt, double tolerance, int minIterations, int maxIterations, bool warmStart) {
  // The pressure k moves the velocities by -dt G k (applyPressure) and the predicted density
  // rho*_i = rho_i + dt div_i by -dt^2 D G k, where the divergence D is the adjoint of G, wall
  // terms included (D = G^T: see the header comment), so M = dt^2 G^T G is symmetric positive
  // semi-definite and its diagonal is dt^2 / alpha_i. Jacobi's update k += alpha r / dt^2 on
  // r = rho* - 1 is the diagonally preconditioned Richardson iteration on M k = r; conjugate
  // gradients with the same preconditioner take the same two pair passes per iteration
  // (w = G p, then D w) and converge with the square root of the condition number instead, which
  // matters for the long hydrostatic modes of deep fluid at large steps (Jacobi needed 20-35
  // iterations in the first 0.3 s of the 3D dam break).
  // The clamp of the density solve (expanding particles are left alone) is an active set: the
  // constraint rho* = 1 holds on the particles compressed when the solve starts and on those
  // that become compressed; the others keep their pressure. Whenever particles outside the set
  // become compressed, they join it and the iteration restarts from the steepest descent. The
  // stopping test is Jacobi's: the average of max(rho* - 1, 0) over all fluid particles,
  // confirmed on a residual recomputed from the velocities (the updated one drifts in float).
  const std::size_t n = fluidCount();
  const float dtf = static_cast<float>(dt);
  const float invDt2 = static_cast<float>(1.0 / (dt * dt));
  const float dt2 = static_cast<float>(dt * dt);
  const int surface = mSurfaceNeighbours;
  struct Sums {
    double error = 0, max = 0, rz = 0, outside = 0, dot = 0;
  };
  auto join = [](Sums a, const Sums& b) {
    a.error += b.error;
    a.max = std::max(a.max, b.max);
    a.rz += b.rz;
    a.outside += b.outside;
    a.dot += b.dot;
    return a;
  };
  // Each body runs over a whole range [b, e) with the arrays as local pointers taken in the
  // body (view()): through members, a store to mActive (unsigned char, which may alias anything)
  // made the compiler reload every vector's data pointer for every particle, and these vector
  // updates took a quarter of a pair pass each.
  struct View {
    float *res, *dir, *dirDensity, *kappa;
    const float *alpha, *rho;
    std::uint8_t* active;
    Rec4 *vel, *rec;
    const Rec4* dirVel;
  };
  auto view = [this] {
    return View{mRes.data(),   mDir.data(),        mDirDensity.data(), mKappa.data(),
                mAlpha.data(), mRho.data(),        mActive.data(),     mV.data(),
                mRec.data(),   mDirVelocity.data()};
  };
  auto reduce = [&](std::size_t grain, auto&& body) {
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, n, grain), Sums{},
        [&](const auto& r, Sums s) {
          body(r.begin(), r.end(), s);
          return s;
        },
        join);
  };
  auto tally = [](float r, bool inSet, Sums& s) {
    const double excess = std::max(r, 0.0f);
    s.error += excess;
    s.max = std::max(s.max, excess);
    if (!inSet) s.outside += excess;
  };
  // The residual from the velocities; `fresh` starts a new active set.
  auto trueResidual = [&](bool fresh) {
    return reduce(kPairGrain, [&](std::size_t b, std::size_t e, Sums& s) {
      const View c = view();
      for (std::size_t i = b; i < e; ++i) {
        const float r = c.rho[i] + dtf * divergenceOf(i) - 1.0f;
        c.res[i] = r;
        if (fresh) c.active[i] = 0;
        tally(r, c.active[i] != 0, s);
      }
    });
  };
  // One step along the direction p: k += a p, v -= a dt G p, r -= a dt^2 D G p (G p in
  // mDirVelocity, dt^2 D G p in mDirDensity), with the sums of the new residual.
  auto advance = [&](float a) {
    const float adt = a * dtf;
    return reduce(1024, [&](std::size_t begin, std::size_t end, Sums& t) {
      const View c = view();
      for (std::size_t i = begin; i < end; ++i) {
        c.kappa[i] += a * c.dir[i];
        const Rec4 w = c.dirVel[i];
        Rec4& v = c.vel[i];
        v.x -= adt * w.x;
        v.y -= adt * w.y;
        v.z -= adt * w.z;
        const float r = c.res[i] - a * c.dirDensity[i];
        c.res[i] = r;
        const bool inSet = c.active[i] != 0;
        const float z = inSet ? c.alpha[i] * invDt2 * r : 0.0f;
        t.rz += static_cast<double>(r) * z;
        tally(r, inSet, t);
      }
    });
  };
  // w = G p, then q = dt^2 D w; returns p . q (and r . p in `dot`).
  auto curvature = [&] {
    applyPressure(dtf, mDirVelocity.data());
    return reduce(kPairGrain, [&](std::size_t begin, std::size_t end, Sums& t) {
      const View c = view();
      for (std::size_t i = begin; i < end; ++i) {
        const float q = dt2 * divergenceOf(i, c.dirVel);
        c.dirDensity[i] = q;
        t.rz += static_cast<double>(c.dir[i]) * q;
        t.dot += static_cast<double>(c.res[i]) * c.dir[i];
      }
    });
  };
  SolveResult result;
  Sums s;
  if (warmStart) {
    // The warm start: the last step's pressure field, scaled by the factor that minimises the
    // solve's quadratic along it (one conjugate-gradient step with p = k_last), instead of
    // SPlisHSPlasH's fixed half of it where the fluid is being compressed. k is independent of
    // dt (the predicted compression grows as dt^2), so the hydrostatic part of the last pressure
    // is nearly right, and rebuilding half of it every step, the slowest mode of any Krylov
    // solve, took most of the iterations. The field is taken whole in the bulk: restricted to the
    // particles compressed now (about half of the bulk, changing from step to step) it is rough,
    // its gradient large, and the line search took only 0.15-0.26 of it. Free-surface particles
    // (the divergence solve's criterion) start from none, as the surface's pressure is zero: a
    // pressure kept on the expanding particles of jets threw more of them over the walls. Where
    // the pressure falls (a released column's face) the scale is smaller; a particle outside the
    // active set keeps the scaled pressure, which decays by that factor step by step. The same
    // three passes as the fixed warm start (the predicted density, G p, D G p).
    s = reduce(kPairGrain, [&](std::size_t begin, std::size_t end, Sums& t) {
      const View c = view();
      for (std::size_t i = begin; i < end; ++i) {
        c.res[i] = c.rho[i] + dtf * divergenceOf(i) - 1.0f;
        c.active[i] = 0;
        const float p = mNeighbours[i] < surface ? 0.0f : c.kappa[i];
        c.kappa[i] = 0.0f;
        c.dir[i] = p;
        c.rec[i].w = p;
        t.dot += static_cast<double>(p) * p;
      }
    });
    double step = 0.0;
    if (s.dot > 0.0) {
      const Sums pq = curvature();
      if (pq.rz > 0.0 && std::isfinite(pq.rz) && std::isfinite(pq.dot))
        step = std::max(0.0, pq.dot / pq.rz);
    }
    if (step > 0.0) {
      s = advance(static_cast<float>(step));
    } else {
      s = reduce(1024, [&](std::size_t begin, std::size_t end, Sums& t) {
        const View c = view();
        for (std::size_t i = begin; i < end; ++i)
          tally(c.res[i], false, t);
      });
    }
  } else {
    s = trueResidual(true);
  }
  result.averageError = s.error / static_cast<double>(n);
  result.maxResidual = s.max;
  bool restart = true;
  double rz = 0.0, beta = 0.0;
  int confirmed = 0;  // updates of the residual when it was last recomputed from the velocities
  while ((result.averageError > tolerance || result.iterations < minIterations) &&
         result.iterations < maxIterations) {
    // p = z + beta p with z = alpha r / dt^2 on the active set; a restart first adds every
    // compressed particle to the set and takes p = z.
    const bool grow = restart;
    const float b = restart ? 0.0f : static_cast<float>(beta);
    rz = reduce(1024, [&](std::size_t begin, std::size_t end, Sums& t) {
           const View c = view();
           for (std::size_t i = begin; i < end; ++i) {
             const float r = c.res[i];
             if (grow && r > 0.0f && c.alpha[i] > 0.0f) c.active[i] = 1;
             const float z = c.active[i] ? c.alpha[i] * invDt2 * r : 0.0f;
             const float p = z + b * c.dir[i];
             c.dir[i] = p;
             c.rec[i].w = p;
             t.rz += static_cast<double>(r) * z;
           }
         }).rz;
    restart = false;
    const double pq = curvature().rz;
    if (!(pq > 0.0) || !std::isfinite(pq) || !std::isfinite(rz)) {
      result.converged = false;
      return result;
    }
    s = advance(static_cast<float>(rz / pq));
    ++result.iterations;
    result.averageError = s.error / static_cast<double>(n);
    result.maxResidual = s.max;
    if (result.averageError <= tolerance && result.iterations >= minIterations &&
        result.iterations + (warmStart ? 1 : 0) - confirmed >= kConfirmAfter) {
      confirmed = result.iterations + (warmStart ? 1 : 0);
      s = trueResidual(false);
      result.averageError = s.error / static_cast<double>(n);
      result.maxResidual = s.max;
      restart = true;
      continue;
    }
    if (s.outside > kRestartOutside * s.error) {
      restart = true;
      continue;
    }
    beta = s.rz / rz;
  }
  result.converged = result.averageError <= tolerance;
  return result;
}

template <int Dim, class Kernel>
typename DfsphSolver<Dim, Kernel>::SolveResult DfsphSolver<Dim, Kernel>::divergenceSolve(
    double dt) {
  // Bender & Koschier 2017, Algorithm 2 (divergence-free): only compressing flow is corrected,
  // and free-surface particles (few neighbours) are left free, as in SPlisHSPlasH.
  const std::size_t n = fluidCount();
  const DfsphParams& opt = mParams.dfsph;
  const float dtf = static_cast<float>(dt);
  const float invDt = static_cast<float>(1.0 / dt);
  const int surface = mSurfaceNeighbours;
  SolveResult result;
  if (n == 0) return result;
  if (opt.warmStart) {
    // k of the divergence solve scales as 1/dt: half the last value rescaled to this step, where
    // the flow compresses (SPlisHSPlasH).
    const float scale = static_cast<float>(kWarmStart * (mLastDt > 0.0 ? mLastDt / dt : 1.0));
    forRanges(n, kPairGrain, [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        const bool compressing = mNeighbours[i] >= surface && mDiv[i] > 0.0f;
        mStep[i] = compressing ? scale * mKappaV[i] : 0.0f;
      }
    });
    std::fill(mKappaV.begin(), mKappaV.end(), 0.0f);
    packPressure(mStep, &mKappaV, 1.0f);
    applyPressure(dtf);
  } else {
    std::fill(mKappaV.begin(), mKappaV.end(), 0.0f);
  }
  // At least one iteration, as SPlisHSPlasH: stopping at none when the warm start met the bound
  // was measured on the 3D dam break (97 % of the steps skipped the solve) and lost, since the
  // looser velocities threw more spray and shortened the steps (docs/benchmarks.md).
  return iterate(n, dtf, &mKappaV, opt.maxDivergenceError, 1, opt.maxDivergenceIterations,
                 [&](std::size_t i, ErrorSum& e) {
                   const float div =
                       mNeighbours[i] < surface ? 0.0f : std::max(divergenceOf(i), 0.0f);
                   mStep[i] = div * mAlpha[i] * invDt;
                   const double err = static_cast<double>(div) * dt;
                   e.sum += err;
                   e.max = std::max(e.max, err);
                 });
}

template <int Dim, class Kernel>
template <class Residual>
typename DfsphSolver<Dim, Kernel>::SolveResult DfsphSolver<Dim, Kernel>::iterate(
    std::size_t n, float dtf, std::vector<float>* kappa, double tolerance, int minIterations,
    int maxIterations, Residual residual) {
  auto residuals = [&] {
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, n, kPairGrain), ErrorSum{},
        [&](const auto& r, ErrorSum e) {
          for (std::size_t i = r.begin(); i < r.end(); ++i)
            residual(i, e);
          return e;
        },
        [](ErrorSum a, const ErrorSum& b) {
          a.sum += b.sum;
          a.max = std::max(a.max, b.max);
          return a;
        });
  };
  SolveResult result;
  ErrorSum e = residuals();
  result.averageError = e.sum / static_cast<double>(n);
  result.maxResidual = e.max;
  while ((result.averageError > tolerance || result.iterations < minIterations) &&
         result.iterations < maxIterations) {
    packPressure(mStep, kappa, 1.0f);
    applyPressure(dtf);
    ++result.iterations;
    e = residuals();
    result.averageError = e.sum / static_cast<double>(n);
    result.maxResidual = e.max;
  }
  result.converged = result.averageError <= tolerance;
  return result;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::keepStepStart() {
  mSaveX = mX;
  mSaveV = mV;
  mSaveKappa = mKappa;
  mSaveKappaV = mKappaV;
  mSaveRho = mRho;
  mSaveId = mId;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::rollBack() {
  mX = mSaveX;
  mV = mSaveV;
  mKappa = mSaveKappa;
  mKappaV = mSaveKappaV;
  mRho = mSaveRho;
  mId = mSaveId;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::stepImpl(double maxDt) {
  auto t0 = Clock::now();
  double dt = mNextDt;
  // Land exactly on the target; halve the last two steps instead of leaving a sliver.
  if (dt >= maxDt) {
    dt = maxDt;
  } else if (2.0 * dt > maxDt) {
    dt = 0.5 * maxDt;
  }
  if (!(dt > 1e-12) || !std::isfinite(dt)) {
    Failure f;
    f.quantity = "time step";
    f.reason = "collapsed (not a positive finite number above 1e-12 s)";
    f.value[0] = dt;
    fail(f);
  }
  keepStepStart();
  const std::size_t n = fluidCount();
  const bool laminar = mParams.viscosity == ViscosityType::Laminar;
  const bool xsph = mParams.viscosity == ViscosityType::Xsph;
  SolveResult density;
  for (int attempt = 0;; ++attempt) {
    // Non-pressure forces: v* = v + dt g (+ viscosity).
    const float dtf = static_cast<float>(dt);
    const float viscScale = laminar ? dtf : (xsph ? 1.0f : 0.0f);
    const Eigen::Vector3f dv = dtf * mGravity;
    forRanges(n, 4096, [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        Rec4& v = mV[i];
        v.x += dv[0] + viscScale * mVisc[i][0] + dtf * mWallHydro[i][0];
        v.y += dv[1] + viscScale * mVisc[i][1] + dtf * mWallHydro[i][1];
        v.z += dv[2] + viscScale * mVisc[i][2] + dtf * mWallHydro[i][2];
      }
    });
    addStage("integrate", t0);

    t0 = Clock::now();
    density = densitySolve(dt);
    addStage("density_solve", t0);

    // The step was sized by the CFL condition on the speed before the pressure acted (the last
    // speed plus g dt). Where the pressure accelerates the fluid hard (the corner of a released
    // column, an impact) the speed it reaches moves particles much further than the CFL
    // distance cfl dp in this step; such a step is taken again at the CFL step of the speed
    // reached (a smaller step reaches less). Without this the first steps of a dam break
    // (5 ms at rest) shot the toe ahead of Martin & Moyce's front (docs/validation.md).
    t0 = Clock::now();
    const double v2max = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, n, 4096), 0.0,
        [&](const auto& r, double m) {
          for (std::size_t i = r.begin(); i < r.end(); ++i) {
            const Rec4 v = mV[i];
            m = std::max(m, double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
          }
          return m;
        },
        [](double a, double b) { return std::max(a, b); });
    const double reached = std::sqrt(v2max);
    const double limit = kRejectFactor * mParams.cfl * mDp;
    if (attempt >= kMaxRetries || !(dt * reached > limit)) break;
    rollBack();
    dt = mParams.cfl * mDp / reached;
    mDtCap = dt;
  }

  // Advect, and check everything before the sort can drop a bad particle as "outside".
  t0 = Clock::now();
  const double maxSpeed = mMaxSpeed;
  const Failure bad = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, 2048), Failure{},
      [&](const auto& r, Failure failure) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const Rec4 v = mV[i];
          const Eigen::Vector3d vd(v.x, v.y, v.z);
          mX[i] += dt * vd;
          if (i >= failure.index) continue;
          const double speed = vd.norm();
          if (!vd.allFinite() || !(speed <= maxSpeed)) {
            failure.index = i;
            failure.quantity = "velocity";
            failure.components = Dim;
            if (vd.allFinite())
              failure.reason = "exceeds max(100 sqrt(2 g H + v0^2), 100 m/s) (blow-up)";
            for (int d = 0; d < Dim; ++d)
              failure.value[d] = vd[d];
          } else if (!mX[i].allFinite()) {
            failure.index = i;
            failure.quantity = "position";
            failure.components = Dim;
            for (int d = 0; d < Dim; ++d)
              failure.value[d] = mX[i][d];
          }
        }
        return failure;
      },
      [](Failure a, const Failure& b) { return b.index < a.index ? b : a; });
  if (bad.quantity[0] != '\0') {
    const std::uint32_t id = mId[bad.index];
    rollBack();
    Failure f = bad;
    f.index = id;
    fail(f);
  }
  addStage("integrate", t0);

  t0 = Clock::now();
  sortFluid();
  computeFactors();
  addStage("neighbours", t0);

  t0 = Clock::now();
  const SolveResult divergence =
      mParams.dfsph.divergenceSolve ? divergenceSolve(dt) : SolveResult{};
  addStage("divergence_solve", t0);

  // Measured compression of the summation density, and the speed for the next step.
  t0 = Clock::now();
  struct Final {
    double compressionSum = 0, compressionMax = 0, vmax2 = 0;
    std::size_t badIndex = std::numeric_limits<std::size_t>::max();
  };
  const std::size_t m = fluidCount();
  const Final fin = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, m, 4096), Final{},
      [&](const auto& r, Final f) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const double c = std::max(0.0, static_cast<double>(mRho[i]) - 1.0);
          f.compressionSum += c;
          f.compressionMax = std::max(f.compressionMax, c);
          const Rec4 v = mV[i];
          const double v2 = double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z;
          if (!std::isfinite(v2) && i < f.badIndex) f.badIndex = i;
          f.vmax2 = std::max(f.vmax2, v2);
        }
        return f;
      },
      [](Final a, const Final& b) {
        a.compressionSum += b.compressionSum;
        a.compressionMax = std::max(a.compressionMax, b.compressionMax);
        a.vmax2 = std::max(a.vmax2, b.vmax2);
        a.badIndex = std::min(a.badIndex, b.badIndex);
        return a;
      });
  if (fin.badIndex != std::numeric_limits<std::size_t>::max()) {
    Failure f;
    f.index = mId[fin.badIndex];
    f.quantity = "velocity";
    f.reason = "is not finite after the divergence-free solve";
    f.components = Dim;
    const Rec4 v = mV[fin.badIndex];
    f.value[0] = v.x;
    f.value[1] = v.y;
    f.value[2] = v.z;
    rollBack();
    fail(f);
  }

  // Statistics.
  mStats.steps += 1;
  mStats.time += dt;
  mStats.lastTimeStep = dt;
  mStats.minTimeStep = mStats.steps == 1 ? dt : std::min(mStats.minTimeStep, dt);
  mStats.dfsph.density.add(density.iterations, density.averageError, density.maxResidual,
                           density.converged);
  if (mParams.dfsph.divergenceSolve) {
    mStats.dfsph.divergence.add(divergence.iterations, divergence.averageError,
                                divergence.maxResidual, divergence.converged);
  }
  const double meanCompression = m ? fin.compressionSum / static_cast<double>(m) : 0.0;
  mCompressionSum += meanCompression;
  mStats.meanDensityDeviation = mCompressionSum / static_cast<double>(mStats.steps);
  mStats.maxDensityDeviation = std::max(mStats.maxDensityDeviation, fin.compressionMax);
  mLastDt = dt;

  // Next step: CFL on the fastest particle after it gains g dt (Bender & Koschier 2017, sec. 5;
  // SPlisHSPlasH: dt = 0.4 cfl (2 r) / v_max with 2 r = dp), bounded by the maximum step, by the
  // explicit viscous limit 0.125 h^2 / nu (Morris et al. 1997), and by a cap that halves after a
  // density solve that missed its bound within the iteration limit and grows back by 25 % a
  // step while the solves converge: the step grows to what the density error allows.
  mDtCap = density.converged ? std::min(mParams.dfsph.maxTimeStep, 1.25 * mDtCap) : 0.5 * dt;
  const double vmax = std::sqrt(fin.vmax2) + mParams.gravity.head<Dim>().norm() * dt;
  double next = std::min(mParams.dfsph.maxTimeStep, mDtCap);
  if (vmax > 0.0) next = std::min(next, mParams.cfl * mDp / vmax);
  if (laminar) next = std::min(next, 0.125 * mH * mH / mParams.laminarViscosity);
  mNextDt = next;
  addStage("integrate", t0);
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::advanceTo(double t) {
  mArena.execute([&] {
    const double start = mStats.time;
    while (mStats.time < t) {
      const double remaining = t - mStats.time;
      if (remaining <= 1e-12 * std::max(1.0, std::abs(t))) break;
      stepImpl(remaining);
      if (mStats.lastTimeStep == remaining) break;
    }
    if (t > start) mStats.time = t;
  });
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::fail(const Failure& f) {
  std::ostringstream s;
  s.precision(9);
  s << "step " << (mStats.steps + 1) << ", t = " << mStats.time << " s: ";
  if (f.index == std::numeric_limits<std::size_t>::max()) {
    s << f.quantity << " " << f.reason << " (" << f.value[0] << ")";
    throw NumericalError(s.str());
  }
  s << "fluid particle " << f.index << " (creation index) " << f.quantity << " " << f.reason
    << ": ";
  if (f.components > 1) s << "(";
  for (int d = 0; d < f.components; ++d)
    s << (d ? ", " : "") << f.value[d];
  if (f.components > 1) s << ")";
  throw NumericalError(s.str());
}

template <int Dim, class Kernel>
ParticleFrame DfsphSolver<Dim, Kernel>::frame() const {
  ParticleFrame f;
  f.dimension = Dim;
  f.time = mStats.time;
  f.spacing = mDp;
  f.smoothingLength = mH;
  f.restDensity = mParams.restDensity;
  f.particleMass = mMass;
  f.container = mParams.container;
  const std::size_t n = fluidCount();
  std::vector<std::uint32_t> byId(mInitialFluid, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = 0; i < n; ++i)
    byId[mId[i]] = static_cast<std::uint32_t>(i);
  f.positions.reserve(n);
  f.velocities.reserve(n);
  f.densities.reserve(n);
  f.pressures.reserve(n);
  const double rho0 = mParams.restDensity;
  for (std::uint32_t i : byId) {
    if (i == std::numeric_limits<std::uint32_t>::max()) continue;
    Eigen::Vector3f x = mX[i].template cast<float>();
    if constexpr (Dim == 2) x[2] = 0.0f;
    f.positions.push_back(x);
    f.velocities.emplace_back(mV[i].x, mV[i].y, Dim == 3 ? mV[i].z : 0.0f);
    const double rho = mRho.size() == n ? static_cast<double>(mRho[i]) : 1.0;
    f.densities.push_back(static_cast<float>(rho0 * rho));
    // k = rho0 p / rho^2 (the pressure term of the symmetric momentum equation), so
    // p = k rho^2 / rho0 = rho0 k (rho / rho0)^2. Both solves apply their k as dt grad k over
    // the step, so the pressure of the step is the sum of the two.
    const double k = mKappa[i] + (mParams.dfsph.divergenceSolve ? mKappaV[i] : 0.0f);
    f.pressures.push_back(static_cast<float>(rho0 * k * rho * rho));
  }
  return f;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::setFluidVelocity(std::size_t index, const Eigen::Vector3d& v) {
  std::vector<std::uint32_t> byId(mInitialFluid, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = 0; i < fluidCount(); ++i)
    byId[mId[i]] = static_cast<std::uint32_t>(i);
  std::size_t seen = 0;
  for (std::uint32_t i : byId) {
    if (i == std::numeric_limits<std::uint32_t>::max()) continue;
    if (seen++ == index) {
      mV[i].x = static_cast<float>(v[0]);
      mV[i].y = static_cast<float>(v[1]);
      mV[i].z = Dim == 3 ? static_cast<float>(v[2]) : 0.0f;
      return;
    }
  }
  throw InputError("setFluidVelocity: fluid particle index " + std::to_string(index) +
                   " out of range (" + std::to_string(fluidCount()) + " fluid particles)");
}

// A checkpoint holds what the next step reads and cannot recompute: positions, velocities, both
// pressures and ids in the internal (cell-sorted) order, the viscous term (computed from the
// velocities before the divergence solve changed them), the step-size controller and the
// statistics. The neighbour lists, densities, alpha and s_i follow from the positions: restore
// re-sorts (the identity on sorted positions) and recomputes them exactly as the saving run did.
template <int Dim, class Kernel>
SolverState DfsphSolver<Dim, Kernel>::saveState() const {
  const std::size_t n = fluidCount();
  SolverState s;
  s.putScalar<std::uint32_t>("dfsph", 1);
  s.putScalar<std::uint32_t>("dimension", Dim);
  s.putScalar<std::uint64_t>("boundary_count", mBoundaryCount);
  s.putScalar<std::uint64_t>("initial_fluid", mInitialFluid);
  s.put("position", mX.empty() ? nullptr : mX[0].data(), 3 * n);
  std::vector<float> v(3 * n), visc(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    v[3 * i] = mV[i].x;
    v[3 * i + 1] = mV[i].y;
    v[3 * i + 2] = mV[i].z;
    for (int d = 0; d < 3; ++d)
      visc[3 * i + d] = mVisc[i][d];
  }
  s.put("velocity", v);
  s.put("viscosity_term", visc);
  s.put("density_pressure", mKappa);
  s.put("divergence_pressure", mKappaV);
  s.put("id", mId);
  s.putScalar<std::uint64_t>("steps", mStats.steps);
  s.putScalar<std::uint64_t>("removed_particles", mStats.removedParticles);
  s.putScalar("time", mStats.time);
  s.putScalar("last_time_step", mStats.lastTimeStep);
  s.putScalar("min_time_step", mStats.minTimeStep);
  s.putScalar("max_density_deviation", mStats.maxDensityDeviation);
  s.putScalar("mean_density_deviation", mStats.meanDensityDeviation);
  s.putScalar("compression_sum", mCompressionSum);
  s.putScalar("next_time_step", mNextDt);
  s.putScalar("time_step_cap", mDtCap);
  s.putScalar("solve_time_step", mLastDt);
  auto putSolve = [&](const std::string& name, const PressureSolveStats& st) {
    s.putScalar<std::uint64_t>(name + "_solves", st.solves);
    s.putScalar<std::uint64_t>(name + "_iterations_total", st.iterationsTotal);
    s.putScalar<std::uint64_t>(name + "_iterations_max",
                               static_cast<std::uint64_t>(st.iterationsMax));
    s.putScalar<std::uint64_t>(name + "_unconverged", st.unconverged);
    s.putScalar(name + "_error_sum", st.errorSum);
    s.putScalar(name + "_error_max", st.errorMax);
    s.putScalar(name + "_residual_max", st.residualMax);
    s.put(name + "_iteration_series",
          std::vector<std::uint32_t>(st.iterations.begin(), st.iterations.end()));
    s.put(name + "_error_series", st.errors);
  };
  putSolve("density_solve", mStats.dfsph.density);
  putSolve("divergence_solve", mStats.dfsph.divergence);
  return s;
}

template <int Dim, class Kernel>
void DfsphSolver<Dim, Kernel>::restoreState(const SolverState& s) {
  auto mismatch = [](const std::string& what) {
    throw InputError("checkpoint does not fit this scene: " + what);
  };
  if (!s.find("dfsph")) mismatch("not a DFSPH state (another solver method)");
  if (s.getScalar<std::uint32_t>("dimension") != Dim) mismatch("another dimension");
  if (s.getScalar<std::uint64_t>("boundary_count") != mBoundaryCount)
    mismatch("another boundary count (container, spacing or layers changed)");
  if (s.getScalar<std::uint64_t>("initial_fluid") != mInitialFluid)
    mismatch("another initial fluid particle count");
  const StateArray* positions = s.find("position");
  if (!positions || positions->count % 3 != 0) mismatch("no whole position array");
  const std::size_t n = positions->count / 3;
  if (n > mInitialFluid) mismatch("a particle count out of range");

  std::vector<Eigen::Vector3d> x(n);
  s.get("position", n ? x[0].data() : nullptr, 3 * n);
  std::vector<float> v(3 * n), visc(3 * n), kappa(n), kappaV(n);
  std::vector<std::uint32_t> id(n);
  s.get("velocity", v.data(), 3 * n);
  s.get("viscosity_term", visc.data(), 3 * n);
  s.get("density_pressure", kappa.data(), n);
  s.get("divergence_pressure", kappaV.data(), n);
  s.get("id", id.data(), n);
  // frame() indexes by fluid id: each must be a distinct creation index.
  std::vector<std::uint8_t> seen(mInitialFluid, 0);
  for (std::uint32_t i : id) {
    if (i >= mInitialFluid || seen[i]++) mismatch("a bad fluid particle id");
  }
  for (const Eigen::Vector3d& p : x) {
    if (mGrid.cellOf(p.data()) == NeighborGrid::kOutside) mismatch("a particle outside the domain");
  }
  PressureSolveStats solves[2];
  const char* names[2] = {"density_solve", "divergence_solve"};
  for (int k = 0; k < 2; ++k) {
    const std::string name = names[k];
    PressureSolveStats& st = solves[k];
    st.solves = s.getScalar<std::uint64_t>(name + "_solves");
    st.iterationsTotal = s.getScalar<std::uint64_t>(name + "_iterations_total");
    st.iterationsMax = static_cast<int>(s.getScalar<std::uint64_t>(name + "_iterations_max"));
    st.unconverged = s.getScalar<std::uint64_t>(name + "_unconverged");
    st.errorSum = s.getScalar<double>(name + "_error_sum");
    st.errorMax = s.getScalar<double>(name + "_error_max");
    st.residualMax = s.getScalar<double>(name + "_residual_max");
    const StateArray* series = s.find(name + "_iteration_series");
    const std::size_t count = series ? series->count : 0;
    std::vector<std::uint32_t> iterations(count);
    s.get(name + "_iteration_series", iterations.data(), count);
    st.iterations.assign(iterations.begin(), iterations.end());
    st.errors.resize(count);
    s.get(name + "_error_series", st.errors.data(), count);
  }

  mX = std::move(x);
  mV.resize(n + 1);
  mVisc.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    mV[i] = Rec4{v[3 * i], v[3 * i + 1], v[3 * i + 2], 0.0f};
    mVisc[i] = Eigen::Vector3f(visc[3 * i], visc[3 * i + 1], visc[3 * i + 2]);
  }
  mV[n] = Rec4{};
  mKappa = std::move(kappa);
  mKappaV = std::move(kappaV);
  mId = std::move(id);
  // The saved order is cell-sorted, so the sort keeps it; the factors are those of the saving
  // run after its last sort. The viscous term is the saved one (from the velocities before
  // that step's divergence solve).
  std::vector<Eigen::Vector3f> keptVisc = mVisc;
  mArena.execute([&] {
    sortFluid();
    computeFactors();
  });
  mVisc = std::move(keptVisc);
  mStats.steps = s.getScalar<std::uint64_t>("steps");
  mStats.removedParticles = s.getScalar<std::uint64_t>("removed_particles");
  mStats.time = s.getScalar<double>("time");
  mStats.lastTimeStep = s.getScalar<double>("last_time_step");
  mStats.minTimeStep = s.getScalar<double>("min_time_step");
  mStats.maxDensityDeviation = s.getScalar<double>("max_density_deviation");
  mStats.meanDensityDeviation = s.getScalar<double>("mean_density_deviation");
  mStats.fluidParticles = n;
  mStats.dfsph.density = std::move(solves[0]);
  mStats.dfsph.divergence = std::move(solves[1]);
  mCompressionSum = s.getScalar<double>("compression_sum");
  mNextDt = s.getScalar<double>("next_time_step");
  mDtCap = s.getScalar<double>("time_step_cap");
  mLastDt = s.getScalar<double>("solve_time_step");
}

template <int Dim, class Kernel>
BoundaryForce DfsphSolver<Dim, Kernel>::boundaryForce(const Box& region) const {
  // The reaction of the boundary pressure term: the fluid particle i feels
  // a_i = -(c k_i - h g . x_ib) V_b grad W_ib from wall particle b (h = 1 with the hydrostatic
  // extrapolation of thick walls), so b feels m (c k_i - h g . x_ib) V_b grad W_ib, with k the
  // pressure of both solves of the last step (each acts as dt grad k), at the current positions.
  // Computed on request: a run without wall-force probes pays nothing.
  auto inside = [&](const Rec4& b) {
    const float x[3] = {b.x, b.y, b.z};
    for (int d = 0; d < Dim; ++d) {
      if (x[d] < region.min[d] || x[d] > region.max[d]) return false;
    }
    return true;
  };
  BoundaryForce out;
  for (std::size_t b = 0; b < mBoundaryCount; ++b)
    out.particles += inside(mB[b]) ? 1 : 0;
  if (out.particles == 0) return out;
  const Kernel kernel = mKernel;
  const double s2 = mSupport * mSupport;
  const bool divergence = mParams.dfsph.divergenceSolve;
  const Eigen::Vector3d sum = tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, fluidCount(), 1024),
      Eigen::Vector3d(Eigen::Vector3d::Zero()),
      [&](const auto& r, Eigen::Vector3d f) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const double k = mKappa[i] + (divergence ? mKappaV[i] : 0.0f);
          if (k == 0.0 && !mHydro) continue;
          const Rec4 pi = mRec[i];
          mGrid.forEachNeighbourRow(mCell[i], [&](std::uint32_t first, std::uint32_t end) {
            for (std::uint32_t b = mBStart[first]; b < mBStart[end]; ++b) {
              const Rec4 pb = mB[b];
              const Eigen::Vector3d d(double(pi.x) - pb.x, double(pi.y) - pb.y,
                                      double(pi.z) - pb.z);
              const double r2 = d.squaredNorm();
              if (r2 >= s2 || !inside(pb)) continue;
              const double kb =
                  mBoundaryFactor * k - (mHydro ? mGravity.cast<double>().dot(d) : 0.0);
              f += mMass * kb * pb.w * kernel.gradientFactor(std::sqrt(r2)) * d;
            }
          });
        }
        return f;
      },
      [](Eigen::Vector3d a, const Eigen::Vector3d& b) { return Eigen::Vector3d(a + b); });
  out.force = sum;
  if constexpr (Dim == 2) out.force[2] = 0.0;
  return out;
}

template <int Dim, class Kernel>
std::size_t DfsphSolver<Dim, Kernel>::memoryBytes() const {
  std::size_t bytes = 0;
  auto add = [&](const auto& v) { bytes += v.capacity() * sizeof(v[0]); };
  add(mB);
  add(mBStart);
  for (const auto& a : mBSoA)
    add(a);
  add(mX);
  add(mV);
  add(mKappa);
  add(mKappaV);
  add(mId);
  add(mRec);
  for (const auto& a : mSoA)
    add(a);
  add(mKeys);
  add(mOrder);
  add(mFluidStart);
  add(mCell);
  add(mCursor);
  add(mRho);
  add(mAlpha);
  add(mSb);
  add(mVisc);
  add(mNeighbours);
  add(mList);
  add(mListCount);
  add(mListStart);
  add(mList16);
  add(mGradF);
  add(mStep);
  add(mDiv);
  add(mRes);
  add(mDir);
  add(mDirDensity);
  add(mDirVelocity);
  add(mActive);
  add(mSortX);
  add(mSortV);
  add(mSortF);
  add(mSortF2);
  add(mSortI);
  add(mSaveX);
  add(mSaveV);
  add(mSaveKappa);
  add(mSaveKappaV);
  add(mSaveRho);
  add(mSaveId);
  return bytes;
}

template <int Dim>
std::unique_ptr<Simulation> createFor(const SimParams& p) {
  switch (p.kernel) {
    case KernelType::CubicSpline:
      return std::make_unique<DfsphSolver<Dim, CubicSplineKernel<Dim>>>(p);
    case KernelType::Wendland:
      return std::make_unique<DfsphSolver<Dim, WendlandC2Kernel<Dim>>>(p);
    case KernelType::Gaussian:
      return std::make_unique<DfsphSolver<Dim, GaussianKernel<Dim>>>(p);
    case KernelType::Quadratic:
      return std::make_unique<DfsphSolver<Dim, QuadraticKernel<Dim>>>(p);
  }
  throw InputError("/solver/kernel: unknown kernel");
}

}  // namespace

std::unique_ptr<Simulation> createDfsphSimulation(const SimParams& params) {
  return params.dimension == 2 ? createFor<2>(params) : createFor<3>(params);
}

}  // namespace sluice::sim
