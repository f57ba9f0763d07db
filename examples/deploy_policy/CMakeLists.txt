# The deployment example: one program that links LibTorch and hcp's kernel library (libhcp_ops.so,
# the operators of an hcp_ops archive; nothing else of hcp). Built with the project, or on its own
# against any LibTorch (Debian's, a libtorch download, or Python torch's share/cmake) and the
# libhcp_ops.so built against that same LibTorch:
#   cmake -S examples/deploy_policy -B build-deploy -DCMAKE_PREFIX_PATH=/path/to/libtorch \
#         -DHCP_OPS_LIBRARY=/path/to/build/libhcp_ops.so
#   cmake --build build-deploy && build-deploy/deploy_policy policy.pt
# Without HCP_OPS_LIBRARY it runs only archives exported with `hcp export --kernels aten`.
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)  # on its own
  project(hcp_deploy_policy CXX)
  set(CMAKE_CXX_STANDARD 17)
  find_package(Torch REQUIRED)
  set(HCP_OPS_LIBRARY "" CACHE FILEPATH "libhcp_ops.so, for archives of kind hcp_ops")
elseif(NOT HCP_OPS_LIBRARY)
  set(HCP_OPS_LIBRARY hcp_ops)  # the project's own target
endif()
add_executable(deploy_policy deploy_policy.cpp)
target_link_libraries(deploy_policy PRIVATE ${TORCH_LIBRARIES})
if(HCP_OPS_LIBRARY)
  # The program calls nothing of the library by name: the operators register when it is loaded,
  # so it must stay a dependency although no symbol is used.
  target_link_libraries(deploy_policy PRIVATE -Wl,--no-as-needed ${HCP_OPS_LIBRARY} -Wl,--as-needed)
endif()
