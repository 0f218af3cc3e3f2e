cmake_minimum_required(VERSION 3.25)
project(sluice VERSION 0.1.0 DESCRIPTION "Headless SPH fluid simulation to rendered frames"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SLUICE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SLUICE_BUILD_BENCH "Build the benchmarks in bench/" ON)

include(${CMAKE_CURRENT_LIST_DIR}/cmake/OpenVDBModulePath.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenVDB REQUIRED)
find_library(SLUICE_OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_path(SLUICE_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
find_package(Threads REQUIRED)

# Warnings for our own code only.
add_library(sluice_warnings INTERFACE)
target_compile_options(sluice_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                 -Wno-unused-parameter)
add_library(sluice::warnings ALIAS sluice_warnings)

# Header-only pieces shared by every module: error types and version.
configure_file(common/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/common/version.h @ONLY)
add_library(sluice_common INTERFACE)
target_include_directories(sluice_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}
                                                   ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(sluice_common INTERFACE Eigen3::Eigen)
add_library(sluice::common ALIAS sluice_common)

add_subdirectory(sim)
add_subdirectory(render/surface)
add_subdirectory(render/gl)
add_subdirectory(app)

if(SLUICE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SLUICE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
