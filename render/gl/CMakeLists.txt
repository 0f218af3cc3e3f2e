# sluice::render - OSMesa offscreen OpenGL, shading, PNG frames via libpng.
file(GLOB SLUICE_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sluice_render STATIC ${SLUICE_RENDER_SOURCES})
add_library(sluice::render ALIAS sluice_render)
target_include_directories(sluice_render PRIVATE ${SLUICE_OSMESA_INCLUDE_DIR})
target_link_libraries(sluice_render PUBLIC sluice::common
                                    PRIVATE ${SLUICE_OSMESA_LIBRARY} PNG::PNG TBB::tbb sluice::warnings)
