// support: emulated buses, fake IMU/touch device files and a hardware config for the hw tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "hw/emulator/bus_emulator.h"
#include "hw/hw_config.h"

namespace bipedlab::hw::test {

inline std::string make_temp_dir() {
  char tmpl[] = "/tmp/bipedlab-hw-XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  return d ? d : "/tmp";
}

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// a fake ADIS16360 IIO directory: raw counts and the driver's scales
inline void make_fake_imu(const std::string& dir, int gx, int gy, int gz, int ax, int ay, int az) {
  const int v[6] = {gx, gy, gz, ax, ay, az};
  const char* names[6] = {"in_anglvel_x_raw", "in_anglvel_y_raw", "in_anglvel_z_raw",
                          "in_accel_x_raw",   "in_accel_y_raw",   "in_accel_z_raw"};
  for (int i = 0; i < 6; ++i) write_file(dir + "/" + names[i], std::to_string(v[i]) + "\n");
  write_file(dir + "/in_anglvel_scale", "0.000872664\n");  // 0.05 °/s in rad/s
  write_file(dir + "/in_accel_scale", "0.032685\n");       // 3.333 mg in m/s²
}

// the thesis robot on two emulated buses, the IMU and the touch sensors as plain files
struct Rig {
  std::string dir = make_temp_dir();
  std::unique_ptr<BusEmulator> bus1, bus2;
  std::string config;

  explicit Rig(double margin_ms = 100.0, const std::string& servo_extra = "", int position = 512) {
    EmulatorOptions o;
    o.initial_position = position;
    o.ids = {1, 3, 5, 7, 9, 11, 13, 15, 17};
    bus1 = std::make_unique<BusEmulator>(o);
    o.ids = {2, 4, 6, 8, 10, 12, 14, 16, 18};
    bus2 = std::make_unique<BusEmulator>(o);
    std::string err;
    EXPECT_TRUE(bus1->start(&err)) << err;
    EXPECT_TRUE(bus2->start(&err)) << err;
    ::mkdir((dir + "/iio").c_str(), 0755);
    make_fake_imu(dir + "/iio", 20, -40, 0, 0, 0, 300);
    write_file(dir + "/touch_left", "1\n");
    write_file(dir + "/touch_right", "0\n");
    config = dir + "/hardware.json";
    const std::string m = std::to_string(margin_ms);
    write_file(config, R"({
  "format": "bipedlab-hardware", "version": 1,
  "buses": [
    {"bus": 1, "device": ")" +
                           bus1->path() + R"(", "baud": 1000000, "latency_margin_ms": )" + m + R"(},
    {"bus": 2, "device": ")" +
                           bus2->path() + R"(", "baud": 1000000, "latency_margin_ms": )" + m + R"(}
  ],
  "servo": {"return_delay": 2, "timeout_limit": 3, "torque_fade_s": 0.3, "fault_hold_s": 0.2)" +
                           servo_extra + R"(},
  "imu": {"type": "iio", "device_dir": "iio"},
  "touch": {"left": {"type": "file", "path": "touch_left"},
            "right": {"type": "file", "path": "touch_right"}}
}
)");
  }
  ~Rig() {
    bus1->stop();
    bus2->stop();
    std::system(("rm -rf '" + dir + "'").c_str());
  }
  HardwareConfig load() const { return HardwareConfig::load(config); }
};

}  // namespace bipedlab::hw::test
