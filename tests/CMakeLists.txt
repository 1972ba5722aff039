include(GoogleTest)

# bipedlab_test(name SOURCES ... LIBS ... LABELS ...): a GoogleTest executable, its cases
# registered with ctest under the given labels
function(bipedlab_test name)
  cmake_parse_arguments(T "SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE BIPEDLAB_SOURCE_RESOURCES="${BIPEDLAB_RESOURCES}"
                                             BIPEDLAB_BINARY_DIR="${CMAKE_BINARY_DIR}")
  bipedlab_warnings(${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set(serial "")
  if(T_SERIAL)
    set(serial RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT} ${serial}
                       ENVIRONMENT "BIPEDLAB_RESOURCES=${BIPEDLAB_RESOURCES}"
                       DISCOVERY_TIMEOUT 60)
endfunction()

bipedlab_test(test_core
  SOURCES core/test_ax12.cc core/test_robot_description.cc core/test_kinematics.cc
          core/test_config.cc core/test_gait.cc core/test_backend_types.cc
          core/test_supervisor.cc core/test_estimator.cc core/test_calibration.cc
          core/test_calibration_procedure.cc core/test_robot_tree.cc core/test_cmaes.cc
          core/test_motion.cc core/test_supervisor_falls.cc
  LIBS bipedlab_core LABELS unit)

# learn/: networks, trainer, policies, actor-critic
bipedlab_test(test_learning
  SOURCES learn/test_mlp.cc learn/test_inverse_policy.cc learn/test_rl.cc learn/test_step_size.cc
          learn/test_reward.cc learn/test_fall_risk.cc learn/test_steering.cc learn/test_td3.cc
          learn/test_mirror.cc learn/test_mlp_kernel.cc learn/test_residual_gate.cc
  LIBS bipedlab_learning LABELS unit)

# the layering check must reject a forbidden include (a check that cannot fail is no check)
add_test(NAME layering.rejects_forbidden_include
  COMMAND ${CMAKE_COMMAND} -DSCRIPT=${BIPEDLAB_LAYERING_SCRIPT} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/layering
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/layering_test.cmake)
set_tests_properties(layering.rejects_forbidden_include PROPERTIES LABELS unit)

if(NOT BIPEDLAB_CORE_ONLY)
  add_subdirectory(sim)
  add_subdirectory(net)
  add_subdirectory(rec)
  add_subdirectory(db)
  add_subdirectory(cli)
  add_subdirectory(jobs)
  add_subdirectory(ui)
  add_subdirectory(hw)
endif()
