# Finds every dependency and fails early with one line naming the package to install.
# Required for a core build: LibTorch, yaml-cpp, spdlog (fmt comes with it), CLI11 (header-only).
# Optional parts sit behind HCP_WITH_* so that a core build configures where they are missing.

macro(hcp_require_package name debian)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "hcp: ${name} not found: install the Debian package '${debian}' "
                        "(scripts/setup.sh does), or point CMAKE_PREFIX_PATH at it.")
  endif()
endmacro()

# LibTorch: Debian's CPU build, or any libtorch / Python torch share/cmake via CMAKE_PREFIX_PATH.
hcp_require_package(Torch libtorch-dev)
hcp_require_package(yaml-cpp libyaml-cpp-dev)
hcp_require_package(spdlog libspdlog-dev)
hcp_require_package(CLI11 libcli11-dev)
hcp_require_package(nlohmann_json nlohmann-json3-dev)
# Blosc (with zstd), the codec of zarr arrays (hcp import zarr, hcp/data/zarr_array.h).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(blosc QUIET IMPORTED_TARGET blosc)
endif()
if(NOT TARGET PkgConfig::blosc)
  message(FATAL_ERROR "hcp: blosc not found: install the Debian package 'libblosc-dev' "
                      "(scripts/setup.sh does), or point PKG_CONFIG_PATH at it.")
endif()

# CUDA: a LibTorch built with it defines the torch_cuda target (Python torch's CUDA wheels, a
# CUDA libtorch). Then the sampler loop can be captured as a CUDA graph (cuda_graph_sampler.h).
set(HCP_WITH_CUDA OFF)
set(HCP_TORCH_CUDA_TARGETS "")
if(TARGET torch_cuda)
  set(HCP_WITH_CUDA ON)
  foreach(t torch_cuda c10_cuda)
    if(TARGET ${t})
      list(APPEND HCP_TORCH_CUDA_TARGETS ${t})
    endif()
  endforeach()
endif()

# c10d's Gloo backend, for data-parallel training (docs/distributed.md): LibTorch built with it
# (its torch_cpu target defines USE_C10D_GLOO) and the Gloo headers its c10d headers include
# (Debian: libgloo-dev, which libtorch-dev does not pull in). Without it one process still trains.
set(HCP_WITH_GLOO OFF)
option(HCP_GLOO "Use c10d's Gloo backend where LibTorch has it (OFF: one process only)" ON)
if(HCP_GLOO AND TARGET torch_cpu)
  get_target_property(HCP_TORCH_DEFINITIONS torch_cpu INTERFACE_COMPILE_DEFINITIONS)
  find_path(HCP_GLOO_INCLUDE_DIR gloo/context.h)
  if("USE_C10D_GLOO" IN_LIST HCP_TORCH_DEFINITIONS AND HCP_GLOO_INCLUDE_DIR)
    set(HCP_WITH_GLOO ON)
  endif()
endif()
if(NOT HCP_WITH_GLOO AND HCP_GLOO)
  message(STATUS "hcp: no c10d Gloo (install libgloo-dev): data-parallel training on CPUs is off")
endif()

# c10d's NCCL backend, for data-parallel training on CUDA GPUs: a CUDA LibTorch built with it
# (torch_cuda defines USE_C10D_NCCL) and nccl.h, which its c10d headers include (the CUDA
# toolkit's, NCCL_INCLUDE_DIR, or -DHCP_NCCL_INCLUDE_DIR= e.g. Python's nvidia/nccl/include).
set(HCP_WITH_NCCL OFF)
if(HCP_WITH_CUDA)
  get_target_property(HCP_TORCH_CUDA_DEFINITIONS torch_cuda INTERFACE_COMPILE_DEFINITIONS)
  find_path(HCP_NCCL_INCLUDE_DIR nccl.h HINTS ${CUDAToolkit_INCLUDE_DIRS} ENV NCCL_INCLUDE_DIR)
  if("USE_C10D_NCCL" IN_LIST HCP_TORCH_CUDA_DEFINITIONS AND HCP_NCCL_INCLUDE_DIR)
    set(HCP_WITH_NCCL ON)
  else()
    message(STATUS "hcp: no c10d NCCL (USE_C10D_NCCL: ${HCP_TORCH_CUDA_DEFINITIONS}; nccl.h: "
                   "${HCP_NCCL_INCLUDE_DIR}): data-parallel training on GPUs uses Gloo")
  endif()
endif()

if(HCP_WITH_HDF5)
  # FindHDF5's C component needs the C language enabled (project(... C CXX)).
  hcp_require_package(HDF5 "libhdf5-dev (or configure with -DHCP_WITH_HDF5=OFF)" COMPONENTS C)
endif()
if(HCP_WITH_MUJOCO)
  # Debian's MuJoCo CMake config names libqhull_r's include folder: libqhull-dev must be present.
  hcp_require_package(mujoco "libmujoco-dev libqhull-dev (or configure with -DHCP_WITH_MUJOCO=OFF)")
endif()
if(HCP_WITH_BOX2D)
  hcp_require_package(box2d "libbox2d-dev (or configure with -DHCP_WITH_BOX2D=OFF)")
endif()
if(HCP_WITH_OPENCV)
  hcp_require_package(OpenCV "libopencv-dev (or configure with -DHCP_WITH_OPENCV=OFF)"
                      COMPONENTS core imgproc imgcodecs videoio)
endif()
if(HCP_BUILD_TESTS)
  hcp_require_package(Catch2 catch2)
endif()
