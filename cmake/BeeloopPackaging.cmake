# Install an exported CMake package so researchers can build plugins against
# an installed beeloop: find_package(beeloop) gives beeloop::core etc. and
# beeloop_add_plugin().
include(CMakePackageConfigHelpers)
set(BEELOOP_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/beeloop")
install(EXPORT beeloopTargets NAMESPACE beeloop:: DESTINATION "${BEELOOP_CMAKE_INSTALL_DIR}")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/beeloopConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/beeloopConfig.cmake" INSTALL_DESTINATION "${BEELOOP_CMAKE_INSTALL_DIR}")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/beeloopConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${PROJECT_BINARY_DIR}/beeloopConfig.cmake"
              "${PROJECT_BINARY_DIR}/beeloopConfigVersion.cmake"
              "${PROJECT_SOURCE_DIR}/cmake/BeeloopPlugin.cmake"
        DESTINATION "${BEELOOP_CMAKE_INSTALL_DIR}")

# What a researcher starts from, installed beside the data (docs/writing-plugins.md):
# the worked example plugin projects and the runnable configurations.
install(DIRECTORY "${PROJECT_SOURCE_DIR}/docs/examples/"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/beeloop/examples")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/configs/"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/beeloop/configs" FILES_MATCHING PATTERN "*.yaml")
