# The libFuzzer harnesses, a project of their own (scripts/fuzz.sh configures it with clang into
# build-fuzz/): the readers of untrusted bytes, compiled with ASan and UBSan. They need neither
# LibTorch nor HDF5, so this build takes a minute and never slows the main one.
cmake_minimum_required(VERSION 3.18)
project(hcp_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(HCP_REPO ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

find_package(yaml-cpp REQUIRED)

# configs/ and experiments/ embedded, as in the main build (a config's defaults: list reads them).
file(GLOB_RECURSE HCP_EMBEDDED_YAML CONFIGURE_DEPENDS ${HCP_REPO}/configs/*.yaml
     ${HCP_REPO}/experiments/*.yaml)
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/generated/embedded_files.cpp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${HCP_REPO}
          -DOUTPUT=${CMAKE_BINARY_DIR}/generated/embedded_files.cpp -P ${HCP_REPO}/cmake/EmbedFiles.cmake
  DEPENDS ${HCP_EMBEDDED_YAML} ${HCP_REPO}/cmake/EmbedFiles.cmake)

set(HCP_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined
                   -fno-sanitize-recover=undefined)
add_library(hcp_fuzz_readers STATIC
  ${HCP_REPO}/hcp/core/config.cpp
  ${HCP_REPO}/hcp/core/error.cpp
  ${HCP_REPO}/hcp/core/text.cpp
  ${HCP_REPO}/hcp/core/zip_integrity.cpp
  ${HCP_REPO}/hcp/data/d3il_demo.cpp
  ${HCP_REPO}/hcp/data/pickle_reader.cpp
  ${HCP_REPO}/hcp/data/pickle_value.cpp
  ${CMAKE_BINARY_DIR}/generated/embedded_files.cpp)
target_include_directories(hcp_fuzz_readers PUBLIC ${HCP_REPO})
target_compile_options(hcp_fuzz_readers PUBLIC ${HCP_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(hcp_fuzz_readers PUBLIC -fsanitize=address,undefined)
target_link_libraries(hcp_fuzz_readers PUBLIC yaml-cpp)

foreach(harness pickle d3il config zip)
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_compile_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${harness} PRIVATE hcp_fuzz_readers)
endforeach()
