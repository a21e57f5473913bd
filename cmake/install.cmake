# `cmake --install build [--prefix P]`: the static library speclink::speclink with its public
# headers and a package config (find_package(speclink) finds its dependencies too), the PCL
# module libspeclink_pcl.so beside it (speclink/io/pcl_module.h), and the CLI.
# examples/cmake-consumer/ is a project that uses it; tests/install/consumer_test.cmake builds
# and runs it against an installed tree.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SPECLINK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/speclink)

install(TARGETS speclink_lib speclink_pcl EXPORT speclinkTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS speclink RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Every header but those private to the library (scene/json_node.h: nlohmann's headers stay in
# scene/ sources; io/pcl_module.h: the boundary between the library and its PCL module).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/speclink DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h" PATTERN "json_node.h" EXCLUDE PATTERN "pcl_module.h" EXCLUDE)
install(EXPORT speclinkTargets NAMESPACE speclink:: DESTINATION ${SPECLINK_CMAKE_DIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/speclinkConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/speclinkConfig.cmake
                              INSTALL_DESTINATION ${SPECLINK_CMAKE_DIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/speclinkConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/speclinkConfig.cmake
              ${CMAKE_BINARY_DIR}/speclinkConfigVersion.cmake
        DESTINATION ${SPECLINK_CMAKE_DIR})

# The installed tree, used by a project outside this one (not for sanitizer or fuzzing builds,
# whose instrumented library needs their link flags).
if(SPECLINK_BUILD_TESTS AND NOT SPECLINK_SANITIZE AND NOT SPECLINK_FUZZ)
  add_test(NAME install.cmake_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DGENERATOR=${CMAKE_GENERATOR} -DBUILD_TYPE=$<CONFIG>
                   -P ${PROJECT_SOURCE_DIR}/tests/install/consumer_test.cmake)
  set_tests_properties(install.cmake_consumer PROPERTIES TIMEOUT 600)
endif()
