# The deployment example: one program that links only LibTorch. Built with the project, or on its
# own against any LibTorch (Debian's, a libtorch download, or Python torch's share/cmake):
#   cmake -S examples/deploy_policy -B build-deploy -DCMAKE_PREFIX_PATH=/path/to/libtorch
#   cmake --build build-deploy && build-deploy/deploy_policy policy.pt
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)  # on its own
  project(hcp_deploy_policy CXX)
  set(CMAKE_CXX_STANDARD 17)
  find_package(Torch REQUIRED)
endif()
add_executable(deploy_policy deploy_policy.cpp)
target_link_libraries(deploy_policy PRIVATE ${TORCH_LIBRARIES})
