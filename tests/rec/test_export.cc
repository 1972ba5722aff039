// exports of a session log: CSV (header, one row per frame) and MCAP (structure, CRCs, summary
// offsets, JSON Schemas that describe every message)
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "rec/export.h"
#include "rec/mcap.h"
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

// every message of an MCAP file with its channel's topic and schema
struct McapMessages {
  std::map<std::string, nlohmann::json> schema;  // topic → parsed schema
  std::vector<std::pair<std::string, nlohmann::json>> messages;
};
McapMessages read_messages(const std::string& path) {
  McapMessages out;
  const std::string b = test::read_file(path);
  std::map<std::uint16_t, std::string> topic;
  std::map<std::uint16_t, std::string> schema_data;
  auto u = [&](std::size_t p, int n) {
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i)
      v |= std::uint64_t(static_cast<unsigned char>(b[p + std::size_t(i)])) << (8 * i);
    return v;
  };
  std::size_t p = 8;
  while (p + 9 <= b.size() - 8) {
    const auto op = static_cast<std::uint8_t>(b[p]);
    const std::uint64_t len = u(p + 1, 8);
    const std::size_t body = p + 9;
    if (op == 0x0F) break;  // Data End
    if (op == 0x03) {
      const auto id = std::uint16_t(u(body, 2));
      std::size_t q = body + 2;
      q += 4 + u(q, 4);  // name
      q += 4 + u(q, 4);  // encoding
      schema_data[id] = b.substr(q + 4, u(q, 4));
    } else if (op == 0x04) {
      const auto id = std::uint16_t(u(body, 2)), sid = std::uint16_t(u(body + 2, 2));
      topic[id] = b.substr(body + 8, u(body + 4, 4));
      out.schema[topic[id]] = nlohmann::json::parse(schema_data.at(sid));
    } else if (op == 0x05) {
      const auto ch = std::uint16_t(u(body, 2));
      out.messages.emplace_back(topic.at(ch), nlohmann::json::parse(b.substr(body + 22, len - 22)));
    }
    p = body + len;
  }
  return out;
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
  TempDir d;
  write_session(d.file("s.blog"));
  LogReader log(d.file("s.blog"));
  const ExportResult r = export_mcap(log, d.file("s.mcap"));
  EXPECT_EQ(r.frames, std::uint64_t(kFrames));
  const McapCheck c = check_mcap(d.file("s.mcap"));
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_TRUE(c.data_crc_checked);
  EXPECT_TRUE(c.summary_crc_checked);
  EXPECT_EQ(c.message_count, r.messages);
  EXPECT_EQ(c.records.at(mcap_op::kDataEnd), 1u);
  EXPECT_EQ(c.records.at(mcap_op::kSummaryOffset), 3u);  // schemas, channels, statistics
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
  const McapMessages m = read_messages(d.file("s.mcap"));
  ASSERT_EQ(m.messages.size(), r.messages);
  std::string why;
  for (const auto& [topic, msg] : m.messages)
    ASSERT_TRUE(conforms(msg, m.schema.at(topic), why, topic)) << why << "\n" << msg.dump();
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
    const ExportResult r = export_mcap(log, d.file("cut.mcap"));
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
