cmake_minimum_required(VERSION 3.20)
project(visreuse_vulkan VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Vulkan REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/../native_common/native_common.cmake)

# GLSL compute shaders -> SPIR-V (Vulkan 1.2) at build time, embedded in the binary as C arrays
# (glslangValidator --vn), so the binary needs no shader files next to it.
set(SHADER_DIR ${CMAKE_CURRENT_SOURCE_DIR}/shaders)
set(SHADER_PASSES gbuffer initial temporal spatial shade reference vpl raw_rays)
file(GLOB SHADER_INCLUDES ${SHADER_DIR}/*.glsl ${SHADER_DIR}/*.h)
set(SPV_HEADERS)
# Each pass twice: <pass>_spv traverses the host BVH (any device), <pass>_rq_spv uses
# VK_KHR_ray_query (-DVR_RAY_QUERY, shaders/trace.glsl); the binary picks one at run time.
foreach(pass ${SHADER_PASSES})
  foreach(traversal bvh rq)
    if(traversal STREQUAL "rq")
      set(variant _rq)
      set(defines -DVR_RAY_QUERY)
    else()
      set(variant)
      set(defines)
    endif()
    set(out ${CMAKE_CURRENT_BINARY_DIR}/spv/${pass}${variant}.spv.h)
    add_custom_command(
      OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/spv
      COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.2 ${defines} -I${SHADER_DIR} --vn ${pass}${variant}_spv
              -o ${out} ${SHADER_DIR}/${pass}.comp
      DEPENDS ${SHADER_DIR}/${pass}.comp ${SHADER_INCLUDES}
      COMMENT "glslangValidator ${defines} ${pass}.comp"
      VERBATIM)
    list(APPEND SPV_HEADERS ${out})
    string(APPEND SPV_INCLUDE_LINES "#include \"${pass}${variant}.spv.h\"\n")
  endforeach()
endforeach()
# vectors.comp: the shared resampling test vectors through restir_common.glsl, for
# visreuse-vulkan-vectors only (not embedded in visreuse-vulkan).
set(VECTORS_SPV ${CMAKE_CURRENT_BINARY_DIR}/spv/vectors.spv.h)
add_custom_command(
  OUTPUT ${VECTORS_SPV}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/spv
  COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.2 -I${SHADER_DIR} --vn vectors_spv
          -o ${VECTORS_SPV} ${SHADER_DIR}/vectors.comp
  DEPENDS ${SHADER_DIR}/vectors.comp ${SHADER_INCLUDES}
  COMMENT "glslangValidator vectors.comp"
  VERBATIM)
set(SPV_ALL ${CMAKE_CURRENT_BINARY_DIR}/spv/shaders_spv.h)
file(WRITE ${SPV_ALL}.in "#pragma once\n#include <cstdint>\n${SPV_INCLUDE_LINES}")
configure_file(${SPV_ALL}.in ${SPV_ALL} COPYONLY)
add_custom_target(visreuse-vulkan-shaders DEPENDS ${SPV_HEADERS})

add_executable(visreuse-vulkan
  src/main.cpp
  src/vk_context.cpp
  src/bvh.cpp
  src/accel.cpp
  src/gpu_frame_loop.cpp
  src/gpu_resources.cpp
  src/gpu_upload.cpp
  src/pass_recorder.cpp
  src/gpu_submit.cpp
  src/gpu_readback.cpp
  src/job_phases.cpp
  src/pipeline_cache.cpp
  src/albedo_upload.cpp)
add_dependencies(visreuse-vulkan visreuse-vulkan-shaders)
target_include_directories(visreuse-vulkan PRIVATE ${VISREUSE_NATIVE_COMMON_DIR} ${CMAKE_CURRENT_BINARY_DIR}/spv ${SHADER_DIR})
target_compile_definitions(visreuse-vulkan PRIVATE VISREUSE_VULKAN_VERSION="${PROJECT_VERSION}")
# --version: "<PROJECT_VERSION>+src.<digest of src/, shaders/, native_common/, the method table, the CMakeLists>".
visreuse_source_digest(visreuse-vulkan SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/* ${SHADER_DIR}/*)
target_compile_options(visreuse-vulkan PRIVATE -Wall -Wextra -Wno-missing-field-initializers -O2)
target_link_libraries(visreuse-vulkan PRIVATE native_common Vulkan::Vulkan OpenEXR::OpenEXR nlohmann_json::nlohmann_json)

# visreuse-vulkan-vectors FILE.json: tests/vectors/ through the GLSL resampling code.
add_custom_target(visreuse-vulkan-vectors-shader DEPENDS ${VECTORS_SPV})
add_executable(visreuse-vulkan-vectors src/vectors_main.cpp src/vk_context.cpp src/albedo_upload.cpp)
add_dependencies(visreuse-vulkan-vectors visreuse-vulkan-vectors-shader)
target_include_directories(visreuse-vulkan-vectors PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/spv ${VISREUSE_NATIVE_COMMON_DIR} ${SHADER_DIR})
target_compile_options(visreuse-vulkan-vectors PRIVATE -Wall -Wextra -Wno-missing-field-initializers -O2)
target_link_libraries(visreuse-vulkan-vectors PRIVATE native_common Vulkan::Vulkan nlohmann_json::nlohmann_json)
