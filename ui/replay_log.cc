#include "ui/replay_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rec/replay.h"

namespace bipedlab::ui {

namespace {
constexpr double kResetStep = 0.01;  // the timeline's step where the robot's time goes back

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string command_text(const rec::LogRecord& r) {
  switch (r.kind()) {
    case rec::RecordType::kModeCommand: {
      wire::ModeCommand m;
      if (!m.ParseFromString(r.payload)) return "sent: mode (unreadable)";
      return "sent: mode " + rec::mode_text(m.mode());
    }
    case rec::RecordType::kPostureUpload:
      return "sent: posture";
    case rec::RecordType::kGaitUpload: {
      wire::GaitUpload g;
      g.ParseFromString(r.payload);
      return "sent: gait upload (" + std::to_string(g.json().size()) + " bytes)";
    }
    case rec::RecordType::kServoWrite: {
      wire::ServoWrite w;
      if (!w.ParseFromString(r.payload)) return "sent: servo write (unreadable)";
      std::string s = "sent: servo " + std::to_string(w.joint());
      if (w.set_torque_enable()) s += w.torque_enable() ? " torque on" : " torque off";
      if (w.set_torque_limit()) s += " torque limit " + std::to_string(w.torque_limit());
      return s;
    }
    case rec::RecordType::kSimControl: {
      wire::SimControl c;
      if (!c.ParseFromString(r.payload)) return "sent: sim control (unreadable)";
      if (c.has_reset()) return "sent: sim reset (seed " + std::to_string(c.reset().seed()) + ")";
      if (c.has_force()) return "sent: sim push of " + c.force().body();
      if (c.has_hold()) return "sent: sim hold of " + c.hold().body();
      if (c.has_fault()) return "sent: sim fault on joint " + std::to_string(c.fault().joint());
      if (c.has_bias()) return "sent: sim IMU bias";
      return "sent: sim control";
    }
    default:
      return "";
  }
}

std::string json_text(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "–";
  return it->is_string() ? it->get<std::string>() : it->dump();
}

std::string marker_text(const rec::EpisodeMarker& m) {
  std::string s = "episode " + std::to_string(m.episode) +
                  (m.event == rec::EpisodeMarker::Event::kStart ? " start" : " end");
  if (std::isfinite(m.reward)) s += fmt(": return %.3g", m.reward);
  if (m.steps >= 0) s += ", " + std::to_string(m.steps) + " steps";
  if (m.event == rec::EpisodeMarker::Event::kEnd && m.fall) s += ", fell";
  if (std::isfinite(m.speed_cm_s)) s += fmt(", %.2f cm/s", m.speed_cm_s);
  return s;
}
}  // namespace

ReplayLog::ReplayLog(const std::string& path) : path_(path) {
  rec::LogReader reader(path);  // throws LogError: not a log, bad header
  header_ = reader.header();
  file_size_ = reader.file_size();
  rec::LogRecord r;
  wire::StateFrame f;
  double t = 0.0, last_time = 0.0;
  bool have_frame = false;
  while (reader.next(r)) {
    ++records_;
    const double now_t = have_frame ? t : 0.0;
    const double now_time = have_frame ? last_time : r.robot_time;
    switch (r.kind()) {
      case rec::RecordType::kState: {
        if (!f.ParseFromString(r.payload)) {
          ++bad_frames_;
          break;
        }
        if (have_frame) {
          const double dt = f.time() - last_time;
          t += dt >= 0.0 ? dt : kResetStep;
        }
        have_frame = true;
        last_time = f.time();
        ReplayFrameIndex ix;
        ix.time = f.time();
        ix.t = t;
        ix.cycle = f.cycle();
        ix.offset = r.offset + rec::kRecordHeaderSize;
        ix.size = static_cast<std::uint32_t>(r.payload.size());
        ix.mode = static_cast<int>(f.mode());
        index_.push_back(ix);
        break;
      }
      case rec::RecordType::kModeChange: {
        const auto j = nlohmann::json::parse(r.payload, nullptr, false);
        if (j.is_discarded()) break;
        events_.push_back({now_t, now_time, r.type,
                           "mode " + json_text(j, "from") + " → " + json_text(j, "to") +
                               (j.contains("status") && j["status"].is_string() &&
                                        !j["status"].get<std::string>().empty()
                                    ? " (" + j["status"].get<std::string>() + ")"
                                    : "")});
        break;
      }
      case rec::RecordType::kEpisode: {
        const auto j = nlohmann::json::parse(r.payload, nullptr, false);
        rec::EpisodeMarker m;
        if (j.is_discarded() || !rec::EpisodeMarker::from_json(j, m, nullptr)) break;
        markers_.push_back({now_t, now_time, m, marker_text(m)});
        break;
      }
      case rec::RecordType::kNote: {
        const auto j = nlohmann::json::parse(r.payload, nullptr, false);
        if (j.is_discarded()) break;
        events_.push_back({now_t, now_time, r.type, "note: " + json_text(j, "text")});
        break;
      }
      case rec::RecordType::kServerInfo:
        have_info_ = info_.ParseFromString(r.payload) || have_info_;
        break;
      case rec::RecordType::kJointTargets:
        break;  // 100 per second while walking a policy: in the log, not in the event list
      default: {
        const std::string text = command_text(r);
        if (!text.empty()) events_.push_back({now_t, now_time, r.type, text});
      }
    }
  }
  stop_ = reader.stop();
  in_.open(path, std::ios::binary);
  if (!in_) throw rec::LogError("cannot open " + path + " again to read its frames");
}

std::string ReplayLog::stop_text() const {
  if (stop_.clean) return "";
  return "the log " + stop_.text(file_size_) + "; showing the " + std::to_string(stop_.index) +
         " valid records before it";
}

std::size_t ReplayLog::at(double t) const {
  const auto it = std::upper_bound(index_.begin(), index_.end(), t,
                                   [](double v, const ReplayFrameIndex& ix) { return v < ix.t; });
  if (it == index_.begin()) return 0;
  return static_cast<std::size_t>(it - index_.begin()) - 1;
}

std::size_t ReplayLog::from(double t) const {
  const auto it = std::lower_bound(index_.begin(), index_.end(), t,
                                   [](const ReplayFrameIndex& ix, double v) { return ix.t < v; });
  return std::min(static_cast<std::size_t>(it - index_.begin()),
                  index_.empty() ? 0 : index_.size() - 1);
}

bool ReplayLog::frame(std::size_t i, wire::StateFrame& out, std::string* why) {
  if (i >= index_.size()) {
    if (why) *why = "no frame " + std::to_string(i);
    return false;
  }
  const ReplayFrameIndex& ix = index_[i];
  std::string buf(ix.size, '\0');
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(ix.offset));
  if (!in_.read(buf.data(), static_cast<std::streamsize>(buf.size())) ||
      !out.ParseFromString(buf)) {
    if (why) *why = path_ + " changed while open: frame " + std::to_string(i) + " cannot be read";
    return false;
  }
  return true;
}

