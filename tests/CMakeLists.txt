# One GoogleTest executable per file. The file name's prefix is its CTest label:
#   unit_*.cpp -> unit, validation_*.cpp -> validation, render_*.cpp -> render, cli_*.cpp -> cli,
#   stress_*.cpp -> stress.
# The folder says what it links: sim/ -> sluice::sim, surface/ -> sluice::surface,
# render/ -> sluice::render, app/ -> sluice::app (and the sluice binary for cli tests).
find_package(GTest REQUIRED)
include(GoogleTest)

# Debian's VTK (python3-vtk9) reads the particle exports back in cli_probes. python3 on PATH
# may be another installation without it, so Debian's own interpreter is tried too.
set(SLUICE_VTK_PYTHON "")
foreach(candidate python3 /usr/bin/python3)
  execute_process(COMMAND ${candidate} -c "import vtkmodules.vtkIOXML" RESULT_VARIABLE status
                  OUTPUT_QUIET ERROR_QUIET)
  if(status EQUAL 0)
    set(SLUICE_VTK_PYTHON ${candidate})
    break()
  endif()
endforeach()
if(NOT SLUICE_VTK_PYTHON)
  message(WARNING "no python3 with VTK (python3-vtk9): cli_probes' VTK readback will fail; "
                  "run scripts/install-deps")
endif()

set(SLUICE_TEST_DEFINITIONS
    SLUICE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SLUICE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    SLUICE_EXE="$<TARGET_FILE:sluice>"
    SLUICE_VTK_PYTHON="${SLUICE_VTK_PYTHON}")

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
