# The native backends as one CMake project: the shared `native_common` library, the Embree and
# Vulkan binaries (written to <build>/embree and <build>/vulkan, where the Python plugins look),
# and CTest running each backend's vector binary on the shared test vectors (tests/vectors/).
# scripts/setup.sh: cmake -S renderers -B build -G Ninja && cmake --build build && ctest --test-dir build
cmake_minimum_required(VERSION 3.20)
project(visreuse_native VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(OpenEXR REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/native_common/native_common.cmake)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/embree)
add_subdirectory(embree ${CMAKE_BINARY_DIR}/embree)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/vulkan)
add_subdirectory(vulkan ${CMAKE_BINARY_DIR}/vulkan)

# The vector binaries compute every case of a vector file through the backend's own code; a file
# they cannot read or run fails the test (tests/test_vectors.py compares the values with the file's).
enable_testing()
file(GLOB VISREUSE_VECTOR_FILES ${CMAKE_CURRENT_SOURCE_DIR}/../tests/vectors/*.json)
foreach(vectors ${VISREUSE_VECTOR_FILES})
  get_filename_component(name ${vectors} NAME_WE)
  add_test(NAME embree-vectors-${name} COMMAND visreuse-embree-vectors ${vectors})
  add_test(NAME vulkan-vectors-${name} COMMAND visreuse-vulkan-vectors ${vectors})
endforeach()
