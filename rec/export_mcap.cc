// export_mcap: a session log as an MCAP file (docs/session-log.md, "MCAP"): the frames and
// commands as protobuf wire messages (schemas: FileDescriptorSets of net/proto/bipedlab.proto)
// or as JSON, the log's JSON records (mode changes, episode markers, notes) as JSON, and with
// a robot tree the robot's transforms and shapes for Foxglove's 3D panel
#include <cmath>
#include <functional>
#include <stdexcept>

#include "net/foxglove.pb.h"
#include "rec/export.h"
#include "rec/foxglove_messages.h"
#include "rec/proto_schema.h"
#include "rec/robot_frames.h"
#include "rec/session_recorder.h"

namespace bipedlab::rec {

namespace {

std::string safe_dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// the log's records on a monotonic MCAP timeline: the first frame's wall time plus robot time
struct Timeline {
  bool anchored = false;
  double t0 = 0.0;
  std::uint64_t anchor_ns = 0, last_ns = 0;
  std::uint64_t log_time(const LogRecord& r) {
    const std::uint64_t wall_ns = r.wall_us > 0 ? std::uint64_t(r.wall_us) * 1000u : 0u;
    std::uint64_t t = wall_ns;
    if (std::isfinite(r.robot_time)) {
      if (!anchored) {
        anchored = true;
        t0 = r.robot_time;
        anchor_ns = wall_ns;
      }
      const double dt = (r.robot_time - t0) * 1e9;
      t = dt >= 0 ? anchor_ns + static_cast<std::uint64_t>(std::llround(dt))
                  : anchor_ns - std::min(anchor_ns, std::uint64_t(std::llround(-dt)));
    } else if (anchored) {
      t = last_ns;
    }
    if (t < last_ns) t = last_ns;
    last_ns = t;
    return t;
  }
};

// the wire message type of a protobuf record ("" for the log's JSON records)
const google::protobuf::Descriptor* record_descriptor(RecordType t) {
  switch (t) {
    case RecordType::kState:
      return wire::StateFrame::descriptor();
    case RecordType::kModeCommand:
      return wire::ModeCommand::descriptor();
    case RecordType::kJointTargets:
      return wire::JointTargets::descriptor();
    case RecordType::kPostureUpload:
      return wire::PostureUpload::descriptor();
    case RecordType::kGaitUpload:
      return wire::GaitUpload::descriptor();
    case RecordType::kServoWrite:
      return wire::ServoWrite::descriptor();
    case RecordType::kSimControl:
      return wire::SimControl::descriptor();
    case RecordType::kServerInfo:
      return wire::ServerInfo::descriptor();
    default:
      return nullptr;
  }
}

// the session header's fields as MCAP metadata (strings as they are, the rest as JSON)
std::map<std::string, std::string> header_metadata(const LogHeader& h) {
  std::map<std::string, std::string> m;
  for (auto it = h.info.begin(); it != h.info.end(); ++it)
    m[it.key()] = it->is_string() ? it->get<std::string>() : safe_dump(*it);
  return m;
}

class Exporter {
 public:
  Exporter(LogReader& log, const std::string& path, const McapExportOptions& o)
      : log_(log),
        o_(o),
        proto_(check_encoding(o.encoding)),
        joints_(log_joint_names(log.header())),
        schemas_(mcap_schemas(joints_)),
        w_(path, "", "bipedlab session log export", o.mcap) {
    if (o_.robot) frames_ = std::make_unique<RobotFrames>(*o_.robot);
  }

  ExportResult run() {
    res_.log_size = log_.file_size();
    w_.metadata("bipedlab-session", header_metadata(log_.header()));
    LogRecord r;
    bool attached = false;
    while (log_.next(r)) {
      ++res_.records;
      const std::uint64_t ts = tl_.log_time(r);
      const std::uint64_t pub = r.wall_us > 0 ? std::uint64_t(r.wall_us) * 1000u : ts;
      if (!attached && !o_.urdf.empty()) {
        w_.attachment("robot.urdf", "application/xml", ts, o_.urdf);
        attached = true;
      }
      record(r, ts, pub);
    }
    res_.stop = log_.stop();
    w_.close();
    return res_;
  }

 private:
  static bool check_encoding(const std::string& e) {
    if (e != "protobuf" && e != "json")
      throw std::invalid_argument("MCAP encoding '" + e + "' (expected protobuf or json)");
    return e == "protobuf";
  }

  // a channel by topic, created (schema and channel records) before its first message
  std::uint16_t channel(const std::string& topic, const std::string& schema_name,
                        const std::string& schema_encoding,
                        const std::function<std::string()>& schema_data,
                        const std::string& message_encoding) {
    const auto it = ids_.find(topic);
    if (it != ids_.end()) return it->second;
    const std::uint16_t sid = w_.add_schema(schema_name, schema_encoding, schema_data());
    return ids_[topic] = w_.add_channel(sid, topic, message_encoding);
  }
  void emit(std::uint16_t ch, const std::string& topic, std::uint64_t ts, std::uint64_t pub,
            const std::string& data) {
    w_.message(ch, ts, pub, data);
    ++res_.per_channel[topic];
    ++res_.messages;
  }
  void json(const std::string& topic, std::uint64_t ts, std::uint64_t pub,
            const nlohmann::json& msg) {
    const std::uint16_t ch = channel(
        topic, "bipedlab" + topic, "jsonschema", [&] { return schemas_.at(topic).dump(); }, "json");
    emit(ch, topic, ts, pub, safe_dump(msg));
  }
  void proto(const std::string& topic, const google::protobuf::Descriptor* d, std::uint64_t ts,
             std::uint64_t pub, const std::string& bytes) {
    const std::uint16_t ch = channel(
        topic, d->full_name(), "protobuf", [&] { return file_descriptor_set(d); }, "protobuf");
    emit(ch, topic, ts, pub, bytes);
  }

