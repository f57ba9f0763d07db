# The `hcp` program: thin, parses the command line and calls the library.
add_executable(hcp
  hcp/main.cpp
  hcp/command.cpp
  hcp/cmd_config.cpp
  hcp/cmd_version.cpp)
if(HCP_WITH_HDF5)
  target_sources(hcp PRIVATE hcp/cmd_bench.cpp hcp/cmd_collect.cpp hcp/cmd_distill.cpp
                             hcp/cmd_eval.cpp hcp/cmd_export.cpp hcp/cmd_import.cpp hcp/cmd_info.cpp
                             hcp/cmd_replay.cpp hcp/cmd_run.cpp hcp/cmd_switch_time.cpp hcp/cmd_train.cpp
                             hcp/training_run.cpp)
  target_link_libraries(hcp PRIVATE hcp::exporting hcp::train hcp::distributed hcp::policy hcp::models hcp::diffusion
                                    $<$<BOOL:${HCP_WITH_OPENCV}>:hcp::task>)
endif()
target_link_libraries(hcp PRIVATE hcp::experiment hcp::eval hcp::envs hcp::data hcp::core CLI11::CLI11
                                  nlohmann_json::nlohmann_json)
target_compile_options(hcp PRIVATE ${HCP_WARNINGS})
# The subcommands that include torch share the library's precompiled header (~8 s less each).
if(HCP_WITH_HDF5)
  hcp_use_torch_pch(hcp hcp/cmd_bench.cpp hcp/cmd_collect.cpp hcp/cmd_distill.cpp hcp/cmd_eval.cpp
                        hcp/cmd_export.cpp hcp/cmd_info.cpp hcp/cmd_replay.cpp hcp/cmd_train.cpp hcp/training_run.cpp)
endif()
hcp_use_unity_build(hcp)
# build/hcp, as README and the scripts call it.
set_target_properties(hcp PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
