# the learning pipeline's jobs on the embedded simulated robot (through the client library)
bipedlab_test(test_policy_sim
  SOURCES test_policy_sim.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 600)
# learn.tests_beside: the tests on a twin robot beside the learning, the same run whatever the
# threads' timing
bipedlab_test(test_tests_beside
  SOURCES test_tests_beside.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 300)
# the fit's training arrays (shared by the fit and bench_ip_fit)
bipedlab_test(test_policy_fit_arrays
  SOURCES test_policy_fit_arrays.cc
  LIBS bipedlab_jobs LABELS unit)
# the experiment's pure choices (the selection of the optimized policy); the small seeded
# experiment on the simulated robot
bipedlab_test(test_experiment
  SOURCES test_experiment.cc test_experiment_config.cc test_checkpoint_writer.cc
  LIBS bipedlab_jobs LABELS unit)
# the sweep command under mpirun (docs/sweep.md): runs the bipedlab binary as a user does
# (MPIEXEC_EXECUTABLE: FindMPI in jobs/)
bipedlab_test(test_sweep
  SOURCES test_sweep.cc
  LIBS bipedlab_db bipedlab_sweep nlohmann_json::nlohmann_json LABELS integration TIMEOUT 300)
target_compile_definitions(test_sweep PRIVATE BIPEDLAB_BIN="$<TARGET_FILE:bipedlab>"
                                              MPIEXEC="${MPIEXEC_EXECUTABLE}"
                                              BIPEDLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_sweep bipedlab)
# the evaluation suite (jobs/evaluate.h): against `walk` of the same seeds (the program), the
# overlays and the pushes in the simulated robot
bipedlab_test(test_evaluate
  SOURCES test_evaluate.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 300)
target_compile_definitions(test_evaluate PRIVATE BIPEDLAB_BIN="$<TARGET_FILE:bipedlab>")
add_dependencies(test_evaluate bipedlab)
# domain randomisation (learn.randomize): a reset's physics through the protocol, the draws
bipedlab_test(test_robot_variation
  SOURCES test_robot_variation.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 120)
# identify (docs/identify.md): the routine recorded on a hidden robot, identified back; logs
# unfit for identification refused
bipedlab_test(test_identify
  SOURCES test_identify.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 300)
bipedlab_test(test_identify_units
  SOURCES test_identify_units.cc
  LIBS bipedlab_jobs LABELS unit)
# episodes with an operator on a robot without simulator resets (jobs/operated_link.h): a
# hardware-like simulated robot, a scripted operator; the upright gate's rules
bipedlab_test(test_operated_link
  SOURCES test_operated_link.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 120)
