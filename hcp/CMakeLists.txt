# The library: one target per subsystem (DESIGN §2). Later subsystems add a folder and a line here.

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
    core/config.cpp
    core/error.cpp
    core/logging.cpp
    core/metrics_writer.cpp
    core/progress.cpp
    core/run_dir.cpp
    core/runtime_settings.cpp
    core/settings_io.cpp
    core/text.cpp
    ${HCP_GENERATED}/embedded_files.cpp
  TORCH_SOURCES
    core/device.cpp
    core/runtime.cpp
    core/seeding.cpp
    core/system_info.cpp
  DEPS torch yaml-cpp spdlog::spdlog
  PRIVATE_DEPS ${CMAKE_DL_LIBS})
target_include_directories(hcp_core PUBLIC $<BUILD_INTERFACE:${HCP_GENERATED}>)

# ---- experiment: top-level settings and the stage pipeline behind `hcp run` -----------------------
hcp_add_module(experiment
  SOURCES
    experiment/experiment_settings.cpp
  TORCH_SOURCES
    experiment/pipeline.cpp
    experiment/system_check.cpp
  DEPS hcp::core)
