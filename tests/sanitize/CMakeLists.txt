# Sanitizer and fuzz builds of Sluice (docs/robustness.md).
#
# A project of its own, configured by scripts/test into build-asan/ and build-tsan/ with clang:
#   cmake -S tests/sanitize -B build-asan -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DSLUICE_SANITIZER=address
#   cmake -S tests/sanitize -B build-tsan -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DSLUICE_SANITIZER=thread
# The address tree compiles what handles untrusted bytes (sluice_light: the scene loader, the
# cache reader, with libFuzzer coverage) and runs its unit tests, solver_threads and the fuzzers;
# with -DSLUICE_ASAN_ALL_UNITS=ON it compiles every other library source too, once per module,
# and runs every unit test of the main suite on them. The thread tree compiles only the
# neighbour search and the solver's stage loop, the code that runs in parallel.
cmake_minimum_required(VERSION 3.25)
project(sluice_sanitize LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(SLUICE_SANITIZER "address" CACHE STRING "address (ASan + UBSan + libFuzzer) or thread (TSan)")
set_property(CACHE SLUICE_SANITIZER PROPERTY STRINGS address thread)
set(SLUICE_FUZZ_SECONDS 45 CACHE STRING "Seconds each fuzzer runs in its CTest (address only)")

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "tests/sanitize needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

# A static library's objects need not wait for the libraries it links: the modules compile in
# parallel instead of one after the other.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)

get_filename_component(SLUICE_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
include(GoogleTest)
enable_testing()

# -O1 keeps the tests fast enough and the reports exact; line tables suffice for symbolised
# stacks and cost far less than full debug info. Every sanitizer report aborts (no recovery),
# so a report fails its test.
if(SLUICE_SANITIZER STREQUAL "address")
  # The ignore list exempts one third-party header from one check (see the file).
  set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=all
               -fsanitize-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/ubsan_ignorelist.txt)
  # libFuzzer's coverage instrumentation, linked by the fuzzers only (fuzzer-no-link).
  set(library_flags ${sanitize} -fsanitize=fuzzer-no-link)
elseif(SLUICE_SANITIZER STREQUAL "thread")
  set(sanitize -fsanitize=thread)
  set(library_flags ${sanitize})
  # oneTBB's headers then announce every task hand-over (spawn, steal, join) through the ITT API,
  # which tsan_itt_bridge.cpp turns into TSan happens-before edges; without them TSan, blind to
  # the uninstrumented libtbb.so, reports every parallel loop as a race.
  add_compile_definitions(TBB_USE_PROFILING_TOOLS=2)
else()
  message(FATAL_ERROR "SLUICE_SANITIZER must be address or thread, got '${SLUICE_SANITIZER}'")
endif()
set(SLUICE_SANITIZE_OPT "-O1" CACHE STRING "Optimisation of the sanitizer trees (-O0 compiles the solver about 6x faster and runs slower)")
add_compile_options(${SLUICE_SANITIZE_OPT} -gline-tables-only -fno-omit-frame-pointer)
add_link_options(${sanitize})

configure_file(${SLUICE_ROOT}/common/version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/common/version.h @ONLY)

# The light translation units: scene loader, cache reader and what they call; the neighbour
# search. No OpenVDB, no GL, no solver instantiation.
add_library(sluice_light STATIC
            ${SLUICE_ROOT}/app/cache.cpp
            ${SLUICE_ROOT}/app/obstacle_shapes.cpp
            ${SLUICE_ROOT}/app/scene.cpp
            ${SLUICE_ROOT}/app/sha256.cpp
            ${SLUICE_ROOT}/render/surface/surface_params.cpp
            ${SLUICE_ROOT}/render/surface/tagging.cpp
            ${SLUICE_ROOT}/sim/boundary.cpp
            ${SLUICE_ROOT}/sim/neighbor_grid.cpp
            ${SLUICE_ROOT}/sim/params.cpp
            ${SLUICE_ROOT}/sim/probes.cpp)
target_include_directories(sluice_light PUBLIC ${SLUICE_ROOT} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(sluice_light PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json
                                          Threads::Threads)
target_compile_options(sluice_light PRIVATE ${library_flags} -fno-math-errno)

set(SLUICE_TEST_DEFINITIONS SLUICE_SOURCE_DIR="${SLUICE_ROOT}"
                            SLUICE_SHARED_DATA_DIR="${SLUICE_ROOT}/../shared/data")

# A tsan executable: the ITT bridge named, the suppressions and options set (tsan_support.cpp).
function(sluice_tsan_support name)
  target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tsan_support.cpp)
  target_compile_definitions(
    ${name} PRIVATE SLUICE_TSAN_ITT_BRIDGE="$<TARGET_FILE:sluice_tsan_itt_bridge>"
                    SLUICE_TSAN_SUPPRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/tsan.supp")
  add_dependencies(${name} sluice_tsan_itt_bridge)
endfunction()

# One of the main suite's unit test files, built here against the light units. The label says
# which sanitizer ran it (asan, tsan), so `ctest -L asan` picks them.
# Extra arguments go to gtest_discover_tests (e.g. TEST_FILTER).
function(sluice_sanitized_test source)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${SLUICE_ROOT}/${source})
  target_link_libraries(${name} PRIVATE sluice_light GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${sanitize})
  target_compile_definitions(${name} PRIVATE ${SLUICE_TEST_DEFINITIONS})
  if(SLUICE_SANITIZER STREQUAL "thread")
    sluice_tsan_support(${name})
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/lsan_support.cpp)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${SLUICE_LABEL} DISCOVERY_TIMEOUT 120
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} ${ARGN})
endfunction()

