# One GoogleTest executable per file. The file name's prefix is its CTest label:
#   unit_*.cpp -> unit, validation_*.cpp -> validation, render_*.cpp -> render, cli_*.cpp -> cli,
#   stress_*.cpp -> stress.
# The folder says what it links: sim/ -> sluice::sim, surface/ -> sluice::surface,
# render/ -> sluice::render, app/ -> sluice::app (and the sluice binary for cli tests).
find_package(GTest REQUIRED)
include(GoogleTest)

set(SLUICE_TEST_DEFINITIONS
    SLUICE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SLUICE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    SLUICE_EXE="$<TARGET_FILE:sluice>")

function(sluice_add_tests folder library)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  foreach(source ${sources})
    get_filename_component(name ${source} NAME_WE)
    string(REGEX MATCH "^[a-z]+" label ${name})
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE ${library} GTest::gtest GTest::gtest_main
                                          sluice::warnings)
    target_compile_definitions(${name} PRIVATE ${SLUICE_TEST_DEFINITIONS})
    if(label STREQUAL "cli")
      add_dependencies(${name} sluice)
    endif()
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60
                         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endforeach()
endfunction()

sluice_add_tests(sim sluice::sim)
sluice_add_tests(surface sluice::surface)
sluice_add_tests(render sluice::render)
sluice_add_tests(app sluice::app)
