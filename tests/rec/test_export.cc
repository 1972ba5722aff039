// exports of a session log: CSV (header, one row per frame) and MCAP (structure, CRCs, chunks
// and indexes, summary offsets, JSON Schemas that describe every message, protobuf messages
// that decode with their embedded FileDescriptorSets, the robot's transforms)
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "net/foxglove.pb.h"
#include "rec/export.h"
#include "rec/mcap.h"
#include "rec/mcap_check.h"
#include "rec/session_recorder.h"
#include "test_util.h"

namespace bipedlab::rec {
namespace {

using test::make_frame;
using test::TempDir;

constexpr int kFrames = 150;

// a session: frames with truth, commands, a mode change, episodes and a note
void write_session(const std::string& path) {
  SessionRecorder rec(path, test::test_info());
  wire::ServerInfo info;
  info.set_backend("sim");
  rec.server_info(info);
  rec.mode_command(wire::MODE_GAIT);
  for (int k = 0; k < kFrames; ++k) {
    if (k == 30) {
      EpisodeMarker m;
      m.event = EpisodeMarker::Event::kStart;
      m.episode = 1;
      rec.episode(m);
    }
    if (k == 60) {
      wire::SimControl sc;
      sc.mutable_reset()->set_seed(4);
      rec.sim_control(sc);
      rec.joint_targets(JointVector::Constant(0.1), 0.7);
    }
    if (k == 120) {
      EpisodeMarker m;
      m.episode = 1;
      m.reward = 3.5;
      m.steps = 90;
      m.fall = false;
      rec.episode(m);
      rec.note("episode 1 done");
    }
    rec.state(make_frame(std::uint64_t(k)));
  }
  ASSERT_TRUE(rec.close());
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

// a small JSON Schema check: type, properties, required, enum (what the export's schemas use)
bool conforms(const nlohmann::json& v, const nlohmann::json& s, std::string& why,
              const std::string& at = "") {
  if (s.contains("enum")) {
    bool found = false;
    for (const auto& e : s["enum"]) found = found || e == v;
    if (!found) return why = at + ": not in enum", false;
  }
  if (s.contains("type")) {
    std::vector<std::string> types;
    if (s["type"].is_array())
      for (const auto& t : s["type"]) types.push_back(t);
    else
      types.push_back(s["type"]);
    bool ok = false;
    for (const auto& t : types)
      ok = ok || (t == "object" && v.is_object()) || (t == "number" && v.is_number()) ||
           (t == "integer" && v.is_number_integer()) || (t == "boolean" && v.is_boolean()) ||
           (t == "string" && v.is_string()) || (t == "null" && v.is_null()) ||
           (t == "array" && v.is_array());
    if (!ok) return why = at + ": expected " + s["type"].dump() + ", got " + v.dump(), false;
  }
  if (v.is_object() && s.contains("required"))
    for (const auto& k : s["required"])
      if (!v.contains(k.get<std::string>())) return why = at + ": missing " + k.dump(), false;
  if (v.is_object() && s.contains("properties"))
    for (auto it = s["properties"].begin(); it != s["properties"].end(); ++it)
      if (v.contains(it.key()) && !conforms(v[it.key()], it.value(), why, at + "/" + it.key()))
        return false;
  return true;
}

// every message of an MCAP file with its channel's topic and schema (JSON channels), read
// through check_mcap
struct McapMessages {
  std::map<std::string, nlohmann::json> schema;  // topic → parsed schema
  std::vector<std::pair<std::string, nlohmann::json>> messages;
  McapCheck check;
};
McapMessages read_messages(const std::string& path) {
  McapMessages out;
  out.check = check_mcap(path, [&](const std::string& topic, std::uint64_t, const std::string& d) {
    out.messages.emplace_back(topic, nlohmann::json::parse(d, nullptr, false));
  });
  for (const auto& [ch, topic] : out.check.topics)
    out.schema[topic] = nlohmann::json::parse(out.check.schemas.at(out.check.channel_schema.at(ch)),
                                              nullptr, false);
  return out;
}

McapExportOptions json_options(const std::string& compression = "zstd") {
  McapExportOptions o;
  o.encoding = "json";
  o.mcap.compression = compression == "none" ? "" : compression;
  return o;
}

// a small robot: a torso with the IMU, and two one-hinge legs ending in soles
RobotTree small_tree() {
  RobotTree t;
  t.name = "small";
  auto link = [&](const std::string& name, int parent, int joint, const Eigen::Vector3d& at) {
    TreeLink l;
    l.name = name;
    l.parent = parent;
    l.joint = joint;
    l.joint_name = name + "_joint";
    l.origin.translation() = at;
    l.axis = Eigen::Vector3d::UnitY();
    l.mass = parent < 0 ? 0.5 : 0.05;
    LinkShape s;
    s.size = Eigen::Vector3d(0.02, 0.02, 0.02);
    l.shapes.push_back(s);
    t.links.push_back(l);
  };
  link("torso", -1, -1, Eigen::Vector3d::Zero());
  link("l_leg", 0, kLHipPitch, Eigen::Vector3d(0, 0.05, -0.03));
  link("r_leg", 0, kRHipPitch, Eigen::Vector3d(0, -0.05, -0.03));
  link("imu", 0, -1, Eigen::Vector3d(0.008, 0, 0.1));
  link("l_sole", 1, -1, Eigen::Vector3d(0, 0, -0.2));
  link("r_sole", 2, -1, Eigen::Vector3d(0, 0, -0.2));
  return t;
}

TEST(ExportCsv, HeaderAndOneRowPerFrame) {
  TempDir d;
  write_session(d.file("s.blog"));
  LogReader log(d.file("s.blog"));
  const ExportResult r = export_csv(log, d.file("s.csv"));
  EXPECT_EQ(r.frames, std::uint64_t(kFrames));
  EXPECT_TRUE(r.stop.clean);
  std::ifstream in(d.file("s.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto header = split(line);
  EXPECT_EQ(header, csv_columns(log_joint_names(log.header()), true));
  EXPECT_EQ(header.front(), "time");
  for (const char* col :
       {"/servo/l_knee/position_deg", "/imu/gyro/x", "/estimate/fused/velocity/x",
        "/estimate/model/gravity/z", "/touch/left", "/truth/imu_lin_vel/x", "/episode/index"})
    EXPECT_NE(std::find(header.begin(), header.end(), col), header.end()) << col;
  const auto knee = std::size_t(
      std::find(header.begin(), header.end(), "/servo/l_knee/position_deg") - header.begin());
  const auto episode = header.size() - 1;
  int rows = 0;
  while (std::getline(in, line)) {
    const auto cells = split(line);
    ASSERT_EQ(cells.size(), header.size()) << "row " << rows;
    EXPECT_NEAR(std::stod(cells[0]), 0.01 * rows, 1e-9);
    const wire::StateFrame f = make_frame(std::uint64_t(rows));
    const int l_knee =
        int(std::find(kJointNames.begin(), kJointNames.end(), std::string("l_knee")) -
            kJointNames.begin());
    EXPECT_NEAR(std::stod(cells[knee]), f.servos(l_knee).angle_rad() * 180 / M_PI, 1e-6);
    // the episode column: 1 between the start marker (before frame 30) and the end (before 120)
    EXPECT_EQ(cells[episode], rows >= 30 && rows < 120 ? "1" : "") << "row " << rows;
    ++rows;
  }
  EXPECT_EQ(rows, kFrames);
}

TEST(ExportMcap, StructurallyValidWithJsonSchemaChannels) {
  for (const char* compression : {"zstd", "none"}) {
    TempDir d;
    write_session(d.file("s.blog"));
    LogReader log(d.file("s.blog"));
    const ExportResult r = export_mcap(log, d.file("s.mcap"), json_options(compression));
    EXPECT_EQ(r.frames, std::uint64_t(kFrames));
    const McapMessages m = read_messages(d.file("s.mcap"));
    const McapCheck& c = m.check;
    ASSERT_TRUE(c.ok) << c.error;
    EXPECT_TRUE(c.data_crc_checked);
    EXPECT_TRUE(c.summary_crc_checked);
    EXPECT_EQ(c.message_count, r.messages);
    EXPECT_EQ(c.indexed_messages, r.messages);  // every message in a Message Index
    EXPECT_GE(c.chunks, 1u);
    EXPECT_EQ(c.compressed_chunks, std::string(compression) == "zstd" ? c.chunks : 0u);
    EXPECT_EQ(c.records.at(mcap_op::kDataEnd), 1u);
    EXPECT_EQ(c.records.at(mcap_op::kChunkIndex), c.chunks);
    // schemas, channels, statistics, chunk indexes, metadata indexes
    EXPECT_EQ(c.records.at(mcap_op::kSummaryOffset), 5u);
    std::map<std::string, std::uint64_t> per_topic;
    for (const auto& [id, n] : c.messages) per_topic[c.topics.at(id)] = n;
    for (const char* t : {"/servos", "/imu", "/touch", "/estimate", "/truth", "/status"})
      EXPECT_EQ(per_topic[t], std::uint64_t(kFrames)) << t;
    EXPECT_EQ(per_topic["/episode"], 2u);
    EXPECT_EQ(per_topic["/notes"], 1u);
    EXPECT_EQ(per_topic["/mode"], 2u);      // → stand, stand → gait
    EXPECT_EQ(per_topic["/commands"], 3u);  // mode, sim reset, joint targets
    // every schema is JSON, a JSON Schema object, and describes every message of its channel
    for (const auto& [id, data] : c.schemas) {
      const nlohmann::json s = nlohmann::json::parse(data, nullptr, false);
      ASSERT_TRUE(s.is_object()) << "schema " << id;
      EXPECT_EQ(s["type"], "object");
      EXPECT_TRUE(s["properties"].is_object());
      EXPECT_TRUE(s.contains("$schema"));
    }
    ASSERT_EQ(m.messages.size(), r.messages);
    std::string why;
    for (const auto& [topic, msg] : m.messages)
      ASSERT_TRUE(conforms(msg, m.schema.at(topic), why, topic)) << why << "\n" << msg.dump();
  }
}

// a protobuf message from an embedded FileDescriptorSet
struct Decoded {
  google::protobuf::DescriptorPool pool;
  std::unique_ptr<google::protobuf::DynamicMessageFactory> factory;
  std::unique_ptr<google::protobuf::Message> msg;
};
std::unique_ptr<Decoded> decode(const std::string& schema_name, const std::string& set_bytes,
                                const std::string& data) {
  auto d = std::make_unique<Decoded>();
  google::protobuf::FileDescriptorSet set;
  if (!set.ParseFromString(set_bytes)) return nullptr;
  for (const auto& f : set.file())
    if (!d->pool.BuildFile(f)) return nullptr;
  const google::protobuf::Descriptor* desc = d->pool.FindMessageTypeByName(schema_name);
  if (!desc) return nullptr;
  d->factory = std::make_unique<google::protobuf::DynamicMessageFactory>(&d->pool);
  d->msg.reset(d->factory->GetPrototype(desc)->New());
  if (!d->msg->ParseFromString(data)) return nullptr;
  return d;
}

TEST(ExportMcap, ProtobufChannelsDecodeWithTheirEmbeddedSchemas) {
  TempDir d;
  write_session(d.file("s.blog"));
  LogReader log(d.file("s.blog"));
  const ExportResult r = export_mcap(log, d.file("s.mcap"));  // protobuf + zstd by default
  std::vector<std::pair<std::string, std::string>> msgs;
  const McapCheck c =
      check_mcap(d.file("s.mcap"), [&](const std::string& t, std::uint64_t,
                                       const std::string& data) { msgs.emplace_back(t, data); });
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_GE(c.compressed_chunks, 1u);
  EXPECT_EQ(c.indexed_messages, r.messages);
  EXPECT_EQ(r.per_channel.at("/state"), std::uint64_t(kFrames));
  EXPECT_EQ(r.per_channel.at("/server_info"), 1u);
  EXPECT_EQ(r.per_channel.at("/commands/mode"), 1u);
  EXPECT_EQ(r.per_channel.at("/commands/sim_control"), 1u);
  EXPECT_EQ(r.per_channel.at("/commands/joint_targets"), 1u);
  EXPECT_EQ(r.per_channel.at("/mode"), 2u);   // the log's JSON records stay JSON
  EXPECT_EQ(r.per_channel.count("/tf"), 0u);  // no robot tree given
  std::map<std::string, std::uint16_t> channel;
  for (const auto& [id, t] : c.topics) channel[t] = id;
  const std::uint16_t sid = c.channel_schema.at(channel.at("/state"));
  EXPECT_EQ(c.schema_names.at(sid), "bipedlab.wire.StateFrame");
  EXPECT_EQ(c.encodings.at(channel.at("/state")), "protobuf");
  std::uint64_t cycle = 0;
  for (const auto& [t, data] : msgs) {
    if (t != "/state") continue;
    auto m = decode("bipedlab.wire.StateFrame", c.schemas.at(sid), data);
    ASSERT_TRUE(m);
    const auto* refl = m->msg->GetReflection();
    const auto* desc = m->msg->GetDescriptor();
    EXPECT_EQ(refl->GetUInt64(*m->msg, desc->FindFieldByName("cycle")), cycle);
    EXPECT_EQ(refl->FieldSize(*m->msg, desc->FindFieldByName("servos")), kNumJoints);
    ++cycle;
  }
  EXPECT_EQ(cycle, std::uint64_t(kFrames));
}

TEST(ExportMcap, TheRobotsTransformsSceneAndUrdf) {
  for (const char* encoding : {"protobuf", "json"}) {
    TempDir d;
    write_session(d.file("s.blog"));
    LogReader log(d.file("s.blog"));
    const RobotTree tree = small_tree();
    McapExportOptions o;
    o.encoding = encoding;
    o.robot = &tree;
    o.urdf = "<robot name=\"small\"/>";
    const ExportResult r = export_mcap(log, d.file("s.mcap"), o);
    std::vector<std::string> tfs;
    const McapCheck c = check_mcap(
        d.file("s.mcap"), [&](const std::string& t, std::uint64_t, const std::string& data) {
          if (t == "/tf") tfs.push_back(data);
        });
    ASSERT_TRUE(c.ok) << c.error;
    EXPECT_EQ(r.per_channel.at("/tf"), std::uint64_t(kFrames)) << encoding;
    EXPECT_EQ(r.per_channel.at("/scene"), 2u) << encoding;  // frames 0 and 100
    EXPECT_EQ(c.attachments.at("robot.urdf"), o.urdf);
    ASSERT_EQ(tfs.size(), std::size_t(kFrames));
    // frame 0: world → torso (the truth's base), the two hinges and the three fixed links;
    // frame 1: without the fixed links
    for (int k = 0; k < 2; ++k) {
      std::vector<std::pair<std::string, std::string>> pairs;
      double torso_z = 0;
      if (std::string(encoding) == "protobuf") {
        foxglove::FrameTransforms m;
        ASSERT_TRUE(m.ParseFromString(tfs[std::size_t(k)]));
        for (const auto& t : m.transforms())
          pairs.emplace_back(t.parent_frame_id(), t.child_frame_id());
        torso_z = m.transforms(0).translation().z();
      } else {
        const nlohmann::json j = nlohmann::json::parse(tfs[std::size_t(k)]);
        for (const auto& t : j["transforms"])
          pairs.emplace_back(t["parent_frame_id"], t["child_frame_id"]);
        torso_z = j["transforms"][0]["translation"]["z"];
      }
      ASSERT_EQ(pairs.size(), k == 0 ? 6u : 3u) << encoding;
      EXPECT_EQ(pairs[0], std::make_pair(std::string("world"), std::string("torso")));
      EXPECT_EQ(pairs[1], std::make_pair(std::string("torso"), std::string("l_leg")));
      EXPECT_NEAR(torso_z, make_frame(std::uint64_t(k)).truth().base_pos().z(), 1e-12);
    }
  }
}

TEST(ExportMcap, AnUnknownEncodingOrCompressionIsRefused) {
  TempDir d;
  write_session(d.file("s.blog"));
  LogReader log(d.file("s.blog"));
  McapExportOptions o;
  o.encoding = "xml";
  EXPECT_THROW(export_mcap(log, d.file("a.mcap"), o), std::invalid_argument);
  o = McapExportOptions{};
  o.mcap.compression = "lz4";
  EXPECT_THROW(export_mcap(log, d.file("b.mcap"), o), std::invalid_argument);
}

TEST(McapWriter, SplitsChunksAtTheirSizeAndIndexesEveryMessage) {
  TempDir d;
  McapOptions o;
  o.chunk_size = 4096;
  {
    McapWriter w(d.file("w.mcap"), "", "test", o);
    const std::uint16_t s = w.add_schema("x", "jsonschema", "{\"type\":\"object\"}");
    const std::uint16_t a = w.add_channel(s, "/a", "json"), b = w.add_channel(s, "/b", "json");
    for (int i = 0; i < 1000; ++i)
      w.message(i % 3 ? a : b, std::uint64_t(i) * 10, 0, "{\"i\":" + std::to_string(i) + "}");
    w.metadata("m", {{"k", "v"}});
    w.attachment("a.txt", "text/plain", 5, "hello");
    w.close();
    EXPECT_GT(w.chunks(), 3u);
  }
  std::vector<std::uint64_t> times;
  const McapCheck c = check_mcap(d.file("w.mcap"), [&](const std::string&, std::uint64_t t,
                                                       const std::string&) { times.push_back(t); });
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.message_count, 1000u);
  EXPECT_EQ(c.indexed_messages, 1000u);
  EXPECT_GT(c.chunks, 3u);
  EXPECT_EQ(c.attachments.at("a.txt"), "hello");
  EXPECT_TRUE(std::is_sorted(times.begin(), times.end()));
}

TEST(ExportMcap, ATruncatedLogStillGivesAValidFile) {
  TempDir d;
  write_session(d.file("s.blog"));
  const std::string bytes = test::read_file(d.file("s.blog"));
  std::mt19937_64 rng(5);
  for (int i = 0; i < 5; ++i) {
    const std::size_t at = 600 + rng() % (bytes.size() - 600);
    test::write_file(d.file("cut.blog"), bytes.substr(0, at));
    LogReader log(d.file("cut.blog"));
    const ExportResult r = export_mcap(log, d.file("cut.mcap"), json_options());
    EXPECT_LE(r.frames, std::uint64_t(kFrames));
    const McapCheck c = check_mcap(d.file("cut.mcap"));
    EXPECT_TRUE(c.ok) << c.error;
    EXPECT_EQ(c.message_count, r.messages);
  }
}

TEST(McapCheck, CatchesCorruption) {
  TempDir d;
  write_session(d.file("s.blog"));
  LogReader log(d.file("s.blog"));
  export_mcap(log, d.file("s.mcap"));
  const std::string good = test::read_file(d.file("s.mcap"));
  ASSERT_TRUE(check_mcap(d.file("s.mcap")).ok);
  std::mt19937_64 rng(11);
  int caught = 0;
  for (int i = 0; i < 40; ++i) {
    std::string b = good;
    const std::size_t at = rng() % b.size();
    b[at] = static_cast<char>(b[at] ^ 0x20);
    test::write_file(d.file("bad.mcap"), b);
    if (!check_mcap(d.file("bad.mcap")).ok) ++caught;
  }
  // a flipped bit anywhere is caught: by the CRCs, the record lengths or the magic
  EXPECT_EQ(caught, 40);
  test::write_file(d.file("short.mcap"), good.substr(0, good.size() - 3));
  EXPECT_FALSE(check_mcap(d.file("short.mcap")).ok);
}

}  // namespace
}  // namespace bipedlab::rec