# The solver's stage loop on 1 and 2 threads, one kernel per dimension (see the file). Compiled
# as the main build compiles the solver (sim/CMakeLists.txt): the same AVX2 pair-loop path.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native SLUICE_HAVE_MARCH_NATIVE)
function(sluice_solver_test)
  sluice_sanitized_test(tests/sanitize/solver_threads.cpp ${ARGN})
  target_compile_options(solver_threads PRIVATE -fno-math-errno -fopenmp-simd
                                                $<$<BOOL:${SLUICE_HAVE_MARCH_NATIVE}>:-march=native>)
endfunction()

if(SLUICE_SANITIZER STREQUAL "address")
  set(SLUICE_LABEL asan)
  # On (as scripts/test, and so CI, configures it): every unit test of the main suite (label
  # unit), against the rest of the library sources compiled once per module, most at -O0 and the
  # hot ones at -O1 (docs/robustness.md: 423 s to build and 284 s to run on 2 cores). Off: only
  # the unit tests of the light units below and solver_threads, for a quick local check.
  option(SLUICE_ASAN_ALL_UNITS "Build and run every unit test under ASan + UBSan" OFF)
endif()
if(SLUICE_SANITIZER STREQUAL "address" AND NOT SLUICE_ASAN_ALL_UNITS)
  foreach(t tests/app/unit_cache.cpp tests/app/unit_scene.cpp tests/app/unit_sha256.cpp
            tests/sim/unit_kernels.cpp tests/sim/unit_integrators.cpp
            tests/sim/unit_neighbor_grid.cpp)
    sluice_sanitized_test(${t})
  endforeach()
  sluice_solver_test()