  void record(const LogRecord& r, std::uint64_t ts, std::uint64_t pub) {
    const double t = std::isfinite(r.robot_time) ? r.robot_time : 0.0;
    switch (r.kind()) {
      case RecordType::kState:
        return state(r, ts, pub);
      case RecordType::kModeChange: {
        nlohmann::json j = nlohmann::json::parse(r.payload, nullptr, false);
        if (!j.is_object() || !j.contains("to") || !j["to"].is_string()) return;
        return json("/mode", ts, pub,
                    {{"time", t},
                     {"from", j.value("from", nlohmann::json())},
                     {"to", j["to"]},
                     {"status", j.value("status", std::string())}});
      }
      case RecordType::kEpisode: {
        EpisodeMarker m;
        if (!EpisodeMarker::from_json(nlohmann::json::parse(r.payload, nullptr, false), m, nullptr))
          return;
        nlohmann::json j = m.to_json();
        j["time"] = t;
        return json("/episode", ts, pub, j);
      }
      case RecordType::kNote: {
        nlohmann::json j = nlohmann::json::parse(r.payload, nullptr, false);
        if (!j.is_object() || !j.contains("text") || !j["text"].is_string()) return;
        return json("/notes", ts, pub, {{"time", t}, {"text", j["text"]}});
      }
      default:
        return command(r, ts, pub, t);
    }
  }

  void command(const LogRecord& r, std::uint64_t ts, std::uint64_t pub, double t) {
    const google::protobuf::Descriptor* d = record_descriptor(r.kind());
    if (!d) return;
    if (proto_) {
      std::unique_ptr<google::protobuf::Message> m(
          google::protobuf::MessageFactory::generated_factory()->GetPrototype(d)->New());
      if (!m->ParseFromString(r.payload)) return;
      const std::string name = r.kind() == RecordType::kServerInfo
                                   ? "/server_info"
                                   : "/commands/" + command_name(r.type);
      return proto(name, d, ts, pub, r.payload);
    }
    const std::string name = command_name(r.type);
    if (name.empty()) return;
    nlohmann::json msg = command_json(r);
    if (msg.is_null()) return;
    json("/commands", ts, pub, {{"time", t}, {"command", name}, {"message", msg}});
  }

  void state(const LogRecord& r, std::uint64_t ts, std::uint64_t pub) {
    if (!f_.ParseFromString(r.payload)) {
      ++res_.bad_frames;
      return;
    }
    if (proto_)
      proto("/state", wire::StateFrame::descriptor(), ts, pub, r.payload);
    else
      for (const auto& [topic, msg] : frame_messages(f_, joints_)) json(topic, ts, pub, msg);
    if (frames_) robot(ts, pub);
    ++res_.frames;
  }

  // the robot's transforms at this frame, and its shapes once every fixed_tf_every frames
  void robot(std::uint64_t ts, std::uint64_t pub) {
    const bool fixed = res_.frames % std::uint64_t(std::max(1, o_.fixed_tf_every)) == 0;
    const std::vector<FrameTf>& tfs = frames_->at(f_, fixed);
    if (proto_) {
      proto("/tf", foxglove::FrameTransforms::descriptor(), ts, pub,
            fox_.transforms_proto(tfs, ts));
      if (fixed)
        proto("/scene", foxglove::SceneUpdate::descriptor(), ts, pub,
              scene_update(*o_.robot, ts).SerializeAsString());
      return;
    }
    schemas_.emplace("/tf", transforms_json_schema());
    schemas_.emplace("/scene", scene_json_schema());
    emit(channel(
             "/tf", "foxglove.FrameTransforms", "jsonschema",
             [&] { return schemas_.at("/tf").dump(); }, "json"),
         "/tf", ts, pub, safe_dump(FoxgloveEncoder::transforms_json(tfs, ts)));
    if (fixed)
      emit(channel(
               "/scene", "foxglove.SceneUpdate", "jsonschema",
               [&] { return schemas_.at("/scene").dump(); }, "json"),
           "/scene", ts, pub, safe_dump(scene_json(*o_.robot, ts)));
  }

  LogReader& log_;
  const McapExportOptions& o_;
  const bool proto_;
  const std::vector<std::string> joints_;
  std::map<std::string, nlohmann::json> schemas_;
  McapWriter w_;
  std::unique_ptr<RobotFrames> frames_;
  FoxgloveEncoder fox_;
  std::map<std::string, std::uint16_t> ids_;
  Timeline tl_;
  wire::StateFrame f_;
  ExportResult res_;
};

}  // namespace

ExportResult export_mcap(LogReader& log, const std::string& out_path,
                         const McapExportOptions& options) {
  Exporter e(log, out_path, options);
  return e.run();
}

}  // namespace bipedlab::rec
