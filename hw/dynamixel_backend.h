// dynamixel_backend: the real robot behind the RobotBackend interface — 18 AX-12+ servos on two
// Dynamixel buses driven in parallel (thesis §4.1.2), the ADIS16360 IMU and the foot touch
// sensors. One thread per bus; each 10 ms cycle the buses run side by side and a barrier joins
// them: SYNC_WRITE of the goal positions (with the moving speed only when it changed), then a
// READ of addresses 36-43 (position, speed, load, voltage, temperature) from every servo.
//
// Safety (docs/hardware.md): activation reads the positions first and commands them, then
// fades the torque limit in; a servo failing `timeout_limit` consecutive exchanges (or a dead
// port) puts the backend in its fault state — the commands are ignored, the last measured
// posture is held for `fault_hold_s`, then the configured action (relax: torque off) — while
// read() keeps reporting the state with responding = false; overheating / overload / voltage
// errors trigger the configured action (torque off that servo, or relax all); the torque limit
// a shutdown zeroed is rewritten only on the operator's request (recover_torque()).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/backend.h"
#include "core/robot.h"
#include "hw/bus.h"
#include "hw/hw_config.h"
#include "hw/sensors.h"

namespace bipedlab::hw {

struct BusReport {
  int bus = 0;
  std::string device;
  BusStats stats;
  double budget_ms = 0;  // the cycle's byte-count time on this bus (docs/hardware.md)
};

class DynamixelBackend final : public RobotBackend {
 public:
  // validates the config against the robot (bus assignment from the robot description only),
  // checks the serial devices and opens the IMU and touch devices; throws ConfigError naming
  // the file, the device or the ID
  DynamixelBackend(const RobotDescription& robot, HardwareConfig cfg);
  ~DynamixelBackend() override;

  Result configure() override;   // open the ports, find every servo, lower the return delay
  Result activate() override;    // read positions, command them, fade the torque in
  Result deactivate() override;  // torque off, stop the cycle
  Result read(RawState& state) override;
  Result write(const ServoCommand& cmd) override;
  std::string last_error() const override;
  std::string name() const override { return "dynamixel"; }

  // --- the operator's requests (thread-safe) ---
  // rewrite the torque limit of a servo a shutdown zeroed, and lift the error action latched
  // on it (-1: every servo)
  void recover_torque(int joint = -1);
  // leave the fault state: positions are re-read and the torque faded in again
  void clear_fault();
  // the protocol's FaultRecovery (RobotBackend::recover, on the loop thread): refused while a
  // cause is still there — a dead port, a servo that does not answer (fault state), a servo
  // still reporting an error of `error_bits` or a shutdown bit — else clear_fault() when in the
  // fault state and recover_torque(joint)
  bool recover(int joint, std::string* why) override;

  // --- what the operator sees (thread-safe) ---
  bool faulted() const { return faulted_; }
  std::string fault() const;
  std::vector<BusReport> bus_reports() const;
  nlohmann::json stats_json() const;
  // the bus health for the operator's terminal: one line per bus (cycles, cycle time mean / max
  // against the wire budget, timeouts, checksum and device errors, late replies, TX and port
  // failures), then one for the backend (fault, servos with torque off, IMU / touch errors)
  std::vector<std::string> health_summary() const;
  // the buses' counters summed, and the fault text (streamed in the StateFrame's Counters)
  BusCounters bus_counters() const override;
  std::uint64_t overruns() const { return overruns_; }
  std::uint64_t imu_errors() const { return imu_errors_; }
  // servos whose torque an error action turned off, by thesis index
  std::vector<int> torque_off_servos() const;
  bool relax_all_latched() const { return relax_all_; }
  const HardwareConfig& config() const { return cfg_; }

 private:
  struct ServoSlot {
    int joint = 0;  // thesis index
    std::uint8_t id = 1;
  };
  // what one bus does in one cycle, prepared by read() and run by the bus's thread
  struct Job {
    bool write_goal = true, with_speed = false, write_enable = false;
    std::vector<std::size_t> limit_slots;  // slots whose torque limit is rewritten
    bool read_state = true;
  };
  struct Reading {
    Comm comm = Comm::kRxTimeout;
    std::uint8_t error = 0;
    Bytes data;
  };
  struct Worker {
    int bus = 0;
    std::unique_ptr<Bus> port;
    std::vector<ServoSlot> slots;
    std::thread thread;
    Job job;
    std::vector<Reading> readings;
    std::uint64_t seen_gen = 0;
  };

  void worker_loop(Worker& w);
  void run_job(Worker& w);
  // start one cycle on every bus / wait for all of them (the barrier); false if a bus is stuck
  void start_cycle();
  bool wait_cycle();
  // the steps of read(), in order
  double tick();
  void take_requests(double t);
  void leave_fault(double t);
  ServoCommand safe_command(double t) const;
  void prepare_jobs(const ServoCommand& eff, bool relax_all, double t);
  void read_sensors(RawState& st);
  std::string check_buses(RawState& st, double t);
  void decode(const Worker& w, RawState& st, double t);
  void enter_fault(const std::string& why, double t);
  double cycle_budget_ms(const Worker& w) const;
  Worker* worker_of(int joint);

  RobotDescription robot_;
  HardwareConfig cfg_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::unique_ptr<ImuDevice> imu_;
  std::array<std::unique_ptr<TouchDevice>, 2> touch_;

  // the barrier between read() and the bus threads
  std::mutex mu_;
  std::condition_variable cv_go_, cv_done_;
  std::uint64_t gen_ = 0;
  std::size_t done_ = 0;
  bool quit_ = false;

  // the cycle (loop thread only)
  bool configured_ = false, active_ = false;
  std::chrono::steady_clock::time_point t0_, next_tick_;
  std::uint64_t cycle_ = 0;
  ServoCommand cmd_ = ServoCommand::relaxed();  // the newest write()
  ServoCommand prev_cmd_ = ServoCommand::relaxed();
  bool have_cmd_ = false;
  // what the servos hold, as last written (by thesis index)
  std::array<std::uint16_t, kNumJoints> sent_goal_{}, sent_speed_{}, servo_limit_{};
  std::array<bool, kNumJoints> sent_enable_{}, enable_known_{}, speed_known_{};
  std::array<bool, kNumJoints> limit_locked_{};  // a shutdown zeroed it: only recover rewrites
  std::array<std::uint8_t, kNumJoints> shutdown_mask_{};
  std::array<int, kNumJoints> failures_{};  // consecutive failed exchanges
  std::array<bool, kNumJoints> torque_off_{};
  RawState last_{};
  double fade_t0_ = 0.0;
  double fault_t0_ = 0.0;
  JointVector hold_q_ = JointVector::Zero();
  std::array<std::uint16_t, kNumJoints> hold_goal_{};

  std::atomic<bool> faulted_{false}, relax_all_{false}, clear_request_{false};
  std::atomic<int> recover_request_{-2};  // -2: none, -1: all, else a joint
  std::atomic<std::uint64_t> overruns_{0}, imu_errors_{0}, touch_errors_{0};
  std::atomic<int> rt_threads_{0};  // bus threads running with SCHED_FIFO
  mutable std::mutex text_mu_;
  std::string error_, fault_;
};

}  // namespace bipedlab::hw
