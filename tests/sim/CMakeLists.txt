bipedlab_test(test_sim_model
  SOURCES test_kinematics_vs_mujoco.cc
  LIBS bipedlab_sim bipedlab_learning LABELS integration)
bipedlab_test(test_sim_backend
  SOURCES test_sim_backend.cc
  LIBS bipedlab_sim LABELS integration)
bipedlab_test(test_supervisor_sim SOURCES test_supervisor_sim.cc LIBS bipedlab_sim LABELS integration)
bipedlab_test(test_estimator_sim SOURCES test_estimator_sim.cc LIBS bipedlab_sim LABELS integration)
# the URDF read back by urdfdom, against the DH model and MuJoCo
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
bipedlab_test(test_urdf SOURCES test_urdf.cc LIBS bipedlab_sim PkgConfig::URDFDOM
              LABELS integration)
# servo.group_strength: parsed, bit-identical at 1, a weaker group sags further
bipedlab_test(test_group_strength SOURCES test_group_strength.cc LIBS bipedlab_sim LABELS integration)
# physics.joint_damping_scale / joint_friction_scale: parsed, bit-identical at 1, lossier gears move less far
bipedlab_test(test_joint_losses SOURCES test_joint_losses.cc LIBS bipedlab_sim LABELS integration)
# fall protection and get-up on the sim (docs/falls.md): the trials of `falls` and `getup`
bipedlab_test(test_falls_sim SOURCES test_falls_sim.cc ${CMAKE_SOURCE_DIR}/app/fall_trials.cc
              LIBS bipedlab_sim LABELS integration)
