# the real-robot drivers against the servo-bus emulator (pseudo-terminals, fake device files)
bipedlab_test(test_hw
  SOURCES test_protocol.cc test_bus.cc test_sensors.cc
  LIBS bipedlab_hw_emulator LABELS unit TIMEOUT 60)
bipedlab_test(test_hw_backend
  SOURCES test_dynamixel_backend.cc test_permissions.cc
  LIBS bipedlab_hw_emulator LABELS integration TIMEOUT 60)
add_dependencies(test_hw_backend bipedlab-resident)  # the permissions test runs it
# the operator's fault recovery over the wire protocol, on the emulated robot
bipedlab_test(test_hw_recovery
  SOURCES test_recovery.cc
  LIBS bipedlab_hw_emulator bipedlab_net LABELS integration TIMEOUT 60)

# the resident with --backend dynamixel on two emulated buses: --scan, serving, bad input
add_test(NAME hw.resident_dynamixel
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resident_dynamixel.sh $<TARGET_FILE:bipedlab-resident>
          $<TARGET_FILE:bipedlab-bus-emulator>)
set_tests_properties(hw.resident_dynamixel PROPERTIES LABELS integration TIMEOUT 90
                     ENVIRONMENT "BIPEDLAB_RESOURCES=${BIPEDLAB_RESOURCES}")
