# Sources shared by the native backends (Embree, Vulkan): the interchange reader, the albedo lookup, the method
# parameters, the emitter records and alias table, the EXR writer, and the job command line and record. Include this file from a
# backend's CMakeLists.txt and add ${VISREUSE_NATIVE_COMMON_SOURCES} to its executable.
set(VISREUSE_NATIVE_COMMON_DIR ${CMAKE_CURRENT_LIST_DIR})
set(VISREUSE_NATIVE_COMMON_SOURCES
  ${VISREUSE_NATIVE_COMMON_DIR}/scene_io.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/albedo.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/restir_params.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/emitters.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/exr_output.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/job_cli.cpp)
