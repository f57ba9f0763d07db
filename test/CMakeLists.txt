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
  core/test_settings_io.cpp)
target_link_libraries(hcp_tests PRIVATE hcp::experiment hcp::core Catch2::Catch2)
target_include_directories(hcp_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(hcp_tests PRIVATE ${HCP_WARNINGS})
target_compile_definitions(hcp_tests PRIVATE
  HCP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HCP_CLI_PATH="$<TARGET_FILE:hcp>")
add_dependencies(hcp_tests hcp)  # the CLI tests run the real binary
set_source_files_properties(test_main.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

catch_discover_tests(hcp_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
