# The simulated tasks (DESIGN §8): one folder per env with its expert, mode labeller and renderer,
# all behind the interfaces of hcp/env/env.h and registered in env_registry.cpp. No torch here.
set(HCP_ENVS_SOURCES env_settings.cpp env_registry.cpp)
if(HCP_WITH_MUJOCO)
  list(APPEND HCP_ENVS_SOURCES
    avoiding/avoiding_env.cpp
    avoiding/avoiding_expert.cpp
    avoiding/avoiding_modes.cpp
    avoiding/avoiding_scene.cpp)
  if(HCP_WITH_OPENCV)
    list(APPEND HCP_ENVS_SOURCES avoiding/avoiding_render.cpp)
  endif()
endif()

if(HCP_WITH_BOX2D)
  list(APPEND HCP_ENVS_SOURCES
    pusht/pusht_geometry.cpp
    pusht/pusht_sim.cpp
    pusht/pusht_env.cpp
    pusht/pusht_modes.cpp
    pusht/pusht_expert.cpp)
  if(HCP_WITH_OPENCV)
    list(APPEND HCP_ENVS_SOURCES pusht/pusht_render.cpp)
  endif()
endif()

hcp_add_module(envs
  SOURCES ${HCP_ENVS_SOURCES}
  DEPS hcp::core $<$<BOOL:${HCP_WITH_OPENCV}>:hcp::env>
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(HCP_WITH_MUJOCO)
  target_link_libraries(hcp_envs PUBLIC mujoco::mujoco)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_MUJOCO=1)
endif()
if(HCP_WITH_BOX2D)
  target_link_libraries(hcp_envs PRIVATE box2d::box2d)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_BOX2D=1)
endif()
if(HCP_WITH_OPENCV)
  target_link_libraries(hcp_envs PRIVATE opencv_core opencv_imgproc)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_OPENCV=1)
endif()
