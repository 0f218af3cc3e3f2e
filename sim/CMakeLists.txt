# sluice::sim - the SPH solver. Eigen and oneTBB only: no OpenVDB, GL or file formats here.
file(GLOB SLUICE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sluice_sim STATIC ${SLUICE_SIM_SOURCES})
add_library(sluice::sim ALIAS sluice_sim)
target_link_libraries(sluice_sim PUBLIC sluice::common Eigen3::Eigen TBB::tbb
                                 PRIVATE sluice::warnings)
