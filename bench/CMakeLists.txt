# Benchmarks: their own targets, never part of the test suite. See docs/benchmarks.md.
file(GLOB SLUICE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${SLUICE_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE sluice::app sluice::warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  # Generated inputs (bench_surface's simulated dam-break frames) stay in the build directory.
  target_compile_definitions(${name} PRIVATE SLUICE_BENCH_CACHE_DIR="${PROJECT_BINARY_DIR}/bench_cache")
endforeach()
