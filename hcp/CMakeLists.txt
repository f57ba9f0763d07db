# The library: one target per subsystem (docs/architecture.md). Later subsystems add a folder and
# a line here.

# ---- core: config, settings, errors, device, seeding, run folders, logging, progress, files -----
set(HCP_GENERATED ${PROJECT_BINARY_DIR}/generated)
configure_file(core/version.h.in ${HCP_GENERATED}/hcp/core/version.h @ONLY)

# configs/ and experiments/ compiled into the binary (hcp/core/embedded_files.h).
file(GLOB_RECURSE HCP_EMBEDDED_YAML CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/configs/*.yaml ${PROJECT_SOURCE_DIR}/experiments/*.yaml)
add_custom_command(
  OUTPUT ${HCP_GENERATED}/embedded_files.cpp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUTPUT=${HCP_GENERATED}/embedded_files.cpp -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${HCP_EMBEDDED_YAML} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding configs/ and experiments/")

hcp_add_module(core
  SOURCES
    core/atomic_file.cpp
    core/digest.cpp
    core/config.cpp
    core/error.cpp
    core/file_lock.cpp
    core/heap.cpp
    core/logging.cpp
    core/metrics_writer.cpp
    core/progress.cpp
    core/run_dir.cpp
    core/runtime_settings.cpp
    core/settings_io.cpp
    core/settings_json.cpp
    core/text.cpp
    core/typed_sections.cpp
    core/worker_pool.cpp
    core/zip_integrity.cpp
    ${HCP_GENERATED}/embedded_files.cpp
  TORCH_SOURCES
    core/device.cpp
    core/numerics.cpp
    core/runtime.cpp
    core/seeding.cpp
    core/system_info.cpp
  DEPS torch yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${CMAKE_DL_LIBS})
target_include_directories(hcp_core PUBLIC $<BUILD_INTERFACE:${HCP_GENERATED}>)

# ---- distributed: the launch environment and the c10d process group of data-parallel training ---
hcp_add_module(distributed
  SOURCES
    distributed/launch_env.cpp
    distributed/local_launch.cpp
    distributed/process_group.cpp  # no PCH: it is compiled with HCP_WITH_GLOO / HCP_WITH_NCCL
  DEPS hcp::core torch)
if(HCP_WITH_GLOO)
  target_compile_definitions(hcp_distributed PRIVATE HCP_WITH_GLOO=1)
  target_include_directories(hcp_distributed PRIVATE ${HCP_GLOO_INCLUDE_DIR})
endif()
if(HCP_WITH_NCCL)
  target_compile_definitions(hcp_distributed PRIVATE HCP_WITH_NCCL=1)
  target_include_directories(hcp_distributed PRIVATE ${HCP_NCCL_INCLUDE_DIR})
  target_link_libraries(hcp_distributed PRIVATE ${HCP_TORCH_CUDA_TARGETS})
endif()

# ---- data: datasets, the sequence sampler, the normalizer, importers -----------------------------
set(HCP_DATA_SOURCES data/d3il_demo.cpp data/pickle_reader.cpp data/pickle_value.cpp
    data/zarr_array.cpp)
set(HCP_DATA_TORCH_SOURCES data/normalizer.cpp data/sequence_sampler.cpp)
if(HCP_WITH_HDF5)
  list(APPEND HCP_DATA_SOURCES data/dataset_summary.cpp)
  list(APPEND HCP_DATA_TORCH_SOURCES data/dataset_file.cpp data/detail/hdf5_io.cpp
       data/d3il_import.cpp data/dp_zarr_import.cpp)
endif()
hcp_add_module(data
  SOURCES ${HCP_DATA_SOURCES}
  TORCH_SOURCES ${HCP_DATA_TORCH_SOURCES}
  DEPS hcp::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::blosc
               $<$<BOOL:${HCP_WITH_HDF5}>:hdf5::hdf5>)
if(HCP_WITH_HDF5)
  target_compile_definitions(hcp_data PUBLIC HCP_WITH_HDF5=1)
endif()

# ---- ops: the UNet's kernels (skinny GEMM, im2col + BLAS, fused Mish) and their registration as
# TorchScript operators, one shared library (hcp/models/torch_ops.h) that an archive's user loads.
# Only LibTorch and these files: Python's torch.ops.load_library opens it without the rest of hcp.
# build/libhcp_ops.so, next to the program. No PCH: a shared library compiles position-independent.
add_library(hcp_ops SHARED
  models/bf16_weights.cpp
  models/conv1d_gemm.cpp
  models/conv_rule.cpp
  models/cpu_isa.cpp
  models/mish.cpp
  models/skinny_gemm.cpp
  models/torch_ops.cpp)
add_library(hcp::ops ALIAS hcp_ops)
target_include_directories(hcp_ops PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_compile_options(hcp_ops PRIVATE ${HCP_WARNINGS})
target_link_libraries(hcp_ops PUBLIC torch)
target_link_options(hcp_ops PRIVATE -Wl,--no-undefined)  # nothing of hcp may be left to resolve
set_target_properties(hcp_ops PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
hcp_use_unity_build(hcp_ops)

# ---- models: ConditionalUnet1D, observation encoders, EMA (docs/teacher.md) ----------------------
hcp_add_module(models
  SOURCES
    models/ema_settings.cpp
    models/obs_key_spec.cpp
    models/parameter_table.cpp
    models/unet_layers.cpp
  TORCH_SOURCES
    models/conditional_unet1d.cpp
    models/crop_randomizer.cpp
    models/ema.cpp
    models/obs_encoder.cpp
    models/packed_linear.cpp
    models/parameter_count.cpp
    models/resnet18_gn.cpp
    models/spatial_softmax.cpp
  DEPS hcp::core hcp::ops)

# ---- diffusion: DDPM / DDIM schedulers, alpha/sigma alignment (docs/teacher.md, docs/method.md) --
hcp_add_module(diffusion
  SOURCES
    diffusion/noise_schedule_settings.cpp
  TORCH_SOURCES
    diffusion/affine_relabel.cpp
    diffusion/apply_step.cpp
    diffusion/beta_schedule.cpp
    diffusion/ddim_scheduler.cpp
    diffusion/ddpm_scheduler.cpp
    diffusion/schedule_csv.cpp
    diffusion/sigma_schedule.cpp
  DEPS hcp::core)

# ---- policy: the sampler family (one file per type under policy/samplers/), HybridPolicy -------
file(GLOB HCP_SAMPLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/policy/samplers/*.cpp)
hcp_add_module(policy
  TORCH_SOURCES
    policy/checkpoint.cpp
    policy/consistency_model.cpp
    policy/diffusion_model.cpp
    policy/hybrid_policy.cpp
    policy/obs_preprocess.cpp
    policy/policy.cpp
    policy/policy_loader.cpp
    policy/sampler.cpp
    policy/teacher_chain.cpp
    ${HCP_SAMPLER_SOURCES}
  SOURCES
    policy/cuda_graph_sampler.cpp  # no PCH: it is compiled with HCP_WITH_CUDA
    policy/sampler_fragment.cpp
  DEPS hcp::models hcp::diffusion hcp::data hcp::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
set_source_files_properties(policy/cuda_graph_sampler.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
if(HCP_WITH_CUDA)
  set_source_files_properties(policy/cuda_graph_sampler.cpp PROPERTIES
                              COMPILE_DEFINITIONS HCP_WITH_CUDA=1)
  target_link_libraries(hcp_policy PRIVATE ${HCP_TORCH_CUDA_TARGETS})
endif()

# ---- exporting: TorchScript archives of trained policies (docs/export.md) -----------------------
hcp_add_module(exporting
  TORCH_SOURCES
    exporting/archive_check.cpp
    exporting/policy_export.cpp
    exporting/script_builder.cpp
    exporting/script_encoder.cpp
    exporting/script_unet.cpp
    exporting/scripted_policy.cpp
  DEPS hcp::policy hcp::models hcp::diffusion hcp::data hcp::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

# ---- bench: hcp bench's timing of samplers, whole networks and single layers (docs/benchmarks.md)
hcp_add_module(bench
  SOURCES
    bench/fragment_entry.cpp
  TORCH_SOURCES
    bench/layer_bench.cpp
    bench/network_bench.cpp
    bench/sampler_bench.cpp
  DEPS hcp::policy hcp::models hcp::diffusion hcp::data hcp::core)

# ---- train needs datasets (HDF5) ---------------------------------------------------------------
if(HCP_WITH_HDF5)
  hcp_add_module(train
    SOURCES
      train/distill_settings.cpp
      train/train_settings.cpp
    TORCH_SOURCES
      train/adamw_step.cpp
      train/consistency_loss.cpp
      train/data_parallel.cpp
      train/distill_trainer.cpp
      train/distill_validation.cpp
      train/gradient_shards.cpp
      train/teacher_trainer.cpp
      train/teacher_trajectories.cpp
      train/trainer_setup.cpp
      train/training_data.cpp
      train/training_loop.cpp
    DEPS hcp::policy hcp::models hcp::diffusion hcp::data hcp::distributed hcp::core)
endif()

# ---- switching: t_s* (docs/switch_time.md): mixtures, densities, the rule; the teacher's chains --
set(HCP_SWITCH_SOURCES switching/density_change.cpp switching/gaussian_mixture.cpp
                       switching/principal_component.cpp switching/selection_seeds.cpp
                       switching/switch_rule.cpp)
set(HCP_SWITCH_TORCH_SOURCES)
set(HCP_SWITCH_DEPS hcp::core)
if(HCP_WITH_HDF5)
  list(APPEND HCP_SWITCH_TORCH_SOURCES switching/chain_features.cpp)
  list(APPEND HCP_SWITCH_DEPS hcp::policy hcp::diffusion hcp::data)
endif()
hcp_add_module(switching
  SOURCES ${HCP_SWITCH_SOURCES}
  TORCH_SOURCES ${HCP_SWITCH_TORCH_SOURCES}
  DEPS ${HCP_SWITCH_DEPS})

# ---- task: the task side's interfaces (task/env.h, header-only); images and videos of envs -----
if(HCP_WITH_OPENCV)
  hcp_add_module(task
    SOURCES task/image_io.cpp
    DEPS hcp::core
    PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
  target_compile_definitions(hcp_task PUBLIC HCP_WITH_OPENCV=1)
endif()

# ---- eval: the vectorized rollout runner, metrics and figures (docs/evaluation.md) ---------------
set(HCP_EVAL_SOURCES eval/diversity.cpp eval/eval_json.cpp eval/metrics_csv.cpp eval/results_table.cpp
                     eval/rollout_metrics.cpp eval/wilson_interval.cpp
                     eval/bootstrap_interval.cpp)
if(HCP_WITH_OPENCV)
  list(APPEND HCP_EVAL_SOURCES eval/line_plot.cpp eval/rollout_figures.cpp)
endif()
# The runner calls the Policy interface (hcp/policy/policy.h).
set(HCP_EVAL_DEPS hcp::policy hcp::core nlohmann_json::nlohmann_json
                  $<$<BOOL:${HCP_WITH_OPENCV}>:hcp::task>)
hcp_add_module(eval
  SOURCES ${HCP_EVAL_SOURCES}
  TORCH_SOURCES
    eval/rollout_runner.cpp
  DEPS ${HCP_EVAL_DEPS}
  PRIVATE_DEPS $<$<BOOL:${HCP_WITH_OPENCV}>:opencv_core> $<$<BOOL:${HCP_WITH_OPENCV}>:opencv_imgproc>)

# ---- experiment: top-level settings and the stage pipeline behind `hcp run` -----------------------
# The pipeline trains, so it needs HDF5 (the train module); a core-only build has the settings.
set(HCP_EXPERIMENT_SOURCES experiment/experiment_settings.cpp experiment/pipeline_settings.cpp
                           experiment/stage_key.cpp)
set(HCP_EXPERIMENT_TORCH_SOURCES)
set(HCP_EXPERIMENT_DEPS hcp::envs hcp::switching hcp::bench hcp::policy hcp::eval hcp::data hcp::models
                        hcp::diffusion hcp::core)
if(HCP_WITH_HDF5)
  list(APPEND HCP_EXPERIMENT_SOURCES experiment/report.cpp experiment/slurm_jobs.cpp
       experiment/stage_cache.cpp experiment/training_inputs.cpp)
  list(APPEND HCP_EXPERIMENT_TORCH_SOURCES experiment/collect_demos.cpp
       experiment/evaluate_policy.cpp experiment/pipeline.cpp experiment/replay_demos.cpp
       experiment/run_digest.cpp experiment/seed_runs.cpp
       experiment/switch_time.cpp)
  list(APPEND HCP_EXPERIMENT_DEPS hcp::train hcp::distributed $<$<BOOL:${HCP_WITH_OPENCV}>:hcp::task>
       nlohmann_json::nlohmann_json)
endif()
hcp_add_module(experiment
  SOURCES ${HCP_EXPERIMENT_SOURCES}
  TORCH_SOURCES ${HCP_EXPERIMENT_TORCH_SOURCES}
  DEPS ${HCP_EXPERIMENT_DEPS})

