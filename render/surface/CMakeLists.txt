# sluice::surface - particles to OpenVDB level set to mesh. The only module that sees OpenVDB,
# and only in its .cpp files (each OpenVDB translation unit costs minutes to compile).
file(GLOB SLUICE_SURFACE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sluice_surface STATIC ${SLUICE_SURFACE_SOURCES})
add_library(sluice::surface ALIAS sluice_surface)
target_link_libraries(sluice_surface PUBLIC sluice::common sluice::sim
                                     PRIVATE OpenVDB::openvdb TBB::tbb sluice::warnings)
# The reinitialisation sweeps (surface.cpp, reinitRow), the tagging's row sums (tagging.cpp,
# addRow) and the averaged raster's rows (averaged.cpp, averagedLeaf) vectorise only without
# errno and trap semantics for sqrt and compares; neither option changes a value (no
# reassociation), and the meshes are identical byte for byte with and without them.
# -ffp-contract=off keeps a*b+c unfused on targets with FMA too (GCC's default is to fuse), so
# the rows round as written.
set_source_files_properties(
  ${CMAKE_CURRENT_SOURCE_DIR}/surface.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tagging.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/averaged.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
