# the desktop app's tests (QTest, label gui): widget tests on Qt's offscreen platform; the GL
# tests and the screenshot under xvfb-run (the offscreen platform cannot make a GL context),
# one at a time (xvfb-run -a picks display numbers racily)
find_package(Qt5 5.15 REQUIRED COMPONENTS Test)
find_program(XVFB_RUN xvfb-run REQUIRED)
set(XVFB_ARGS -a -s "-screen 0 1920x1200x24")

# bipedlab_qtest(name [GL] CASES ... [GL_CASES ...]): a QTest executable, one ctest test per
# test function; GL_CASES run under xvfb-run whatever GL says
function(bipedlab_qtest name)
  cmake_parse_arguments(T "GL" "" "CASES;GL_CASES" ${ARGN})
  add_executable(${name} ${name}.cc util.h)
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  target_link_libraries(${name} PRIVATE bipedlab_ui Qt5::Test)
  bipedlab_warnings(${name})
  foreach(c IN LISTS T_CASES)
    set(home ${CMAKE_CURRENT_BINARY_DIR}/home/${name}.${c})
    set(env "BIPEDLAB_RESOURCES=${BIPEDLAB_RESOURCES}" "XDG_CONFIG_HOME=${home}/config")
    if(T_GL)
      add_test(NAME ui.gl.${c} COMMAND ${XVFB_RUN} ${XVFB_ARGS} $<TARGET_FILE:${name}> ${c})
      set_tests_properties(ui.gl.${c} PROPERTIES LABELS gui TIMEOUT 300 RESOURCE_LOCK xvfb
                           ENVIRONMENT "${env}")
    else()
      add_test(NAME ui.${c} COMMAND $<TARGET_FILE:${name}> ${c})
      set_tests_properties(ui.${c} PROPERTIES LABELS gui TIMEOUT 300
                           ENVIRONMENT "QT_QPA_PLATFORM=offscreen;${env}")
    endif()
  endforeach()
  foreach(c IN LISTS T_GL_CASES)
    set(home ${CMAKE_CURRENT_BINARY_DIR}/home/${name}.${c})
    add_test(NAME ui.gl.${c} COMMAND ${XVFB_RUN} ${XVFB_ARGS} $<TARGET_FILE:${name}> ${c})
    set_tests_properties(ui.gl.${c} PROPERTIES LABELS gui TIMEOUT 300 RESOURCE_LOCK xvfb
      ENVIRONMENT "BIPEDLAB_RESOURCES=${BIPEDLAB_RESOURCES};XDG_CONFIG_HOME=${home}/config")
  endforeach()
endfunction()

bipedlab_qtest(test_ui_widgets CASES
  modeButtons keyboardShortcuts stopDuringWalk servoFault torqueCheckbox plotsReceiveData
  estimatePlots unreachableRobot refusedKey lostConnection observerAndTakeOver
  gaitEditor motionEditor preferencesPersist calibrateButton)
bipedlab_qtest(test_ui_experiment CASES
  learnedPolicyWalk badPolicyFile experimentRuns experimentMatchesHeadless evaluationTable
  experimentStopAndPause badExperimentConfig busHealth operatorPrompts)
# experimentMatchesHeadless runs the program's headless experiment beside the panel's
target_compile_definitions(test_ui_experiment PRIVATE BIPEDLAB_BIN="$<TARGET_FILE:bipedlab>"
                                                      BIPEDLAB_SOURCE_RESOURCES="${BIPEDLAB_RESOURCES}")
add_dependencies(test_ui_experiment bipedlab)
bipedlab_qtest(test_ui_identify CASES identifyRoutineAndFit identifyRoutineOnResident
  identifyRoutineStop identifyBadLog)
bipedlab_qtest(test_ui_replay CASES recordFromApp commandRecordingLink recordUnwritable truncatedLog notALog
  GL_CASES replayScrub)
# the window as a user starts it: its plots from the first sample, Esc from every widget, and
# real X key events (xdotool) before any click
find_program(XDOTOOL xdotool REQUIRED)
bipedlab_qtest(test_ui_startup CASES startupPlotsPhysical escFromEveryWidget
  GL_CASES realKeysBeforeClick)
target_compile_definitions(test_ui_startup PRIVATE XDOTOOL="${XDOTOOL}")
bipedlab_qtest(test_ui_gl GL CASES viewRendersPose contactsGhostCamera windowWalking)

add_test(NAME ui.gl.screenshot
  COMMAND ${XVFB_RUN} ${XVFB_ARGS} ${CMAKE_CURRENT_SOURCE_DIR}/screenshot.sh
          $<TARGET_FILE:bipedlab>)
set_tests_properties(ui.gl.screenshot PROPERTIES LABELS gui TIMEOUT 300 RESOURCE_LOCK xvfb
                     ENVIRONMENT "BIPEDLAB_RESOURCES=${BIPEDLAB_RESOURCES}")
