#include "ui/recording.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace bipedlab::ui {

void RecorderSlot::set(std::shared_ptr<rec::SessionRecorder> r) {
  std::lock_guard<std::mutex> lk(mu_);
  r_ = std::move(r);
}

std::shared_ptr<rec::SessionRecorder> RecorderSlot::get() const {
  std::lock_guard<std::mutex> lk(mu_);
  return r_;
}

bool CommandRecordingLink::send_mode(wire::ModeKind m, std::string* why) {
  if (!inner_->send_mode(m, why)) return false;
  if (auto r = slot_->get()) r->mode_command(m);
  return true;
}

bool CommandRecordingLink::sim_control(const wire::SimControl& c, std::string* why) {
  if (!inner_->sim_control(c, why)) return false;
  if (auto r = slot_->get()) r->sim_control(c);
  return true;
}

bool CommandRecordingLink::step(const JointVector* targets, wire::StateFrame& out,
                                std::string* why) {
  if (targets) {
    if (auto r = slot_->get()) r->joint_targets(*targets, last_time_ + 0.1);
  }
  if (!inner_->step(targets, out, why)) return false;
  last_time_ = out.time();
  return true;
}

std::string default_recording_name() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "session-%Y-%m-%d_%H-%M-%S.blog", &tm);
  return buf;
}

std::string byte_size_text(std::uint64_t bytes) {
  char buf[32];
  const double b = static_cast<double>(bytes);
  if (bytes < 1000)
    std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(bytes));
  else if (bytes < 1000000)
    std::snprintf(buf, sizeof buf, "%.0f kB", b / 1e3);
  else if (bytes < 1000000000)
    std::snprintf(buf, sizeof buf, "%.1f MB", b / 1e6);
  else
    std::snprintf(buf, sizeof buf, "%.2f GB", b / 1e9);
  return buf;
}

std::string recording_indicator(double seconds, std::uint64_t records, std::uint64_t bytes) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[96];
  std::snprintf(buf, sizeof buf, "REC %02ld:%02ld:%02ld, %llu records, %s", s / 3600, s / 60 % 60,
                s % 60, static_cast<unsigned long long>(records), byte_size_text(bytes).c_str());
  return buf;
}

}  // namespace bipedlab::ui
