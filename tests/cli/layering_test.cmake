# a core source that includes a Qt header must fail the include check; a clean one must pass
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/bad" "${WORK}/good")
file(WRITE "${WORK}/bad/x.cc" "#include <vector>\n#include <QString>\nint f();\n")
file(WRITE "${WORK}/good/x.cc" "#include <vector>\n#include \"core/robot.h\"\nint f();\n")
set(FORBID "<Q[A-Za-z]*>|<Qt[A-Za-z]*/|<boost/asio|<mujoco/")
execute_process(COMMAND ${CMAKE_COMMAND} -DDIR=${WORK}/bad "-DFORBID=${FORBID}" -DLAYER=core
                -P ${SCRIPT} RESULT_VARIABLE bad_rc ERROR_VARIABLE bad_err)
execute_process(COMMAND ${CMAKE_COMMAND} -DDIR=${WORK}/good "-DFORBID=${FORBID}" -DLAYER=core
                -P ${SCRIPT} RESULT_VARIABLE good_rc ERROR_VARIABLE good_err)
if(bad_rc EQUAL 0)
  message(FATAL_ERROR "the include check accepted #include <QString> in core")
endif()
if(NOT bad_err MATCHES "x.cc: '#include <QString>'")
  message(FATAL_ERROR "the include check did not name the file and include: ${bad_err}")
endif()
if(NOT good_rc EQUAL 0)
  message(FATAL_ERROR "the include check rejected a clean file: ${good_err}")
endif()

# the project's own folders: a lower layer including a higher one's header must fail, naming it;
# an allowed exact file (EXCEPT) passes
file(MAKE_DIRECTORY "${WORK}/up" "${WORK}/pb")
file(WRITE "${WORK}/up/x.cc" "#include \"core/robot.h\"\n#include \"jobs/experiment.h\"\nint f();\n")
file(WRITE "${WORK}/pb/x.cc" "#include \"net/bipedlab.pb.h\"\nint f();\n")
set(PROJECT_FORBID "\"(learn|jobs|ui|app|net)/")
execute_process(COMMAND ${CMAKE_COMMAND} -DDIR=${WORK}/up "-DFORBID=${PROJECT_FORBID}" -DLAYER=core
                -P ${SCRIPT} RESULT_VARIABLE up_rc ERROR_VARIABLE up_err)
execute_process(COMMAND ${CMAKE_COMMAND} -DDIR=${WORK}/pb "-DFORBID=${PROJECT_FORBID}" -DLAYER=rec
                "-DEXCEPT=\"net/bipedlab\\.pb\\.h\"" -P ${SCRIPT}
                RESULT_VARIABLE pb_rc ERROR_VARIABLE pb_err)
execute_process(COMMAND ${CMAKE_COMMAND} -DDIR=${WORK}/pb "-DFORBID=${PROJECT_FORBID}" -DLAYER=rec
                -P ${SCRIPT} RESULT_VARIABLE pb2_rc ERROR_VARIABLE pb2_err)
if(up_rc EQUAL 0 OR NOT up_err MATCHES "x.cc: '#include \"jobs/experiment.h\"'")
  message(FATAL_ERROR "the include check accepted core including jobs/: ${up_err}")
endif()
if(up_err MATCHES "core/robot.h")
  message(FATAL_ERROR "the include check rejected core's own header: ${up_err}")
endif()
if(NOT pb_rc EQUAL 0)
  message(FATAL_ERROR "the include check rejected the allowed net/bipedlab.pb.h: ${pb_err}")
endif()
if(pb2_rc EQUAL 0)
  message(FATAL_ERROR "the include check accepted net/ without the exception")
endif()
