# Debian installs OpenVDB's FindOpenVDB.cmake in its multiarch cmake folder, not on the default
# module path. Included by the top-level CMakeLists.txt and by the sanitizer project in
# tests/sanitize/, which is a CMake project of its own and cannot inherit the setting.
find_path(SLUICE_OPENVDB_MODULE_DIR FindOpenVDB.cmake
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/lib/cmake/OpenVDB
                /usr/local/lib/cmake/OpenVDB)
if(SLUICE_OPENVDB_MODULE_DIR)
  list(APPEND CMAKE_MODULE_PATH ${SLUICE_OPENVDB_MODULE_DIR})
endif()
