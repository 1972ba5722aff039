// fall_trials: the seeded fall and get-up trials of `bipedlab --headless falls` and `getup`
// (docs/falls.md) on a simulated robot in lockstep: the resident loop with its estimator and
// supervisor, the simulator's pushes to make it fall and its ground truth to judge.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/gait.h"
#include "core/resident_loop.h"
#include "core/supervisor.h"
#include "sim/sim_backend.h"

namespace bipedlab {

// the simulated robot behind a resident loop in lockstep (no server)
class FallRig {
 public:
  FallRig(std::uint64_t seed, const SupervisorConfig& cfg);
  ~FallRig();
  // stand the robot in p0 (sim reset, estimator again) and request `mode`
  void reset(std::uint64_t seed, Mode mode = Mode::kStand);
  // a mode request on the loop thread; false with the reason
  bool request(Mode m, std::string* why = nullptr);
  // a command on the loop thread before the next step
  void post(const std::function<void(LoopContext&)>& f);
  // one control step (throws std::runtime_error when the backend fails)
  const LoopSnapshot& step();
  void run(double seconds);
  const LoopSnapshot& snap() const { return snap_; }
  sim::SimBackend& backend() { return *backend_; }
  const RobotDescription& robot() const { return robot_; }

 private:
  RobotDescription robot_;
  Gait gait_;
  std::unique_ptr<sim::SimBackend> backend_;
  std::unique_ptr<ResidentLoop> loop_;
  LoopSnapshot snap_;
};

// one seeded push: standing or walking, a horizontal force on the torso
struct FallSpec {
  bool walking = false;
  double direction_deg = 0.0;  // 0 forward (+x), 90 left
  double force_n = 0.0;
  double push_s = 0.1;
};
// run k of seed s: stand and walk alternate, the directions turn through forward, left, back,
// right (±20°), the force is drawn from [lo, hi]
FallSpec fall_spec(std::uint64_t seed, int run, double lo_n = 12.0, double hi_n = 20.0);

struct FallResult {
  FallSpec spec;
  bool fell = false;         // the ground truth's fall flag within the window
  bool protected_ = false;   // the supervisor entered protect mode
  double engaged_s = -1.0;   // protect entered, s after the push's start (-1: never)
  double detected_s = -1.0;  // the estimator's fall flag, s after the push's start
  // the impact: from the true torso tilt's passing 30° to the window's end (the same instant
  // with and without protection); loads are |present_load| as a fraction of the max torque,
  // speeds the true |q̇| (rad/s)
  double peak_load = 0.0;         // max over joints
  double mean_peak_load = 0.0;    // mean over joints of each joint's peak
  double peak_speed = 0.0;        // max over joints
  double mean_peak_speed = 0.0;   // mean over joints of each joint's peak
  double window_peak_load = 0.0;  // max over joints from the push's start
  std::uint64_t protections = 0;
};
// push the robot (reset with `seed` first) and watch for `window_s`
FallResult run_fall(FallRig& rig, const FallSpec& spec, std::uint64_t seed, double window_s = 2.5);

// one get-up trial: push the standing robot forward (front) or backward (back), let it
// settle, request getup and judge it on the ground truth
struct GetupSpec {
  bool front = true;
  double force_n = 15.0;
  double lateral_n = 0.0;
  double settle_s = 2.0;
};
GetupSpec getup_spec(std::uint64_t seed, int run, bool front);

struct GetupResult {
  GetupSpec spec;
  bool fell = false;      // the push laid it down (else the trial does not count)
  std::string lying;      // what the estimator's gravity said at the request
  bool accepted = false;  // getup was not refused
  std::string status;     // the supervisor's at the end
  bool success = false;   // upright within upright_deg, both feet down for the last 1 s
  double final_tilt_deg = 0.0;
  double min_tilt_deg = 180.0;  // the least true tilt during the motion
  double max_upright_z = 0.0;   // the torso's highest point (m) while tilted less than 30°
  // the least horizontal distance (m) of the centre of mass from the soles' midpoint while both
  // feet touch the floor: how close the motion came to standing over its feet
  double min_com_offset_m = 1.0;
  double duration_s = 0.0;  // from the request to the status done/failed
};
GetupResult run_getup(FallRig& rig, const GetupSpec& spec, std::uint64_t seed,
                      double upright_deg = 10.0);

}  // namespace bipedlab
