cmake_minimum_required(VERSION 3.20)
project(visreuse_embree VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(embree 3 REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenMP REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/../native_common/native_common.cmake)

add_executable(visreuse-embree
  src/main.cpp
  src/tracer.cpp
  src/gbuffer.cpp
  src/resampling.cpp
  src/frame_loop.cpp
  src/initial_pass.cpp
  src/candidate_targets.cpp
  src/target_batch.cpp
  src/sphere_sincos.cpp
  src/temporal_pass.cpp
  src/spatial_pass.cpp
  src/shade_pass.cpp
  src/reference.cpp
  src/instant_radiosity.cpp)
target_include_directories(visreuse-embree PRIVATE ${VISREUSE_NATIVE_COMMON_DIR})
target_compile_definitions(visreuse-embree PRIVATE VISREUSE_EMBREE_VERSION="${PROJECT_VERSION}")
# --version: "<PROJECT_VERSION>+src.<digest of src/, native_common/, the method table, the CMakeLists>".
visreuse_source_digest(visreuse-embree SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
# No errno from sqrt: lets the SIMD loops use the lane instructions (results are the same IEEE values).
target_compile_options(visreuse-embree PRIVATE -Wall -Wextra -O2 -fno-math-errno)
# The lane loops select after computing (no branch); FP traps are off anyway, so let the
# compiler run both sides of a select on SIMD lanes. Value-safe: no reassociation, same roundings.
# -O3 (no value-changing flag) on the initial pass's lane loops: 1.06x on that pass, same images;
# the other passes measured no gain from it.
set_source_files_properties(src/candidate_targets.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-O3;-ffp-contract=off")
# initial_pass.cpp: -fno-trapping-math too, for the selection's lane loop (its tests and selects).
set_source_files_properties(src/initial_pass.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-O3;-ffp-contract=off")
target_link_libraries(visreuse-embree PRIVATE native_common embree OpenEXR::OpenEXR nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)

# The shared resampling test vectors (tests/vectors/) run through this backend's algebra.
add_executable(visreuse-embree-vectors src/vectors_main.cpp src/emitter_vectors.cpp src/resampling.cpp)
target_include_directories(visreuse-embree-vectors PRIVATE ${VISREUSE_NATIVE_COMMON_DIR})
target_compile_options(visreuse-embree-vectors PRIVATE -Wall -Wextra -O2)
target_link_libraries(visreuse-embree-vectors PRIVATE native_common nlohmann_json::nlohmann_json)

# sphere_sincos.cpp's lanes against EmitterSet::pointOn on every sphere-sample angle (tests/).
add_executable(visreuse-embree-lane-check src/lane_check_main.cpp src/sphere_sincos.cpp)
target_include_directories(visreuse-embree-lane-check PRIVATE ${VISREUSE_NATIVE_COMMON_DIR})
target_compile_options(visreuse-embree-lane-check PRIVATE -Wall -Wextra -O2)
target_link_libraries(visreuse-embree-lane-check PRIVATE native_common)
