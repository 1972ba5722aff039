// recording: the desktop app's session recording (docs/ui.md, docs/session-log.md). The app
// records into a rec::SessionRecorder; the threads that produce what is recorded — the
// client's I/O thread (every StateFrame received), the GUI thread (the commands the window
// sends) and the learned walk's worker (its external targets) — reach the recorder through
// one RecorderSlot, so starting or stopping a recording never races with them.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <string>

#include "jobs/control_link.h"
#include "rec/session_recorder.h"

namespace bipedlab::ui {

// the recorder of the running recording, or none; thread-safe
class RecorderSlot {
 public:
  void set(std::shared_ptr<rec::SessionRecorder> r);
  // a reference the caller may record into (it stays valid while held)
  std::shared_ptr<rec::SessionRecorder> get() const;

 private:
  mutable std::mutex mu_;  // guards r_
  std::shared_ptr<rec::SessionRecorder> r_;
};

// a ControlLink that records the commands a job sends — modes, simulator controls and external
// targets (with the expiry the links send: the last frame's time + 0.1 s) — into whatever
// recording runs; unlike RecordingLink (jobs/recording_link.h) it leaves the frames to the
// session's client, which records every frame it receives
class CommandRecordingLink : public ControlLink {
 public:
  CommandRecordingLink(std::unique_ptr<ControlLink> inner, std::shared_ptr<RecorderSlot> slot)
      : inner_(std::move(inner)), slot_(std::move(slot)) {}
  bool send_mode(wire::ModeKind m, std::string* why) override;
  bool sim_control(const wire::SimControl& c, std::string* why) override;
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override;
  bool lockstep() const override { return inner_->lockstep(); }
  bool has_truth() const override { return inner_->has_truth(); }
  bool sim_resets() const override { return inner_->sim_resets(); }
  bool start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                     std::string* why) override {
    return inner_->start_episode(seed, physics, why);
  }

 private:
  std::unique_ptr<ControlLink> inner_;
  std::shared_ptr<RecorderSlot> slot_;
  double last_time_ = 0.0;
};

// "session-2026-12-15_14-03-07.blog": the default name of a recording started now
std::string default_recording_name();
// "1.7 MB", "830 kB", "512 B"
std::string byte_size_text(std::uint64_t bytes);
// "REC 00:01:05, 6512 records, 9.3 MB"
std::string recording_indicator(double seconds, std::uint64_t records, std::uint64_t bytes);

}  // namespace bipedlab::ui
