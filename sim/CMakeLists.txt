# bipedlab_sim: the MuJoCo simulation of the robot (core + MuJoCo; no Qt, no sockets)
add_library(bipedlab_sim STATIC
  gait_run.cc
  hardware_like_backend.cc
  ins_eval.cc
  mj_model.cc
  robot_tree_mjcf.cc
  sim_backend.cc
  sim_config.cc
)
target_link_libraries(bipedlab_sim PUBLIC bipedlab_core mujoco::mujoco)
bipedlab_warnings(bipedlab_sim)
bipedlab_layer(bipedlab_sim DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_NET} ${BIPEDLAB_FORBID_DB}
  USES core
  ALLOW bipedlab_core mujoco::mujoco)
