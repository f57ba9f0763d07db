# One Catch2 binary; every TEST_CASE is registered with ctest by catch_discover_tests.
include(Catch)

# Mirrors the tree: test/<subsystem>/test_<concept>.cpp.
add_executable(hcp_tests
  test_main.cpp
  cli/test_cli.cpp
  core/test_atomic_file.cpp
  core/test_config.cpp
  core/test_metrics_writer.cpp
  core/test_progress.cpp
  core/test_run_dir.cpp
  core/test_seeding.cpp
  core/test_settings_io.cpp
  data/test_normalizer.cpp
  data/test_pickle_reader.cpp
  data/test_sequence_sampler.cpp)
if(HCP_WITH_HDF5)
  target_sources(hcp_tests PRIVATE data/test_dataset_file.cpp data/test_d3il_import.cpp)
  target_link_libraries(hcp_tests PRIVATE hdf5::hdf5)
endif()
target_link_libraries(hcp_tests PRIVATE hcp::experiment hcp::data hcp::core Catch2::Catch2
                                        nlohmann_json::nlohmann_json)
target_include_directories(hcp_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(hcp_tests PRIVATE ${HCP_WARNINGS})
target_compile_definitions(hcp_tests PRIVATE
  HCP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HCP_CLI_PATH="$<TARGET_FILE:hcp>")
add_dependencies(hcp_tests hcp)  # the CLI tests run the real binary
# Test files that include torch share the library's precompiled header.
hcp_use_torch_pch(hcp_tests core/test_seeding.cpp data/test_normalizer.cpp
                  data/test_sequence_sampler.cpp data/test_dataset_file.cpp data/test_d3il_import.cpp)

catch_discover_tests(hcp_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
