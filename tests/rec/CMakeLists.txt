# session logs: writer, reader, crash safety, exports (unit), and the replay of a recorded
# simulator session through the estimator (integration)
bipedlab_test(test_rec
  SOURCES test_session_log.cc test_export.cc test_robot_frames.cc
  LIBS bipedlab_rec LABELS unit TIMEOUT 120)
bipedlab_test(test_rec_sim
  SOURCES test_replay_sim.cc
  LIBS bipedlab_jobs LABELS integration TIMEOUT 300)

# an independent reading of an MCAP export (Python's zlib and json, no MCAP library)
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME rec.mcap_python_check
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mcap_python_check.sh $<TARGET_FILE:bipedlab>
            ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_mcap.py)
  set_tests_properties(rec.mcap_python_check PROPERTIES LABELS integration TIMEOUT 120)
endif()

# an independent reading with the ecosystem's reader: npm @mcap/core's indexed reader
# (tests/js, installed by ./lab deps) on a protobuf + zstd export made by the command line
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME rec.mcap_node_check
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mcap_node_check.sh $<TARGET_FILE:bipedlab>
            ${NODE_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/js/check_mcap.mjs)
  set_tests_properties(rec.mcap_node_check PROPERTIES LABELS integration TIMEOUT 120)
endif()
