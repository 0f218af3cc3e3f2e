# sluice::app - scene loading, stage planning, output folder, run.json; and the sluice CLI.
file(GLOB SLUICE_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SLUICE_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(sluice_app STATIC ${SLUICE_APP_SOURCES})
add_library(sluice::app ALIAS sluice_app)
# The probe plotter is compiled in: a run plots without the source tree.
set(SLUICE_PLOT_SCRIPT_FILE ${PROJECT_SOURCE_DIR}/scripts/plot_probes.py)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SLUICE_PLOT_SCRIPT_FILE})
file(READ ${SLUICE_PLOT_SCRIPT_FILE} SLUICE_PLOT_SCRIPT)
configure_file(plot_script.h.in ${PROJECT_BINARY_DIR}/generated/app/plot_script.h @ONLY)
target_link_libraries(sluice_app PUBLIC sluice::common sluice::sim sluice::surface sluice::render
                                        nlohmann_json::nlohmann_json CLI11::CLI11
                                 PRIVATE TBB::tbb sluice::warnings)

add_executable(sluice main.cpp)
target_link_libraries(sluice PRIVATE sluice::app sluice::warnings)
set_target_properties(sluice PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# GCC 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC bug
# 105329); silence only that one, only here.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(sluice_app PRIVATE -Wno-restrict)
endif()
