// test_util: synthetic StateFrames and logs for the session-log tests
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "rec/session_recorder.h"

namespace bipedlab::rec::test {

// a fresh temporary directory, removed with the object
struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/bipedlab-rec-XXXXXX";
    const char* p = ::mkdtemp(tmpl);
    path = p ? p : "/tmp";
  }
  ~TempDir() {
    const std::string cmd = "rm -rf '" + path + "'";
    if (path != "/tmp") (void)std::system(cmd.c_str());
  }
  std::string file(const std::string& name) const { return path + "/" + name; }
};

inline void set(wire::Vec3* v, double x, double y, double z) {
  v->set_x(x);
  v->set_y(y);
  v->set_z(z);
}

// a plausible frame of step k (10 ms steps): 18 servos, IMU, touch, estimate, optional truth
inline wire::StateFrame make_frame(std::uint64_t k, bool truth = true) {
  wire::StateFrame f;
  const double t = 0.01 * double(k);
  f.set_cycle(k);
  f.set_time(t);
  f.set_mode(k < 50 ? wire::MODE_STAND : wire::MODE_GAIT);
  f.set_status(k < 50 ? "stand" : "gait: p1 -> p2");
  for (int i = 0; i < kNumJoints; ++i) {
    wire::ServoFrame* s = f.add_servos();
    s->set_present_position(512u + std::uint32_t((k + std::uint64_t(i)) % 40));
    s->set_goal_position(512);
    s->set_present_speed(std::uint32_t(k % 7));
    s->set_present_load(1024u + std::uint32_t(i));
    s->set_temperature_c(30);
    s->set_voltage_dv(121);
    s->set_torque_enabled(true);
    s->set_responding(true);
    s->set_torque_limit(1023);
    s->set_angle_rad(0.01 * i + 0.001 * double(k % 40));
    s->set_velocity_rad_s(0.1 * std::sin(t + i));
    f.add_targets_rad(0.01 * i);
  }
  set(f.mutable_gyro(), 0.01 * std::sin(t), 0.02, -0.01);
  set(f.mutable_accel(), 0.1, 0.0, 9.81);
  f.set_touch_left(k % 100 < 60);
  f.set_touch_right(k % 100 >= 40);
  wire::Estimate* e = f.mutable_estimate();
  e->set_valid(k > 20);
  set(e->mutable_gravity(), 0.0, 0.0, -9.81);
  set(e->mutable_velocity(), 0.02, 0.0, 0.0);
  e->set_phase(std::sin(t));
  e->set_force_left(8.0);
  e->set_force_right(8.2);
  if (truth) {
    wire::GroundTruth* g = f.mutable_truth();
    set(g->mutable_base_pos(), 0.02 * t, 0.0, 0.28);
    for (double q : {1.0, 0.0, 0.0, 0.0}) g->add_base_quat(q);
    set(g->mutable_imu_lin_vel(), 0.02, 0.0, 0.0);
    set(g->mutable_gravity_imu(), 0.0, 0.0, -9.81);
    g->set_support(int(k % 2));
  }
  f.set_server_time_us(1700000000000000ull + k * 10000ull);
  return f;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

inline SessionInfo test_info() {
  SessionInfo s;
  s.robot_name = "test-robot";
  s.robot_hash = "0123456789abcdef";
  s.joints.assign(kJointNames.begin(), kJointNames.end());
  s.program = "test_rec";
  s.source = "synthetic";
  return s;
}

}  // namespace bipedlab::rec::test
