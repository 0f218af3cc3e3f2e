# sluice::sim - the SPH solver. Eigen and oneTBB only: no OpenVDB, GL or file formats here.
file(GLOB SLUICE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sluice_sim STATIC ${SLUICE_SIM_SOURCES})
add_library(sluice::sim ALIAS sluice_sim)
target_link_libraries(sluice_sim PUBLIC sluice::common Eigen3::Eigen TBB::tbb
                                 PRIVATE sluice::warnings)
# No errno from sqrt() in the pair loops (lets it inline to one instruction); "omp simd" (no
# OpenMP runtime) lets the pair loop's reductions vectorise. NaN semantics stay (no -ffast-math),
# since the solver checks for non-finite state.
target_compile_options(sluice_sim PRIVATE -fno-math-errno -fopenmp-simd)

# The pair loops gather neighbour records: without AVX2/AVX-512 gathers they run about 3-4 times
# slower. Sluice is built where it runs, so the translation units that instantiate the solver
# (one per dimension) are compiled for the build machine's CPU. Turn off for a portable binary.
# -ffp-contract=off keeps a*b+c unfused whatever the CPU offers: with GCC's default (fuse where
# the target has FMA) the arithmetic depended on the build machine, and on an AMD EPYC the 2D
# violent impact at 10 m/s (tests/sim/stress_impact.cpp) put 52 particles through the wall (0
# unfused, as on the Intel Xeon the tests were first run on).
option(SLUICE_NATIVE_ARCH "Compile the SPH pair loops for the build machine's CPU" ON)
if(SLUICE_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native SLUICE_HAVE_MARCH_NATIVE)
  if(SLUICE_HAVE_MARCH_NATIVE)
    set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/wcsph_2d.cpp
                                ${CMAKE_CURRENT_SOURCE_DIR}/wcsph_3d.cpp
                                ${CMAKE_CURRENT_SOURCE_DIR}/dfsph_solver.cpp PROPERTIES
                                COMPILE_OPTIONS "-march=native;-ffp-contract=off")
  endif()
endif()
