# core: plain C++17 + Eigen + header-only nlohmann-json. No Qt, no sockets, no MuJoCo.
# bipedlab_core is what the robot's side needs (description, servos, kinematics, estimator,
# supervisor, resident loop); the learning code on top of it is learn/ (bipedlab_learning).
add_library(bipedlab_core STATIC
  ax12.cc
  backend.cc
  calibration.cc
  calibration_procedure.cc
  estimator.cc
  fall_protection.cc
  gait.cc
  cli.cc
  config.cc
  config_schema.cc
  cmaes.cc
  kinematics.cc
  motion.cc
  observation.cc
  realtime.cc
  resident_loop.cc
  robot.cc
  robot_tree.cc
  supervisor.cc
  urdf.cc
)
target_include_directories(bipedlab_core PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(bipedlab_core PRIVATE
  BIPEDLAB_SOURCE_RESOURCES="${BIPEDLAB_RESOURCES}")
target_link_libraries(bipedlab_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
bipedlab_warnings(bipedlab_core)
bipedlab_layer(bipedlab_core DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_NET} ${BIPEDLAB_FORBID_MUJOCO} ${BIPEDLAB_FORBID_DB}
  USES
  ALLOW Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