elseif(SLUICE_SANITIZER STREQUAL "address")
  # The other library sources of the main tree, one static library per module as there
  # (sim/, render/surface/, render/gl/, app/ but main.cpp; the light units are sluice_light's):
  # each translation unit costs its sanitized compile once, not once per test, and a test
  # links only the modules its folder names (tests/CMakeLists.txt).
  include(${CMAKE_CURRENT_LIST_DIR}/../../cmake/OpenVDBModulePath.cmake)
  find_package(OpenVDB REQUIRED)
  find_package(PNG REQUIRED)
  find_package(CLI11 REQUIRED)
  find_library(SLUICE_OSMESA_LIBRARY NAMES OSMesa REQUIRED)
  find_path(SLUICE_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
  set(SLUICE_PLOT_SCRIPT_FILE ${SLUICE_ROOT}/scripts/plot_probes.py)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SLUICE_PLOT_SCRIPT_FILE})
  file(READ ${SLUICE_PLOT_SCRIPT_FILE} SLUICE_PLOT_SCRIPT)
  configure_file(${SLUICE_ROOT}/app/plot_script.h.in
                 ${CMAKE_CURRENT_BINARY_DIR}/generated/app/plot_script.h @ONLY)

  # Optimisation per file (docs/robustness.md, "Every unit test under ASan + UBSan"): UBSan
  # makes clang's -O1 slow (one WCSPH kernel instantiation: 24 CPU s at -O1 unsanitized, 20 at
  # -O0 and 75 at -O1 with ASan + UBSan), and at -O0 the solver runs about 14 times slower than
  # in Release. So the modules and the test files compile at SLUICE_ASAN_MODULE_OPT, and only
  # the sources where the unit tests spend their time at SLUICE_SANITIZE_OPT.
  set(SLUICE_ASAN_MODULE_OPT "-O0" CACHE STRING "Optimisation of the modules and test files in the all-units tree")
  set(SLUICE_ASAN_HOT_SOURCES
      "sim/dfsph_solver.cpp;render/gl/sample_cull.cpp;tests/sim/unit_neighbor_grid.cpp;tests/sim/unit_kernels.cpp;tests/render/unit_sample_cull.cpp;tests/surface/unit_tagging.cpp"
      CACHE STRING "Sources (relative to the project) compiled at SLUICE_SANITIZE_OPT in the all-units tree")
  set(SLUICE_ASAN_HOT_KERNELS "CubicSpline"
      CACHE STRING "WCSPH kernels whose instantiations compile at SLUICE_SANITIZE_OPT in the all-units tree")
  get_target_property(light_sources sluice_light SOURCES)
  function(sluice_module name folder)
    file(GLOB sources CONFIGURE_DEPENDS ${SLUICE_ROOT}/${folder}/*.cpp)
    # The WCSPH instantiations are split by kernel below (wcsph_kernel.cpp).
    list(REMOVE_ITEM sources ${light_sources} ${SLUICE_ROOT}/app/main.cpp
         ${SLUICE_ROOT}/sim/wcsph_2d.cpp ${SLUICE_ROOT}/sim/wcsph_3d.cpp)
    add_library(${name} STATIC ${sources})
    target_link_libraries(${name} PUBLIC sluice_light ${ARGN})
    target_compile_options(${name} PRIVATE ${sanitize} -fno-math-errno -fopenmp-simd
                                           ${SLUICE_ASAN_MODULE_OPT})
  endfunction()
  sluice_module(asan_sim sim)
  sluice_module(asan_surface render/surface asan_sim OpenVDB::openvdb)
  sluice_module(asan_render render/gl PNG::PNG ${SLUICE_OSMESA_LIBRARY})
  target_include_directories(asan_render PRIVATE ${SLUICE_OSMESA_INCLUDE_DIR})
  sluice_module(asan_app app asan_sim asan_surface asan_render CLI11::CLI11)
  # The solver instantiations as the main build compiles them (sim/CMakeLists.txt), but one
  # translation unit per WCSPH (dimension, kernel) instead of per dimension: wcsph_factory.cpp
  # is sim/wcsph_2d.cpp and sim/wcsph_3d.cpp's dispatch, wcsph_kernel.cpp one instantiation.
  set(native $<$<BOOL:${SLUICE_HAVE_MARCH_NATIVE}>:-march=native>)
  set_source_files_properties(${SLUICE_ROOT}/sim/dfsph_solver.cpp PROPERTIES COMPILE_OPTIONS
                              "${native}")
  target_sources(asan_sim PRIVATE wcsph_factory.cpp)
  foreach(dim 2 3)
    foreach(kernel CubicSpline:CubicSplineKernel Wendland:WendlandC2Kernel
                   Gaussian:GaussianKernel Quadratic:QuadraticKernel)
      string(REPLACE ":" ";" kernel ${kernel})
      list(GET kernel 0 type)
      list(GET kernel 1 class)
      set(instance asan_wcsph_${dim}d_${type})
      add_library(${instance} OBJECT wcsph_kernel.cpp)
      target_link_libraries(${instance} PRIVATE sluice_light)
      target_compile_definitions(${instance} PRIVATE SLUICE_WCSPH_DIM=${dim}
                                                     SLUICE_WCSPH_KERNEL=${class})
      if(type IN_LIST SLUICE_ASAN_HOT_KERNELS)
        set(opt ${SLUICE_SANITIZE_OPT})
      else()
        set(opt ${SLUICE_ASAN_MODULE_OPT})
      endif()
      target_compile_options(${instance} PRIVATE ${sanitize} -fno-math-errno -fopenmp-simd
                                                 ${native} ${opt})
      target_sources(asan_sim PRIVATE $<TARGET_OBJECTS:${instance}>)
    endforeach()
  endforeach()
  # Per-source options come after the target's on the command line: the last -O wins.
  foreach(hot ${SLUICE_ASAN_HOT_SOURCES})
    set_property(SOURCE ${SLUICE_ROOT}/${hot} APPEND PROPERTY COMPILE_OPTIONS
                 ${SLUICE_SANITIZE_OPT})
  endforeach()

  # Every unit test of the main suite (tests/CMakeLists.txt: label unit = file prefix unit_).
  foreach(folder sim surface render app)
    file(GLOB unit_tests CONFIGURE_DEPENDS RELATIVE ${SLUICE_ROOT}
         ${SLUICE_ROOT}/tests/${folder}/unit_*.cpp)
    foreach(t ${unit_tests})
      sluice_sanitized_test(${t})
      get_filename_component(name ${t} NAME_WE)
      target_link_libraries(${name} PRIVATE asan_${folder})
      target_compile_options(${name} PRIVATE ${SLUICE_ASAN_MODULE_OPT})
    endforeach()
  endforeach()
  sluice_solver_test()
  # The solvers are in asan_sim already: through Simulation::create, not instantiated again.
  target_link_libraries(solver_threads PRIVATE asan_sim)
  target_compile_definitions(solver_threads PRIVATE SLUICE_SOLVER_THREADS_VIA_CREATE)
endif()
if(SLUICE_SANITIZER STREQUAL "address")
  add_subdirectory(${SLUICE_ROOT}/tests/fuzz ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
  # The UBSan ignore list's scope (see the file): oneTBB's own downcast passes, the same
  # downcast in our code is still reported.
  # And the LeakSanitizer suppression's (lsan_support.cpp): a leak of ours is still reported.
  add_executable(ubsan_scope ubsan_scope.cpp lsan_support.cpp)
  target_link_libraries(ubsan_scope PRIVATE TBB::tbb)
  target_compile_options(ubsan_scope PRIVATE ${sanitize})
  add_test(NAME ubsan_scope_tbb COMMAND ubsan_scope tbb)
  add_test(NAME ubsan_scope_own COMMAND ubsan_scope own)
  add_test(NAME lsan_scope_own COMMAND ubsan_scope leak)
  set_tests_properties(ubsan_scope_tbb ubsan_scope_own lsan_scope_own PROPERTIES LABELS asan)
  set_tests_properties(ubsan_scope_own PROPERTIES PASS_REGULAR_EXPRESSION
                       "ubsan_scope.cpp:[0-9]+:[0-9]+: runtime error: downcast of misaligned")
  set_tests_properties(lsan_scope_own PROPERTIES PASS_REGULAR_EXPRESSION
                       "LeakSanitizer: detected memory leaks")
else()
  set(SLUICE_LABEL tsan)
  # The ITT collector libtbb loads (see tsan_itt_bridge.cpp); not instrumented itself, it calls
  # the TSan runtime of the test executable that loads it.
  add_library(sluice_tsan_itt_bridge MODULE tsan_itt_bridge.cpp)
  # The neighbour search's parallel passes (counting sort, active cells, lists); the serial
  # brute-force comparisons are ASan's part (TSan runs them 5-15 times slower for nothing).
  sluice_sanitized_test(tests/sim/unit_neighbor_grid.cpp TEST_FILTER
                        "NeighborGrid.MatchesBruteForce*:NeighborGrid.CountingSort*")
  sluice_solver_test()
  # The setup must still see a race in code that oneTBB runs (see the file).
  add_executable(tsan_canary tsan_canary.cpp)
  target_link_libraries(tsan_canary PRIVATE TBB::tbb)
  target_compile_options(tsan_canary PRIVATE ${sanitize})
  sluice_tsan_support(tsan_canary)
  add_test(NAME tsan_canary COMMAND tsan_canary)
  set_tests_properties(tsan_canary PROPERTIES LABELS tsan PASS_REGULAR_EXPRESSION
                       "SUMMARY: ThreadSanitizer: data race [^ ]*tsan_canary.cpp")
endif()
