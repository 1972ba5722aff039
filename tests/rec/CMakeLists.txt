# session logs: writer, reader, crash safety, exports (unit), and the replay of a recorded
# simulator session through the estimator (integration)
bipedlab_test(test_rec
  SOURCES test_session_log.cc test_export.cc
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