Reestimate reestimate(const std::string& path, std::size_t frames, const RobotDescription& robot,
                      const EstimatorConfig& config) {
  Reestimate out;
  try {
    rec::LogReader reader(path);
    out.estimates.reserve(frames);
    bool mismatch = false;
    const rec::ReplayResult r = rec::replay_estimator(
        reader, robot, config, [&](const wire::StateFrame&, const Estimate& e) {
          if (out.estimates.size() < frames)
            out.estimates.push_back(e);
          else
            mismatch = true;
        });
    if (mismatch || out.estimates.size() != frames) {
      out.error = path + " changed while open: the replay read " +
                  std::to_string(out.estimates.size()) + " frames, the index has " +
                  std::to_string(frames);
      out.estimates.clear();
      return out;
    }
    out.report = r.report;
    out.ok = true;
    const auto& rv = r.report["replay_vs_recorded"];
    if (r.report["identical"].get<bool>()) {
      out.summary = "identical to the recorded estimates (" + std::to_string(r.compared) +
                    " frames compared, max |Δ| " + fmt("%.1g", r.max_abs_diff) + ")";
    } else {
      out.summary =
          std::to_string(r.compared) + " frames compared: max |Δ| " + fmt("%.3g", r.max_abs_diff) +
          ", fused gravity rms " + fmt("%.3g°", rv["gravity_fused_deg"]["rms"].get<double>()) +
          ", fused velocity rms " + fmt("%.3g m/s", rv["velocity_fused_m_s"]["rms"].get<double>());
      if (r.validity_mismatches)
        out.summary += ", " + std::to_string(r.validity_mismatches) + " validity mismatches";
    }
    if (r.started_mid_run)
      out.summary += " — the log starts mid-run: the IMU-only estimates cannot match";
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace bipedlab::ui
