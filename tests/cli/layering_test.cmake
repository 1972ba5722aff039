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
