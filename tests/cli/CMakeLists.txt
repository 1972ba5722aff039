# command-line behaviour: bad input gets one line and exit status 2
add_test(NAME cli.resident_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resident_bad_input.sh $<TARGET_FILE:bipedlab-resident>
          ${BIPEDLAB_RESOURCES})
set_tests_properties(cli.resident_bad_input PROPERTIES LABELS integration TIMEOUT 120)

# the Python client example (examples/) against the sim, through Debian's python3-protobuf
add_test(NAME cli.python_example
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python_example.sh $<TARGET_FILE:bipedlab-resident>
          ${CMAKE_BINARY_DIR}/python ${CMAKE_SOURCE_DIR}/examples/python_client.py)
set_tests_properties(cli.python_example PROPERTIES LABELS integration TIMEOUT 120)

add_test(NAME cli.bipedlab_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bipedlab_bad_input.sh $<TARGET_FILE:bipedlab>)
set_tests_properties(cli.bipedlab_bad_input PROPERTIES LABELS integration TIMEOUT 120)

# session logs: record, export, replay-estimator, log-info (docs/session-log.md)
add_test(NAME cli.rec_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/rec_bad_input.sh $<TARGET_FILE:bipedlab>)
set_tests_properties(cli.rec_bad_input PROPERTIES LABELS integration TIMEOUT 120)

# identify and identify-routine (docs/identify.md)
add_test(NAME cli.identify
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/identify_cli.sh $<TARGET_FILE:bipedlab>
          $<TARGET_FILE:bipedlab-resident>)
set_tests_properties(cli.identify PROPERTIES LABELS integration TIMEOUT 120)

# evaluate's suites and a policy's own estimator (docs/learning.md, "Evaluation")
add_test(NAME cli.eval_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval_bad_input.sh $<TARGET_FILE:bipedlab> ${BIPEDLAB_RESOURCES})
set_tests_properties(cli.eval_bad_input PROPERTIES LABELS integration TIMEOUT 300)

# each headless command's own --help; an unknown command is an error whatever follows it
add_test(NAME cli.command_help
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/command_help.sh $<TARGET_FILE:bipedlab>)
set_tests_properties(cli.command_help PROPERTIES LABELS integration TIMEOUT 60)

# the URDF of bipedlab-resident --describe --urdf, checked by ROS's check_urdf
find_program(CHECK_URDF check_urdf)
if(CHECK_URDF)
  add_test(NAME cli.urdf_check
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/urdf_check.sh $<TARGET_FILE:bipedlab-resident> ${CHECK_URDF})
  set_tests_properties(cli.urdf_check PROPERTIES LABELS integration TIMEOUT 60)
endif()

# the resident's Foxglove WebSocket server with Foxglove's client library (npm, tests/js)
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME cli.foxglove_live
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_live.sh $<TARGET_FILE:bipedlab-resident>
            ${NODE_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/js/foxglove_client.mjs)
  set_tests_properties(cli.foxglove_live PROPERTIES LABELS integration TIMEOUT 60 RUN_SERIAL TRUE)
endif()

# the quick experiment against a hardware-like resident with a scripted operator
# (docs/operator.md); what refuses without an operator
add_test(NAME cli.operator_session
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/operator_session.sh $<TARGET_FILE:bipedlab>
          $<TARGET_FILE:bipedlab-resident> ${BIPEDLAB_RESOURCES})
set_tests_properties(cli.operator_session PROPERTIES LABELS integration TIMEOUT 300)

# falls and getup (docs/falls.md): bad input, a short run's report
add_test(NAME cli.fall_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fall_bad_input.sh $<TARGET_FILE:bipedlab>)
set_tests_properties(cli.fall_bad_input PROPERTIES LABELS integration TIMEOUT 120)

# finalists: a finished run's re-tested finalists as policy files (docs/learning.md, "Re-test")
add_test(NAME cli.finalists
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/finalists_cli.sh $<TARGET_FILE:bipedlab> ${BIPEDLAB_RESOURCES})
set_tests_properties(cli.finalists PROPERTIES LABELS integration TIMEOUT 300)
