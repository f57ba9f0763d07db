# The libFuzzer harnesses, a project of their own (scripts/fuzz.sh configures it with clang into
# build-fuzz/): the readers of untrusted bytes, compiled with ASan and UBSan. Only the dataset
# harness needs LibTorch and HDF5 (HCP_FUZZ_DATASET); this build takes a few minutes and never
# slows the main one.
cmake_minimum_required(VERSION 3.18)
project(hcp_fuzz LANGUAGES C CXX)  # C: FindHDF5
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(HCP_REPO ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(blosc REQUIRED IMPORTED_TARGET blosc)  # the zarr reader's codec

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
  ${HCP_REPO}/hcp/data/zarr_array.cpp
  ${CMAKE_BINARY_DIR}/generated/embedded_files.cpp)
target_include_directories(hcp_fuzz_readers PUBLIC ${HCP_REPO})
target_compile_options(hcp_fuzz_readers PUBLIC ${HCP_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(hcp_fuzz_readers PUBLIC -fsanitize=address,undefined)
target_link_libraries(hcp_fuzz_readers PUBLIC yaml-cpp nlohmann_json::nlohmann_json PkgConfig::blosc)

set(HCP_FUZZ_HARNESSES pickle d3il config zip zarr)

# The HDF5 dataset reader: its sources use ATen tensors, so it links LibTorch (not instrumented;
# only our code is) and the serial HDF5 library.
option(HCP_FUZZ_DATASET "Build the dataset harness (needs libtorch-dev and libhdf5-dev)" ON)
if(HCP_FUZZ_DATASET)
  find_package(Torch REQUIRED)
  find_package(HDF5 REQUIRED COMPONENTS C)
  add_library(hcp_fuzz_dataset STATIC
    ${HCP_REPO}/hcp/core/atomic_file.cpp
    ${HCP_REPO}/hcp/data/dataset_file.cpp
    ${HCP_REPO}/hcp/data/detail/hdf5_io.cpp)
  target_compile_options(hcp_fuzz_dataset PRIVATE -fsanitize=fuzzer-no-link)
  target_include_directories(hcp_fuzz_dataset PUBLIC ${HDF5_INCLUDE_DIRS})
  target_link_libraries(hcp_fuzz_dataset PUBLIC hcp_fuzz_readers ${TORCH_LIBRARIES} ${HDF5_C_LIBRARIES})
  add_executable(make_dataset_seeds make_dataset_seeds.cpp)
  target_link_libraries(make_dataset_seeds PRIVATE hcp_fuzz_dataset)
  list(APPEND HCP_FUZZ_HARNESSES dataset dataset_bytes)
endif()

foreach(harness ${HCP_FUZZ_HARNESSES})
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_compile_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${harness} PRIVATE hcp_fuzz_readers)
endforeach()
if(HCP_FUZZ_DATASET)
  target_link_libraries(fuzz_dataset PRIVATE hcp_fuzz_dataset)
  target_link_libraries(fuzz_dataset_bytes PRIVATE hcp_fuzz_dataset)
endif()
