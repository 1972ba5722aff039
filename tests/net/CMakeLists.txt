bipedlab_test(test_net
  SOURCES test_frame.cc test_auth.cc test_convert.cc
  LIBS bipedlab_net LABELS unit)
bipedlab_test(test_server
  SOURCES test_server.cc test_server_rules.cc test_server_tls.cc
  LIBS bipedlab_robot LABELS integration TIMEOUT 120)
bipedlab_test(test_server_load
  SOURCES test_server_load.cc
  LIBS bipedlab_robot LABELS integration TIMEOUT 120 SERIAL)
# MODE_CALIBRATE end to end: the real resident (a child process) calibrates, saves, reloads
bipedlab_test(test_calibration_net
  SOURCES test_calibration.cc
  LIBS bipedlab_robot LABELS integration TIMEOUT 120)
add_dependencies(test_calibration_net bipedlab-resident)
# the Foxglove WebSocket server (--foxglove) with a Beast client
bipedlab_test(test_foxglove_server
  SOURCES test_foxglove_server.cc
  LIBS bipedlab_net LABELS integration TIMEOUT 60)
