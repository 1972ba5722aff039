# the sweep command under mpirun (docs/sweep.md): runs the bipedlab binary as a user does
# (MPIEXEC_EXECUTABLE: FindMPI in app/)
bipedlab_test(test_sweep
  SOURCES test_sweep.cc
  LIBS bipedlab_db bipedlab_sweep nlohmann_json::nlohmann_json LABELS integration TIMEOUT 300)
target_compile_definitions(test_sweep PRIVATE BIPEDLAB_BIN="$<TARGET_FILE:bipedlab>"
                                              MPIEXEC="${MPIEXEC_EXECUTABLE}"
                                              BIPEDLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_sweep bipedlab)
