# hcp_add_module(NAME SOURCES ... TORCH_SOURCES ... DEPS ... PRIVATE_DEPS ...):
# one static library per subsystem, aliased hcp::NAME, includes rooted at the repository.
# TORCH_SOURCES are the translation units that include <torch/torch.h>: they share one
# precompiled header (LibTorch costs ~30-40 s per translation unit on 2 cores without it).
# SOURCES compile without it, which also keeps torch from leaking into code that does not need it.

set(HCP_WARNINGS -Wall -Wextra)

add_library(hcp_pch OBJECT ${PROJECT_SOURCE_DIR}/cmake/pch.cpp)
target_link_libraries(hcp_pch PUBLIC torch)
target_compile_options(hcp_pch PRIVATE ${HCP_WARNINGS})
target_precompile_headers(hcp_pch PRIVATE <torch/torch.h>)

# Gives `target` the shared torch PCH for the given sources only (or all when none are given).
function(hcp_use_torch_pch target)
  target_precompile_headers(${target} REUSE_FROM hcp_pch)
  if(ARGN)
    get_target_property(all ${target} SOURCES)
    foreach(src IN LISTS all)
      list(FIND ARGN ${src} idx)
      if(idx EQUAL -1)
        set_source_files_properties(${src} TARGET_DIRECTORY ${target} PROPERTIES
                                    SKIP_PRECOMPILE_HEADERS ON)
      endif()
    endforeach()
  endif()
endfunction()

function(hcp_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;TORCH_SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(hcp_${name} STATIC ${ARG_SOURCES} ${ARG_TORCH_SOURCES})
  add_library(hcp::${name} ALIAS hcp_${name})
  target_include_directories(hcp_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_compile_options(hcp_${name} PRIVATE ${HCP_WARNINGS})
  target_link_libraries(hcp_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(ARG_TORCH_SOURCES)
    hcp_use_torch_pch(hcp_${name} ${ARG_TORCH_SOURCES})
  endif()
  hcp_use_unity_build(hcp_${name})
endfunction()

# HCP_UNITY_BUILD: the target's sources are compiled HCP_UNITY_BATCH_SIZE at a time, so the
# templates and inline functions of torch, fmt and json they share are instantiated and optimized
# once per batch instead of once per file.
function(hcp_use_unity_build target)
  if(HCP_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON
                                               UNITY_BUILD_BATCH_SIZE ${HCP_UNITY_BATCH_SIZE})
  endif()
endfunction()
