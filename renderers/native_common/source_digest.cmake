# visreuse_source_digest(TARGET SOURCES pattern...): TARGET's sources digest, compiled into TARGET as
# vr::sourceDigest() (source_digest.h), which the binary's --version prints ("0.1.0+src.<digest> (...)").
# The batch's cache key holds that version (pipeline/batch/jobs.py: job_key), so a rebuild from changed
# sources gets new keys instead of reusing renders of the old code.
#
# The sources: the files matching SOURCES (the backend's src/ and shaders), all of renderers/native_common/
# (its code and these CMake scripts), core/method_table.json (compiled in), renderers/CMakeLists.txt and the
# calling CMakeLists.txt (flags). The list is globbed at configure time (CONFIGURE_DEPENDS: a new file
# re-runs the configure) and written, sorted, to <build dir>/source_digest/TARGET/sources.txt: its first line
# the repository root, then one path relative to it per line. A custom command that depends on every listed
# file runs write_source_digest.cmake on an incremental build whenever one of them changes; that rewrites
# the generated source_digest.cpp only when the digest changed, so an unchanged digest recompiles nothing.
include_guard(GLOBAL)
set(VISREUSE_SOURCE_DIGEST_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/write_source_digest.cmake)
get_filename_component(VISREUSE_REPO_ROOT ${CMAKE_CURRENT_LIST_DIR}/../.. ABSOLUTE)

function(visreuse_source_digest target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES")
  file(GLOB files LIST_DIRECTORIES false CONFIGURE_DEPENDS ${arg_SOURCES}
       ${VISREUSE_REPO_ROOT}/renderers/native_common/*
       ${VISREUSE_REPO_ROOT}/core/method_table.json
       ${VISREUSE_REPO_ROOT}/renderers/CMakeLists.txt)
  list(APPEND files ${CMAKE_CURRENT_LIST_FILE})
  set(relative)
  foreach(file IN LISTS files)
    file(RELATIVE_PATH rel ${VISREUSE_REPO_ROOT} ${file})
    list(APPEND relative ${rel})
  endforeach()
  list(REMOVE_DUPLICATES relative)
  list(SORT relative)
  set(absolute)
  foreach(rel IN LISTS relative)
    list(APPEND absolute ${VISREUSE_REPO_ROOT}/${rel})
  endforeach()

  set(dir ${CMAKE_CURRENT_BINARY_DIR}/source_digest/${target})
  list(JOIN relative "\n" lines)
  file(CONFIGURE OUTPUT ${dir}/sources.txt CONTENT "${VISREUSE_REPO_ROOT}\n${lines}\n" @ONLY)
  add_custom_command(
    OUTPUT ${dir}/digest.stamp
    BYPRODUCTS ${dir}/source_digest.cpp
    COMMAND ${CMAKE_COMMAND} -DMANIFEST=${dir}/sources.txt -DOUTPUT=${dir}/source_digest.cpp
            -P ${VISREUSE_SOURCE_DIGEST_SCRIPT}
    COMMAND ${CMAKE_COMMAND} -E touch ${dir}/digest.stamp
    DEPENDS ${absolute} ${dir}/sources.txt
    COMMENT "Source digest of ${target}"
    VERBATIM)
  add_custom_target(${target}-source-digest DEPENDS ${dir}/digest.stamp)
  add_dependencies(${target} ${target}-source-digest)
  target_sources(${target} PRIVATE ${dir}/source_digest.cpp)
  target_include_directories(${target} PRIVATE ${VISREUSE_REPO_ROOT}/renderers/native_common)
endfunction()
