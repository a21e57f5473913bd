file(GLOB speclink_app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_executable(speclink ${speclink_app_sources})
target_link_libraries(speclink PRIVATE speclink::speclink speclink_options nlohmann_json::nlohmann_json)
# `speclink accuracy` runs scripts/plot_accuracy.py for its plot.
target_compile_definitions(speclink PRIVATE SPECLINK_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
# mpirun -n N speclink render (render_mpi.cpp): MPI's C API, without its C++ bindings.
if(SPECLINK_HAVE_MPI)
  target_link_libraries(speclink PRIVATE MPI::MPI_C)
  target_compile_definitions(speclink PRIVATE SPECLINK_HAVE_MPI=1 OMPI_SKIP_MPICXX=1
                                              MPICH_SKIP_MPICXX=1)
else()
  target_compile_definitions(speclink PRIVATE SPECLINK_HAVE_MPI=0)
endif()
