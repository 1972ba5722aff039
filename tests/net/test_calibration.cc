// the IMU calibration as a robot procedure over the protocol (MODE_CALIBRATE) on the simulated
// robot, in lockstep: the real resident recovers injected biases, writes its calibration file
// and loads it at the next start; a push or a STOP during the run aborts it
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/calibration.h"
#include "jobs/embedded_robot.h"
#include "net/lockstep_client.h"
#include "tests/net/support.h"

using namespace bipedlab;
using namespace bipedlab::net;
using namespace bipedlab::net::test;
namespace fs = std::filesystem;

namespace {
constexpr double kDeg = M_PI / 180.0;

// a bipedlab-resident process serving in lockstep on a free port
class Resident {
 public:
  Resident(const fs::path& dir, const std::string& calibration) {
    const std::string bin = std::string(BIPEDLAB_BINARY_DIR) + "/app/bipedlab-resident";
    const std::string key = (dir / "key").string();
    if (!fs::exists(key)) {
      std::ofstream k(key);
      for (char c : kKey) {
        char hex[3];
        std::snprintf(hex, sizeof hex, "%02x", static_cast<unsigned char>(c));
        k << hex;
      }
      k << "\n";
      k.close();
      ::chmod(key.c_str(), 0600);
    }
    const std::string port_file = (dir / "port").string();
    fs::remove(port_file);
    log_ = (dir / "resident.log").string();
    pid_ = ::fork();
    if (pid_ == 0) {
      std::freopen(log_.c_str(), "a", stderr);
      ::execl(bin.c_str(), bin.c_str(), "--lockstep", "--port", "0", "--port-file",
              port_file.c_str(), "--key", key.c_str(), "--calibration", calibration.c_str(),
              static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    // the port file, once listening
    for (int k = 0; k < 500 && port_ == 0; ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::ifstream pf(port_file);
      int p = 0;
      if (pf >> p && p > 0) port_ = static_cast<std::uint16_t>(p);
    }
  }
  ~Resident() { stop(); }
  std::uint16_t port() const { return port_; }
  int stop() {
    if (pid_ <= 0) return status_;
    ::kill(pid_, SIGTERM);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return status_;
  }
  std::string log() const {
    std::ifstream in(log_);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

 private:
  pid_t pid_ = -1;
  std::uint16_t port_ = 0;
  int status_ = -1;
  std::string log_;
};

wire::SimControl bias(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  wire::SimControl c;
  auto* b = c.mutable_bias();
  b->mutable_gyro_rad_s()->set_x(gyro.x());
  b->mutable_gyro_rad_s()->set_y(gyro.y());
  b->mutable_gyro_rad_s()->set_z(gyro.z());
  b->mutable_accel_m_s2()->set_x(accel.x());
  b->mutable_accel_m_s2()->set_y(accel.y());
  b->mutable_accel_m_s2()->set_z(accel.z());
  return c;
}

Eigen::Vector3d vec(const wire::Vec3& v) { return {v.x(), v.y(), v.z()}; }

// step until the robot leaves calibrate mode (at most max_steps); every progress text seen
struct Seen {
  std::set<std::string> stages;
  std::set<int> postures;
  std::vector<std::string> texts;
  std::string last_key;
  int steps = 0;
};
bool run_calibration(LockstepClient& c, wire::StateFrame& f, Seen& seen, int max_steps) {
  const std::uint32_t seq = c.send_mode(wire::MODE_CALIBRATE);
  if (!c.step(nullptr, 0, f)) return false;
  std::string why;
  EXPECT_TRUE(c.reply(seq, &why)) << why;
  EXPECT_EQ(f.mode(), wire::MODE_CALIBRATE);
  while (f.mode() == wire::MODE_CALIBRATE && seen.steps < max_steps) {
    const wire::CalibrationStatus& s = f.calibration();
    seen.stages.insert(s.stage());
    if (s.stage() == "collecting") seen.postures.insert(static_cast<int>(s.posture()));
    // one line per stage (and posture)
    const std::string key = s.stage() + std::to_string(s.posture());
    if (key != seen.last_key) seen.texts.push_back(f.status());
    seen.last_key = key;
    if (!c.step(nullptr, 0, f)) return false;
    ++seen.steps;
  }
  return true;
}
}  // namespace

TEST(CalibrateOverTheWire, TheResidentRecoversInjectedBiasesSavesAndReloadsThem) {
  const fs::path dir = fs::temp_directory_path() / ("bipedlab-cal-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cal = (dir / "config" / "imu-calibration.json").string();
  const Eigen::Vector3d gyro = Eigen::Vector3d(1.0, -1.0, 1.0) * kDeg;  // 1 °/s per axis
  const Eigen::Vector3d accel(0.3, 0.3, -0.3);                          // 0.3 m/s² per axis
  Eigen::Vector3d gyro_est, accel_est;
  {
    Resident res(dir, cal);
    ASSERT_NE(res.port(), 0) << res.log();
    LockstepClient c(opts(res.port(), true));
    ASSERT_TRUE(c.connect()) << c.error();
    bool capable = false;
    for (const auto& cap : c.server_info().capabilities()) capable |= cap == "calibrate";
    EXPECT_TRUE(capable);
    wire::StateFrame f;
    c.send_sim_control(bias(gyro, accel));
    ASSERT_TRUE(c.step(nullptr, 0, f)) << c.error();
    EXPECT_FALSE(f.has_calibration());  // no file yet, no run yet
    const auto wall0 = std::chrono::steady_clock::now();
    Seen seen;
    ASSERT_TRUE(run_calibration(c, f, seen, 8000)) << c.error();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    const wire::CalibrationStatus& s = f.calibration();
    ASSERT_EQ(s.state(), wire::CAL_DONE) << s.text();
    EXPECT_EQ(f.mode(), wire::MODE_STAND);  // it returns to stand
    EXPECT_EQ(seen.postures, (std::set<int>{1, 2, 3, 4, 5}));
    for (const char* st : {"moving", "settling", "gyro", "collecting", "returning"})
      EXPECT_TRUE(seen.stages.count(st)) << st;
    ASSERT_TRUE(s.has_gyro_bias() && s.has_accel_bias());
    gyro_est = vec(s.gyro_bias_rad_s());
    accel_est = vec(s.accel_bias_m_s2());
    std::string errs;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(gyro_est[k], gyro[k], 0.1 * std::fabs(gyro[k])) << k;
      EXPECT_NEAR(accel_est[k], accel[k], 0.1 * std::fabs(accel[k])) << k;
      char b[96];
      std::snprintf(b, sizeof b, "gyro %c %+.1f %%, accel %c %+.1f %%; ", "xyz"[k],
                    100 * (gyro_est[k] - gyro[k]) / std::fabs(gyro[k]), "xyz"[k],
                    100 * (accel_est[k] - accel[k]) / std::fabs(accel[k]));
      errs += b;
    }
    std::printf("recovery errors: %s\nprocedure: %.2f s of robot time (%d steps, %.2f s wall)\n",
                errs.c_str(), s.elapsed_s(), seen.steps, wall);
    std::printf("%s\n", s.text().c_str());
    for (const std::string& t : seen.texts) std::printf("  %s\n", t.c_str());
    RecordProperty("recovery_errors", errs);
    RecordProperty("procedure_s", std::to_string(s.elapsed_s()));
    // the resident writes the file off the loop thread, then says so in the text
    for (int k = 0; k < 200 && f.calibration().text().find("saved to") == std::string::npos; ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      ASSERT_TRUE(c.step(nullptr, 0, f));
    }
    EXPECT_NE(f.calibration().text().find("calibration saved to " + cal), std::string::npos)
        << f.calibration().text();
    ASSERT_TRUE(fs::exists(cal));
    const ImuCalibration file = ImuCalibration::load(cal);
    EXPECT_LT((file.gyro_bias - gyro_est).norm(), 1e-9);
    EXPECT_LT((file.accel_bias - accel_est).norm(), 1e-9);
    EXPECT_EQ(file.accel_postures, 5);
    int entries = 0;
    for (const auto& e : fs::directory_iterator(dir / "config")) {
      (void)e;
      ++entries;
    }
    EXPECT_EQ(entries, 1);  // no temporary file left
    c.close();
    EXPECT_EQ(res.stop(), 0) << res.log();
  }
  {
    // the next start loads it: the estimator applies it from the first frame
    Resident res(dir, cal);
    ASSERT_NE(res.port(), 0) << res.log();
    LockstepClient c(opts(res.port(), true));
    ASSERT_TRUE(c.connect()) << c.error();
    wire::StateFrame f;
    ASSERT_TRUE(c.step(nullptr, 0, f)) << c.error();
    ASSERT_TRUE(f.has_calibration());
    EXPECT_EQ(f.calibration().state(), wire::CAL_IDLE);
    ASSERT_TRUE(f.calibration().has_gyro_bias() && f.calibration().has_accel_bias());
    EXPECT_LT((vec(f.calibration().gyro_bias_rad_s()) - gyro_est).norm(), 1e-9);
    EXPECT_LT((vec(f.calibration().accel_bias_m_s2()) - accel_est).norm(), 1e-9);
    c.close();
    res.stop();
    EXPECT_NE(res.log().find("IMU calibration from " + cal), std::string::npos) << res.log();
  }
  fs::remove_all(dir);
}

TEST(CalibrateOverTheWire, APushDuringTheRunAbortsItAndTheRobotHolds) {
  EmbeddedRobot robot(kKey, true);
  LockstepClient c(opts(robot.port(), true));
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame f;
  c.send_mode(wire::MODE_CALIBRATE);
  for (int k = 0; k < 500; ++k) ASSERT_TRUE(c.step(nullptr, 0, f)) << c.error();
  ASSERT_EQ(f.mode(), wire::MODE_CALIBRATE);
  EXPECT_EQ(f.calibration().stage(), "gyro");
  EXPECT_NE(f.status().find("gyro bias, hold still"), std::string::npos) << f.status();
  // a push on the torso while it averages the gyro
  wire::SimControl push;
  push.mutable_force()->set_body("torso");
  push.mutable_force()->mutable_force()->set_x(3.0);
  push.mutable_force()->set_duration_s(0.1);
  c.send_sim_control(push);
  for (int k = 0; k < 500 && f.mode() == wire::MODE_CALIBRATE; ++k)
    ASSERT_TRUE(c.step(nullptr, 0, f));
  EXPECT_EQ(f.mode(), wire::MODE_STOP);
  EXPECT_EQ(f.calibration().state(), wire::CAL_FAILED);
  const std::string& t = f.calibration().text();
  std::printf("%s\n", t.c_str());
  EXPECT_EQ(t.rfind("calibration aborted: the robot moved during the gyro calibration (", 0), 0u)
      << t;
  EXPECT_FALSE(f.calibration().has_gyro_bias());  // nothing applied
  // and while a posture is collected: the whole run is aborted, naming the posture
  c.send_mode(wire::MODE_CALIBRATE);
  for (int k = 0; k < 6000; ++k) {
    ASSERT_TRUE(c.step(nullptr, 0, f));
    if (f.calibration().stage() == "collecting" && f.calibration().posture() == 3) break;
  }
  ASSERT_EQ(f.calibration().posture(), 3u);
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(c.step(nullptr, 0, f));
  c.send_sim_control(push);
  for (int k = 0; k < 500 && f.mode() == wire::MODE_CALIBRATE; ++k)
    ASSERT_TRUE(c.step(nullptr, 0, f));
  EXPECT_EQ(f.mode(), wire::MODE_STOP);
  EXPECT_EQ(f.calibration().state(), wire::CAL_FAILED);
  std::printf("%s\n", f.calibration().text().c_str());
  EXPECT_EQ(f.calibration().text().rfind(
                "calibration aborted: the robot moved during posture 3/5 (backward) (", 0),
            0u)
      << f.calibration().text();
  // STOP over the wire aborts a run at any time
  c.send_mode(wire::MODE_CALIBRATE);
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(c.step(nullptr, 0, f));
  ASSERT_EQ(f.calibration().state(), wire::CAL_RUNNING);
  c.send_mode(wire::MODE_STOP);
  ASSERT_TRUE(c.step(nullptr, 0, f));
  EXPECT_EQ(f.mode(), wire::MODE_STOP);
  EXPECT_EQ(f.calibration().text(), "calibration aborted: stop requested");
}
