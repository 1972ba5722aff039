// lockstep_client: the synchronous client for lockstep experiments — the one way to step a
// resident started with --lockstep. No thread of its own: the caller's thread writes each step
// and reads its reply (one round trip per control step). Not thread-safe: one thread drives it.
// It takes the controller lease and never subscribes to the stream.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "net/client_options.h"

namespace bipedlab::net {

class LockstepClient {
 public:
  explicit LockstepClient(ClientOptions opts);
  ~LockstepClient();
  // connect, authenticate, subscribe as controller (no stream); false with error()
  bool connect(double timeout_s = 5.0);
  void close();
  // connected, and the server has not closed the connection (seen by a step)
  bool connected() const;
  std::string error() const { return error_; }
  const wire::ServerInfo& server_info() const { return info_; }

  // queue a command; it is sent with the next step and applied before that step. Each returns
  // the command's sequence number for reply()
  std::uint32_t send_mode(wire::ModeKind mode);
  std::uint32_t send_posture(const JointVector& q);
  std::uint32_t send_gait(const std::string& gait_json);
  std::uint32_t send_servo_write(const wire::ServoWrite& w);
  std::uint32_t send_sim_control(const wire::SimControl& c);
  // the operator's fault recovery on `joint` (thesis index; -1: every servo), docs/protocol.md
  std::uint32_t send_fault_recovery(int joint = -1);
  // advance one control step (with external targets, if given) and read the StateFrame after
  // it; replies to queued commands are collected on the way (reply()). A heartbeat rides with
  // every step unless opts.heartbeat_s is 0
  bool step(const JointVector* targets, double expiry, wire::StateFrame& out,
            double timeout_s = 2.0);
  // the reply to a command sent before the last step: true Ack, false Error (text in *why) or
  // no reply yet
  bool reply(std::uint32_t seq, std::string* why = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ClientOptions opts_;
  wire::ServerInfo info_;
  std::string error_;
};

}  // namespace bipedlab::net
