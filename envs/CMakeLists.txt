# The simulated tasks (docs/envs_avoiding.md, docs/envs_pusht.md): one folder per env with its
# expert, mode labeller, renderer and registration, all behind the interfaces of hcp/task/env.h.
# No torch here. An env's register_<name>.cpp is compiled in every build: without the env's
# library it registers what the env needs (env_registry.h). The rest of its folder is one block
# below, with that library.
hcp_add_module(envs
  SOURCES
    env_settings.cpp
    env_registry.cpp
    avoiding/register_avoiding.cpp
    pusht/register_pusht.cpp
  DEPS hcp::core $<$<BOOL:${HCP_WITH_OPENCV}>:hcp::task>
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(HCP_WITH_OPENCV)
  target_link_libraries(hcp_envs PRIVATE opencv_core opencv_imgproc)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_OPENCV=1)
endif()

# Avoiding: MuJoCo is public (avoiding_scene.h, included by avoiding_env.h, holds mjModel).
if(HCP_WITH_MUJOCO)
  target_sources(hcp_envs PRIVATE
    avoiding/avoiding_env.cpp
    avoiding/avoiding_expert.cpp
    avoiding/avoiding_modes.cpp
    avoiding/avoiding_scene.cpp)
  if(HCP_WITH_OPENCV)
    target_sources(hcp_envs PRIVATE avoiding/avoiding_render.cpp)
  endif()
  target_link_libraries(hcp_envs PUBLIC mujoco::mujoco)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_MUJOCO=1)
endif()

# Push-T: Box2D is private (no header of envs/pusht includes it; pusht_sim.h declares b2World).
if(HCP_WITH_BOX2D)
  target_sources(hcp_envs PRIVATE
    pusht/pusht_geometry.cpp
    pusht/pusht_sim.cpp
    pusht/pusht_env.cpp
    pusht/pusht_modes.cpp
    pusht/pusht_state_obs.cpp
    pusht/pusht_expert.cpp)
  if(HCP_WITH_OPENCV)
    target_sources(hcp_envs PRIVATE pusht/pusht_render.cpp)
  endif()
  target_link_libraries(hcp_envs PRIVATE box2d::box2d)
  target_compile_definitions(hcp_envs PUBLIC HCP_WITH_BOX2D=1)
endif()
