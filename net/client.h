// client: the streaming client library of the wire protocol, for the app and the learner. It
// connects, authenticates, subscribes, sends heartbeats on its own and (optionally) reconnects
// with backoff. Every public method is thread-safe: call it from a GUI or a learning thread; the
// state callback runs on the client's own I/O thread. To step a lockstep resident, use
// LockstepClient (net/lockstep_client.h).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "net/client_options.h"

namespace bipedlab::net {

using StateCallback = std::function<void(const wire::StateFrame&, Clock::time_point received)>;

class Client {
 public:
  explicit Client(ClientOptions opts);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // connect, authenticate and subscribe, waiting up to `timeout_s`; false with error()
  bool connect(double timeout_s = 5.0);
  void close();
  bool connected() const;
  std::string error() const;
  wire::ServerInfo server_info() const;
  // whether the server granted the controller lease
  bool is_controller() const;

  // set before connect(): called on the client's thread for every StateFrame
  void on_state(StateCallback cb);
  // the newest StateFrame; false if none yet
  bool latest_state(wire::StateFrame& out) const;
  // wait for a StateFrame with cycle > `after_cycle`
  bool wait_state(std::uint64_t after_cycle, wire::StateFrame& out, double timeout_s);

  // commands; each returns the frame's sequence number (0 if not connected)
  std::uint32_t send_mode(wire::ModeKind mode);
  std::uint32_t send_targets(const JointVector& q, double expiry);
  std::uint32_t send_posture(const JointVector& q);
  std::uint32_t send_gait(const std::string& gait_json);
  std::uint32_t send_servo_write(const wire::ServoWrite& w);
  std::uint32_t send_sim_control(const wire::SimControl& c);
  // the operator's fault recovery on `joint` (thesis index; -1: every servo); the server
  // refuses it (Error ERR_REFUSED) unless the robot is in relax or stop mode (docs/protocol.md)
  std::uint32_t send_fault_recovery(int joint = -1);
  // wait for the Ack (true) or Error (false, text in *why) of a command
  bool wait_reply(std::uint32_t seq, double timeout_s, std::string* why = nullptr);

  // statistics
  std::uint64_t frames_received() const;
  std::uint64_t reconnects() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

// "HOST:PORT" → host, port; false if malformed
bool parse_host_port(const std::string& s, std::string& host, std::uint16_t& port);

}  // namespace bipedlab::net
