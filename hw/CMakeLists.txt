# bipedlab_hw: the real robot's drivers — Dynamixel Protocol 1.0 over serial ports (Boost.Asio),
# the DynamixelBackend, the IMU through IIO sysfs and the touch sensors through GPIO (libgpiod).
# core + Boost.Asio + libgpiod; no Qt, no MuJoCo, no protobuf/OpenSSL.
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)

add_library(bipedlab_hw STATIC
  bus.cc
  dynamixel_backend.cc
  hw_config.cc
  protocol.cc
  scan.cc
  sensors.cc
)
target_link_libraries(bipedlab_hw PUBLIC bipedlab_core Boost::boost PkgConfig::GPIOD Threads::Threads)
bipedlab_warnings(bipedlab_hw)
bipedlab_layer(bipedlab_hw DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_MUJOCO} ${BIPEDLAB_FORBID_DB}
         "<google/protobuf|<openssl/"
  USES core
  ALLOW bipedlab_core Boost::boost PkgConfig::GPIOD Threads::Threads)

# the servo-bus emulator (tests, benchmarks): AX-12+ servos on pseudo-terminals
add_library(bipedlab_hw_emulator STATIC emulator/bus_emulator.cc)
target_link_libraries(bipedlab_hw_emulator PUBLIC bipedlab_hw)
bipedlab_warnings(bipedlab_hw_emulator)
add_executable(bipedlab-bus-emulator emulator/emulator_main.cc)
target_link_libraries(bipedlab-bus-emulator PRIVATE bipedlab_hw_emulator)
bipedlab_warnings(bipedlab-bus-emulator)
# the emulator: a library of the hw layer on top of its drivers (its sources are in hw/'s check)
bipedlab_layer_also(bipedlab_hw_emulator LAYER bipedlab_hw ALLOW bipedlab_hw)
