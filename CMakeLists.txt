cmake_minimum_required(VERSION 3.18)
# C is needed by FindHDF5's C component.
project(hcp VERSION 0.1.0 DESCRIPTION "Hybrid Consistency Policy research framework" LANGUAGES C CXX)

# ---- Options (top level only) --------------------------------------------------------------------
option(HCP_WITH_MUJOCO "Build the MuJoCo environments (envs/avoiding)" ON)
option(HCP_WITH_BOX2D "Build the Box2D environments (envs/pusht)" ON)
option(HCP_WITH_OPENCV "Build rendering, figures and video (OpenCV)" ON)
option(HCP_WITH_HDF5 "Build HDF5 dataset files, `hcp import` and `hcp info dataset`" ON)
option(HCP_BUILD_TESTS "Build the Catch2 test suite" ${PROJECT_IS_TOP_LEVEL})
option(HCP_UNITY_BUILD "Compile each library's sources in batches (a clean build in about half the
time; OFF for short edit-compile loops)" ON)
set(HCP_UNITY_BATCH_SIZE 8 CACHE STRING "Sources per batch of a unity build")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ccache when present and no launcher is set: a clean rebuild of unchanged sources is a cache hit.
# The torch PCH needs the sloppiness below for ccache to cache the translation units that use it.
find_program(HCP_CCACHE ccache)
if(HCP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${HCP_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# ---- Dependencies (Debian bookworm packages, installed by scripts/setup.sh) ----------------------
include(cmake/HcpDependencies.cmake)

# ---- Targets --------------------------------------------------------------------------------------
include(cmake/HcpTarget.cmake)
add_subdirectory(hcp hcp-lib)  # build/hcp is the program
add_subdirectory(envs)
add_subdirectory(apps)
if(HCP_WITH_HDF5)
  add_subdirectory(examples/deploy_policy)  # links only LibTorch: loads what `hcp export` writes
endif()

if(HCP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()

message(STATUS "hcp ${PROJECT_VERSION}: LibTorch ${Torch_VERSION}, MuJoCo=${HCP_WITH_MUJOCO} "
               "Box2D=${HCP_WITH_BOX2D} OpenCV=${HCP_WITH_OPENCV} HDF5=${HCP_WITH_HDF5} Gloo=${HCP_WITH_GLOO} CUDA=${HCP_WITH_CUDA} NCCL=${HCP_WITH_NCCL} "
               "tests=${HCP_BUILD_TESTS}")
