# speclink view's server and JSON API (apps/speclink/view/): a library of their own, so that the
# tests link the API's request parsing. The page's files (view/www/) are embedded at build time;
# three.js is Debian's libjs-three, read from its install folder when the server starts.
find_path(SPECLINK_THREE_DIR build/three.module.js PATHS /usr/share/javascript/three
          DOC "three.js (Debian: libjs-three), served by speclink view")
if(NOT SPECLINK_THREE_DIR)
  set(SPECLINK_THREE_DIR /usr/share/javascript/three)
  message(STATUS "speclink view: three.js not found (Debian: libjs-three); the command will say so")
endif()
# cpp-httplib as Debian builds it: a shared library, whose header needs the same definitions
# (TLS, zlib, brotli support) as its build, which its pkg-config file gives.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SPECLINK_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
set(view_dir ${CMAKE_CURRENT_SOURCE_DIR}/speclink/view)
file(GLOB view_www CONFIGURE_DEPENDS ${view_dir}/www/*)
list(SORT view_www)
string(REPLACE ";" "|" view_www_arg "${view_www}")  # one argument, split by embed.cmake
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp
          "-DFILES=${view_www_arg}" -P ${view_dir}/embed.cmake
  DEPENDS ${view_www} ${view_dir}/embed.cmake
  COMMENT "Embedding speclink view's page" VERBATIM)
add_library(speclink_view STATIC ${view_dir}/api.cpp ${view_dir}/server.cpp
                                 ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp)
target_include_directories(speclink_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/speclink)
target_link_libraries(speclink_view PUBLIC speclink::speclink
                      PRIVATE speclink_options nlohmann_json::nlohmann_json PkgConfig::SPECLINK_HTTPLIB
                              Threads::Threads)

file(GLOB speclink_app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_executable(speclink ${speclink_app_sources})
target_link_libraries(speclink PRIVATE speclink::speclink speclink_view speclink_options
                                       nlohmann_json::nlohmann_json Threads::Threads)
# `speclink accuracy` runs scripts/plot_accuracy.py for its plot.
target_compile_definitions(speclink PRIVATE SPECLINK_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts"
                                            SPECLINK_THREE_DIR="${SPECLINK_THREE_DIR}")
# mpirun -n N speclink render (render_mpi.cpp): MPI's C API, without its C++ bindings.
if(SPECLINK_HAVE_MPI)
  target_link_libraries(speclink PRIVATE MPI::MPI_C)
  target_compile_definitions(speclink PRIVATE SPECLINK_HAVE_MPI=1 OMPI_SKIP_MPICXX=1
                                              MPICH_SKIP_MPICXX=1)
else()
  target_compile_definitions(speclink PRIVATE SPECLINK_HAVE_MPI=0)
endif()
