# the learning pipeline's jobs on the embedded simulated robot (through the client library)
bipedlab_test(test_ip_sim
  SOURCES test_ip_sim.cc
  LIBS bipedlab_app LABELS integration TIMEOUT 600)
# the fit's training arrays (shared by the fit and bench_ip_fit)
bipedlab_test(test_ip_fit_arrays
  SOURCES test_ip_fit_arrays.cc
  LIBS bipedlab_app LABELS unit)
# the experiment's pure choices (the selection of the optimized policy); the small seeded
# experiment on the simulated robot
bipedlab_test(test_experiment
  SOURCES test_experiment.cc
  LIBS bipedlab_app LABELS unit)
