# One Catch2 binary; every TEST_CASE is registered with ctest by catch_discover_tests.
include(Catch)

# Mirrors the tree: test/<subsystem>/test_<concept>.cpp.
add_executable(hcp_tests
  test_main.cpp
  cli/test_cli.cpp
  core/test_atomic_file.cpp
  core/test_config.cpp
  core/test_file_lock.cpp
  core/test_metrics_writer.cpp
  core/test_numerics.cpp
  core/test_progress.cpp
  core/test_run_dir.cpp
  core/test_seeding.cpp
  core/test_settings_io.cpp
  core/test_zip_integrity.cpp
  data/test_normalizer.cpp
  data/test_pickle_reader.cpp
  data/test_sequence_sampler.cpp
  diffusion/test_affine_relabel.cpp
  diffusion/test_beta_schedule.cpp
  diffusion/test_ddim_scheduler.cpp
  diffusion/test_ddpm_scheduler.cpp
  diffusion/test_schedule_csv.cpp
  diffusion/test_sigma_schedule.cpp
  distributed/test_launch_env.cpp
  envs/test_env_registry.cpp
  envs/test_registered_envs.cpp
  eval/test_diversity.cpp
  eval/test_metrics_csv.cpp
  eval/test_results_table.cpp
  eval/test_rollout_metrics.cpp
  eval/test_rollout_runner.cpp
  models/test_bf16_weights.cpp
  models/test_conditional_unet1d.cpp
  models/test_conv1d_gemm.cpp
  models/test_conv_rule.cpp
  models/test_ema.cpp
  models/test_mish.cpp
  models/test_model_settings.cpp
  models/test_obs_encoder.cpp
  models/test_parameter_table.cpp
  support/test_skip.cpp
  switching/test_switch.cpp)
if(HCP_WITH_HDF5)
  target_sources(hcp_tests PRIVATE
    data/test_dataset_file.cpp
    data/test_d3il_import.cpp
    data/test_dp_zarr_import.cpp
    distributed/test_data_parallel.cpp
    distributed/test_process_group.cpp
    cli/test_cli_distill.cpp
    cli/test_cli_export.cpp
    experiment/test_pipeline_settings.cpp
    experiment/test_seed_runs.cpp
    experiment/test_switch_time.cpp
    experiment/test_stage_key.cpp
    experiment/test_toy_env_run.cpp
    policy/test_consistency_model.cpp
    policy/test_cuda_graph_sampler.cpp
    policy/test_obs_preprocess.cpp
    policy/test_sampler_registry.cpp
    policy/test_sampler_cuda.cpp
    policy/test_samplers.cpp
    train/test_adamw_step.cpp
    train/test_consistency_loss.cpp
    train/test_distill_trainer.cpp
    train/test_gradient_shards.cpp
    train/test_teacher_trainer.cpp
    train/test_teacher_trajectories.cpp
    exporting/test_policy_export.cpp)
  target_link_libraries(hcp_tests PRIVATE hdf5::hdf5 hcp::exporting hcp::train hcp::policy)
  target_compile_definitions(hcp_tests PRIVATE HCP_DEPLOY_POLICY_PATH="$<TARGET_FILE:deploy_policy>")
  add_dependencies(hcp_tests deploy_policy)
endif()
if(HCP_WITH_MUJOCO)
  target_sources(hcp_tests PRIVATE
    envs/avoiding/test_avoiding_env.cpp
    envs/avoiding/test_avoiding_expert.cpp
    eval/test_rollout_avoiding.cpp)
  if(HCP_WITH_HDF5)
    # The Avoiding labeller is built with the env (envs/CMakeLists.txt), so with MuJoCo.
    target_sources(hcp_tests PRIVATE envs/avoiding/test_avoiding_modes.cpp)
    target_sources(hcp_tests PRIVATE cli/test_cli_eval.cpp cli/test_cli_kill_resume.cpp
                                     cli/test_cli_numerics.cpp cli/test_cli_run.cpp
                                     cli/test_cli_seeds.cpp
                                     cli/test_cli_slurm.cpp
                                     cli/test_cli_switch_time.cpp)
  endif()
endif()
if(HCP_WITH_BOX2D)
  target_sources(hcp_tests PRIVATE envs/pusht/test_pusht_env.cpp envs/pusht/test_pusht_modes.cpp
                                  envs/pusht/test_pusht_expert.cpp envs/pusht/test_pusht_dp_data.cpp)
  if(HCP_WITH_OPENCV AND HCP_WITH_HDF5)
    target_sources(hcp_tests PRIVATE eval/test_rollout_pusht_image.cpp)
  endif()
  if(HCP_WITH_HDF5)
    target_sources(hcp_tests PRIVATE cli/test_cli_collect_replay.cpp)
  endif()
endif()
if(HCP_WITH_OPENCV)
  target_sources(hcp_tests PRIVATE task/test_image_io.cpp eval/test_line_plot.cpp)
  target_link_libraries(hcp_tests PRIVATE hcp::task opencv_core opencv_imgcodecs opencv_videoio)
endif()
target_link_libraries(hcp_tests PRIVATE PkgConfig::blosc hcp::distributed hcp::envs hcp::switching hcp::experiment hcp::bench hcp::eval hcp::models hcp::diffusion hcp::data hcp::core
                                        Catch2::Catch2 nlohmann_json::nlohmann_json)
