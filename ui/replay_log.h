// replay_log: a session log opened for replay in the app (docs/ui.md). Opening reads the log
// once: it keeps the header, an index of the state frames (robot time, a timeline position,
// where the frame's payload lies in the file, its mode), the mode changes, the commands, notes
// and episode markers; a frame itself is read back from the file when it is shown, so an hour
// of log costs a few MB of memory, not its 0.5 GB. A log cut short or corrupted opens to its
// last valid record (stop() says where it stops); a file that is not a log throws rec::LogError.
//
// The timeline: seconds from the first frame, following the robot's time; where the robot's
// time goes back (a sim reset) the timeline goes on by one control period, so it never
// decreases and a scrub position names one frame.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "rec/session_log.h"
#include "rec/session_recorder.h"

namespace bipedlab::ui {

struct ReplayFrameIndex {
  double time = 0.0;  // robot time (s)
  double t = 0.0;     // timeline (s from the first frame, never decreasing)
  std::uint64_t cycle = 0;
  std::uint64_t offset = 0;  // of the payload in the file
  std::uint32_t size = 0;    // payload bytes
  int mode = 0;              // wire::ModeKind
};

// a mode change, a command sent or a note, on the timeline
struct ReplayEvent {
  double t = 0.0, time = 0.0;  // timeline and robot time of the newest frame before it
  std::uint8_t type = 0;       // rec::RecordType
  std::string text;            // one line: "mode stand → gait", "sent: mode stand", "note: ..."
};

struct ReplayMarker {
  double t = 0.0, time = 0.0;
  rec::EpisodeMarker marker;
  std::string text;  // "episode 3 end: return 12.4, 200 steps, fell, 3.1 cm/s"
};

class ReplayLog {
 public:
  // reads the log's index; throws rec::LogError (cannot open, not a session log, bad header)
  explicit ReplayLog(const std::string& path);

  const std::string& path() const { return path_; }
  const rec::LogHeader& header() const { return header_; }
  // where reading stopped; complete() when the file ends after a whole record
  const rec::LogStop& stop() const { return stop_; }
  bool complete() const { return stop_.clean; }
  // "the log stops at byte N (record M): why (K bytes from there not read); showing the M
  // valid records before it" ("" when complete)
  std::string stop_text() const;
  std::uint64_t file_size() const { return file_size_; }
  std::uint64_t records() const { return records_; }
  std::uint64_t bad_frames() const { return bad_frames_; }  // state records that did not parse

  std::size_t frames() const { return index_.size(); }
  const ReplayFrameIndex& index(std::size_t i) const { return index_[i]; }
  double duration() const { return index_.empty() ? 0.0 : index_.back().t; }
  // the frame shown at timeline position t: the last one at or before t (0 before the first)
  std::size_t at(double t) const;
  // the first frame at or after timeline position t
  std::size_t from(double t) const;
  // read frame i back from the file; false (with why) if the file changed under us
  bool frame(std::size_t i, wire::StateFrame& out, std::string* why = nullptr);
  // the last server info in the log (its robot, backend), if any
  bool has_server_info() const { return have_info_; }
  const wire::ServerInfo& server_info() const { return info_; }
  const std::vector<ReplayEvent>& events() const { return events_; }
  const std::vector<ReplayMarker>& markers() const { return markers_; }

 private:
  std::string path_;
  rec::LogHeader header_;
  rec::LogStop stop_;
  std::uint64_t file_size_ = 0, records_ = 0, bad_frames_ = 0;
  std::vector<ReplayFrameIndex> index_;
  std::vector<ReplayEvent> events_;
  std::vector<ReplayMarker> markers_;
  wire::ServerInfo info_;
  bool have_info_ = false;
  std::ifstream in_;
};

// the estimator re-run over a log (rec::replay_estimator): one estimate per indexed frame
struct Reestimate {
  bool ok = false;
  std::string error;
  std::vector<Estimate> estimates;  // estimates[i] after frame i of the ReplayLog
  nlohmann::json report;            // replay_estimator's report (docs/session-log.md)
  // one line: "identical to the recorded estimates" / "max |Δ| 0.012, gravity rms 0.3°, ..."
  std::string summary;
};
// runs on any thread (it opens the log anew); `frames` is the ReplayLog's frame count, checked
Reestimate reestimate(const std::string& path, std::size_t frames, const RobotDescription& robot,
                      const EstimatorConfig& config);

}  // namespace bipedlab::ui
