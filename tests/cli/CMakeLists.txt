# command-line behaviour: bad input gets one line and exit status 2
add_test(NAME cli.resident_bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resident_bad_input.sh $<TARGET_FILE:bipedlab-resident>
          ${BIPEDLAB_RESOURCES})
set_tests_properties(cli.resident_bad_input PROPERTIES LABELS integration TIMEOUT 120)