target_include_directories(hcp_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(hcp_tests PRIVATE ${HCP_WARNINGS})
target_compile_definitions(hcp_tests PRIVATE
  HCP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HCP_CLI_PATH="$<TARGET_FILE:hcp>")
add_dependencies(hcp_tests hcp)  # the CLI tests run the real binary

# Every test file gets a torch precompiled header, so torch (and the glog CHECK macro that
# Debian's LibTorch drags in) always comes before catch.hpp, whose CHECK then wins. The tests are
# compiled without optimization (the code under test is in the optimized libraries): ~30% less
# compile time per file. A PCH is only valid for the same optimization level, so the tests have
# their own.
add_library(hcp_test_pch OBJECT ${PROJECT_SOURCE_DIR}/cmake/pch.cpp)
target_link_libraries(hcp_test_pch PUBLIC torch)
target_compile_options(hcp_test_pch PRIVATE ${HCP_WARNINGS} -O0)
target_precompile_headers(hcp_test_pch PRIVATE <torch/torch.h>)
target_compile_options(hcp_tests PRIVATE -O0)
target_precompile_headers(hcp_tests REUSE_FROM hcp_test_pch)
set_source_files_properties(test_main.cpp TARGET_DIRECTORY hcp_tests PROPERTIES
                            SKIP_PRECOMPILE_HEADERS ON SKIP_UNITY_BUILD_INCLUSION ON)
# The test files compile in batches too: at -O0 most of a file's time is instantiating the same
# torch and Catch2 templates, once per batch instead of once per file. Names local to a test file
# live in an anonymous namespace, so they must not repeat within a batch.
hcp_use_unity_build(hcp_tests)

# ctest runs one process per test file (test/<subsystem>/test_<concept>): LibTorch's start-up
# costs ~0.7 s per process, which one process per TEST_CASE paid 280 times. The cases of a file
# are selected by the tag Catch's --filenames-as-tags gives it, [#test_<concept>]; hidden cases ([.name]) stay out.
# The cases tagged [shared] read ../shared and get their own entry, <file>:shared, so a clone
# without ../shared shows those as Skipped and the rest of the file as Passed. A skipped case makes
# the process exit 77 (test/support/skip.h), which ctest reports as Skipped. -w NoTests: a filter
# that matches no case fails instead of passing with nothing run. One case alone:
# build/test/hcp_tests "<its name>", or -DHCP_TEST_PER_CASE=ON for a ctest entry per case.
option(HCP_TEST_PER_CASE "Register every TEST_CASE with ctest (one process each)" OFF)
if(HCP_TEST_PER_CASE)
  catch_discover_tests(hcp_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} EXTRA_ARGS -w NoTests
                       PROPERTIES SKIP_RETURN_CODE 77)
else()
  get_target_property(hcp_test_sources hcp_tests SOURCES)
  foreach(src IN LISTS hcp_test_sources)
    if(NOT src MATCHES "^(.*/)?test_[a-z0-9_]+\\.cpp$" OR src STREQUAL "test_main.cpp")
      continue()
    endif()
    get_filename_component(stem ${src} NAME_WE)
    string(REGEX REPLACE "\\.cpp$" "" name ${src})
    file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${src} text)
    string(REGEX MATCHALL "\n[A-Z_]*TEST_CASE[A-Z_]*\\(" cases "\n${text}")
    string(REGEX MATCHALL "\\[shared\\]\"" shared_cases "${text}")
    list(LENGTH cases n_cases)
    list(LENGTH shared_cases n_shared)
    set(filters "[#${stem}]~[.]")
    set(names ${name})
    if(n_shared EQUAL n_cases)
      set(filters "[#${stem}][shared]~[.]")
      set(names ${name}:shared)
    elseif(n_shared GREATER 0)
      set(filters "[#${stem}]~[.]~[shared]" "[#${stem}][shared]~[.]")
      list(APPEND names ${name}:shared)
    endif()
    foreach(filter IN LISTS filters)
      list(POP_FRONT names test_name)
      add_test(NAME ${test_name} COMMAND hcp_tests --filenames-as-tags ${filter} -w NoTests
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(${test_name} PROPERTIES SKIP_RETURN_CODE 77)
    endforeach()
  endforeach()
endif()

# The skip mechanism end to end: a skipping case makes the process exit 77 (ctest: Skipped), and
# under CI=true it fails instead.
add_test(NAME support/skip_probe_exits_77
         COMMAND sh -c "CI=false \"$0\" '[.skip_probe]' >/dev/null 2>&1; test $? -eq 77"
                 $<TARGET_FILE:hcp_tests>)
add_test(NAME support/skip_probe_fails_under_ci
         COMMAND sh -c "CI=true \"$0\" '[.skip_probe]' >/dev/null 2>&1; test $? -eq 1"
                 $<TARGET_FILE:hcp_tests>)

# An exported archive in Python's torch.jit.load (skipped, exit 77, where python3 has no torch).
if(HCP_WITH_HDF5)
  add_test(NAME python_torch_jit_load
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/python/run_check_export.sh $<TARGET_FILE:hcp_tests>
                   ${CMAKE_CURRENT_SOURCE_DIR}/python/check_export.py $<TARGET_FILE:hcp_ops>)
  set_tests_properties(python_torch_jit_load PROPERTIES SKIP_RETURN_CODE 77)
endif()

# The layering of docs/architecture.md (scripts/check_layers.sh) on the tree, and that check on
# small trees with an upward include and a cycle.
add_test(NAME layering COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_layers.sh)
add_test(NAME layering_self_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_check_layers.sh)
# No function in hcp/, envs/ or apps/ longer than 80 lines (scripts/function_lengths.sh lists
# the offenders, longest first).
add_test(NAME function_lengths COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/function_lengths.sh)
