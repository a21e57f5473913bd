# Installs the build tree into a scratch prefix, builds examples/cmake-consumer against it with
# find_package(speclink) and runs it (its checks of normals, a connection and a file read decide
# its exit code). The scratch folder is unique and removed afterwards, pass or fail.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DGENERATOR=... -DBUILD_TYPE=... -P consumer_test.cmake
foreach(var BUILD_DIR SOURCE_DIR GENERATOR BUILD_TYPE)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "consumer_test.cmake: -D${var}=... is required")
  endif()
endforeach()

if(DEFINED ENV{TMPDIR} AND IS_DIRECTORY "$ENV{TMPDIR}")
  set(tmp "$ENV{TMPDIR}")
else()
  set(tmp "/tmp")
endif()
string(RANDOM LENGTH 12 suffix)
set(scratch "${tmp}/speclink-consumer-${suffix}")
file(MAKE_DIRECTORY "${scratch}")

macro(fail message)
  file(REMOVE_RECURSE "${scratch}")
  message(FATAL_ERROR "${message}")
endmacro()

macro(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    fail("${what} failed (${rc}):\n${out}\n${err}")
  endif()
endmacro()

set(prefix "${scratch}/prefix")
run("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f include/speclink/cloud/normals.h include/speclink/render/integrator.h
          lib/libspeclink.a lib/libspeclink_pcl.so lib/cmake/speclink/speclinkConfig.cmake
          lib/cmake/speclink/speclinkConfigVersion.cmake lib/cmake/speclink/speclinkTargets.cmake
          bin/speclink)
  if(NOT EXISTS "${prefix}/${f}")
    fail("the install has no ${f}")
  endif()
endforeach()
if(EXISTS "${prefix}/include/speclink/scene/json_node.h")
  fail("the install has scene/json_node.h, a header private to scene/")
endif()
if(EXISTS "${prefix}/include/speclink/io/pcl_module.h")
  fail("the install has io/pcl_module.h, the library's private boundary to its PCL module")
endif()

# Only the scratch prefix: no package registry, so nothing but the install can be found.
run("configuring the consumer" "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/examples/cmake-consumer"
    -B "${scratch}/build" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
    "-DCMAKE_PREFIX_PATH=${prefix}" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run("building the consumer" "${CMAKE_COMMAND}" --build "${scratch}/build")
# A program linked to speclink::speclink loads the installed PCL module when it reads a PCD file
# (the path its package config registers; the build tree's is not compiled in, and none is
# beside the consumer), and does not link it.
run("running the consumer" "${scratch}/build/consumer" "${SOURCE_DIR}/data/pcl/bun0.pcd")
message(STATUS "${out}")
set(consumer_out "${out}")
# The installed CLI loads the installed module, not the build tree's.
run("speclink --version" "${prefix}/bin/speclink" --version)
string(FIND "${out}" "PCL module: ${prefix}/lib/libspeclink_pcl.so" at)
if(at EQUAL -1)
  fail("the installed speclink did not load ${prefix}/lib/libspeclink_pcl.so:\n${out}")
endif()
set(out "${consumer_out}")
foreach(line "sphere normals: 4000 points, worst normal [0-9.]+ deg, worst curvature [0-9.]+ % \\(ok\\)"
             "mirror connection: .* \\(ok\\)" "bun0.pcd: [0-9]+ points")
  if(NOT out MATCHES "${line}")
    fail("the consumer's output has no line matching '${line}':\n${out}")
  endif()
endforeach()
file(REMOVE_RECURSE "${scratch}")
