# core: plain C++17 + Eigen + header-only nlohmann-json. No Qt, no sockets, no MuJoCo.
# Two libraries of one layer: bipedlab_core, what the robot's side needs (description, servos,
# kinematics, estimator, supervisor, resident loop), and bipedlab_learning, the learning code on
# top of it (networks, inverse-prediction policy, actor-critic, replay, step sizes). The
# sanitizer and fuzz builds of ./lab test compile only the first.
add_library(bipedlab_core STATIC
  ax12.cc
  backend.cc
  calibration.cc
  calibration_procedure.cc
  estimator.cc
  gait.cc
  cli.cc
  config.cc
  kinematics.cc
  observation.cc
  resident_loop.cc
  robot.cc
  supervisor.cc
)
target_include_directories(bipedlab_core PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(bipedlab_core PRIVATE
  BIPEDLAB_SOURCE_RESOURCES="${BIPEDLAB_RESOURCES}")
target_link_libraries(bipedlab_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
bipedlab_warnings(bipedlab_core)
bipedlab_layer(bipedlab_core DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_NET} ${BIPEDLAB_FORBID_MUJOCO} ${BIPEDLAB_FORBID_DB}
  ALLOW Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

add_library(bipedlab_learning STATIC
  acer.cc
  adam_kernel.cc
  ip_policy.cc
  mlp.cc
  mlp_train.cc
  replay.cc
  rl_learner.cc
  rl_policy.cc
  step_size.cc
)
target_link_libraries(bipedlab_learning PUBLIC bipedlab_core)
bipedlab_warnings(bipedlab_learning)
# Adam's kernel: no fused multiply-add on its AVX paths (the same bits as the baseline), and a
# std::sqrt that vectorises
set_source_files_properties(adam_kernel.cc PROPERTIES COMPILE_OPTIONS
  "-ffp-contract=off;-fno-math-errno")
# the same folder and rules as bipedlab_core (its include check covers these sources); the link
# check: nothing but core
set_property(GLOBAL APPEND PROPERTY BIPEDLAB_LAYERS bipedlab_learning)
set_property(TARGET bipedlab_learning PROPERTY BIPEDLAB_ALLOWED_LINKS bipedlab_core)
