bipedlab_test(test_sim_model
  SOURCES test_kinematics_vs_mujoco.cc
  LIBS bipedlab_sim LABELS integration)
bipedlab_test(test_sim_backend
  SOURCES test_sim_backend.cc
  LIBS bipedlab_sim LABELS integration)
bipedlab_test(test_supervisor_sim SOURCES test_supervisor_sim.cc LIBS bipedlab_sim LABELS integration)
bipedlab_test(test_estimator_sim SOURCES test_estimator_sim.cc LIBS bipedlab_sim LABELS integration)
