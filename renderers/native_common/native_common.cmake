# Sources shared by the native backends (Embree, Vulkan): the interchange reader, the albedo lookup, the method
# parameters, the emitter records and alias table, the EXR writer, and the job command line and record, built once
# as the static library `native_common`. Include this file (after finding OpenEXR and nlohmann_json) from
# renderers/CMakeLists.txt or a backend's own, and link native_common.
set(VISREUSE_NATIVE_COMMON_DIR ${CMAKE_CURRENT_LIST_DIR})
set(VISREUSE_NATIVE_COMMON_SOURCES
  ${VISREUSE_NATIVE_COMMON_DIR}/scene_io.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/albedo.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/instances.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/restir_params.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/emitters.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/exr_output.cpp
  ${VISREUSE_NATIVE_COMMON_DIR}/job_cli.cpp)

# The method table (core/method_table.json) compiled in as a string: every native binary
# reads the methods' switches and the parameters' defaults and bounds from the same rows as the
# Python side. Editing the JSON re-runs CMake's configure step.
set(VISREUSE_METHOD_TABLE ${VISREUSE_NATIVE_COMMON_DIR}/../../core/method_table.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${VISREUSE_METHOD_TABLE})
file(READ ${VISREUSE_METHOD_TABLE} VISREUSE_METHOD_TABLE_JSON)
configure_file(${VISREUSE_NATIVE_COMMON_DIR}/method_table.h.in
               ${CMAKE_BINARY_DIR}/native_common_generated/method_table.h @ONLY)
include_directories(${CMAKE_BINARY_DIR}/native_common_generated)

# visreuse_source_digest(): each binary's --version names the digest of the sources it was built from.
include(${VISREUSE_NATIVE_COMMON_DIR}/source_digest.cmake)

if(NOT TARGET native_common)
  add_library(native_common STATIC ${VISREUSE_NATIVE_COMMON_SOURCES})
  target_include_directories(native_common PUBLIC ${VISREUSE_NATIVE_COMMON_DIR}
                             ${CMAKE_BINARY_DIR}/native_common_generated)
  target_compile_options(native_common PRIVATE -Wall -Wextra -O2)
  target_link_libraries(native_common PUBLIC OpenEXR::OpenEXR nlohmann_json::nlohmann_json)
endif()
