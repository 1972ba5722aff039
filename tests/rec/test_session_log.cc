// the session log: round trip, many writer threads, a torn tail at every kind of position,
// corrupted bytes caught by the CRC, a full disk, and a recorder killed with SIGKILL
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <random>
#include <thread>
#include <vector>

#include "rec/session_log.h"
#include "rec/session_recorder.h"
#include "test_util.h"

namespace bipedlab::rec {
namespace {

using test::make_frame;
using test::TempDir;

std::vector<LogRecord> read_all(const std::string& path, LogStop* stop = nullptr) {
  LogReader r(path);
  std::vector<LogRecord> out;
  LogRecord rec;
  while (r.next(rec)) out.push_back(rec);
  if (stop) *stop = r.stop();
  return out;
}

// a log of `n` records of every type, payload sizes from 0 to a few kB
std::vector<std::pair<RecordType, std::string>> write_mixed(const std::string& path, int n,
                                                            std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::pair<RecordType, std::string>> written;
  LogWriter w(path, test::test_info().to_json());
  for (int i = 0; i < n; ++i) {
    RecordType t;
    std::string payload;
    switch (i % 5) {
      case 0:
      case 1:
        t = RecordType::kState;
        payload = make_frame(std::uint64_t(i)).SerializeAsString();
        break;
      case 2:
        t = RecordType::kNote;
        payload = std::string(rng() % 50, 'x');  // also empty payloads
        break;
      case 3:
        t = RecordType::kEpisode;
        payload = R"({"event":"end","episode":)" + std::to_string(i) + "}";
        break;
      default:
        t = RecordType::kJointTargets;
        payload = std::string(rng() % 3000, char(rng() % 256));
    }
    EXPECT_TRUE(w.append(t, 0.01 * i, payload));
    written.emplace_back(t, payload);
  }
  EXPECT_TRUE(w.close());
  return written;
}

TEST(SessionLog, RoundTripKeepsEveryRecordAndTheHeader) {
  TempDir d;
  const std::string path = d.file("a.blog");
  const auto written = write_mixed(path, 200, 1);
  LogStop stop;
  LogReader r(path);
  EXPECT_EQ(r.header().robot_name(), "test-robot");
  EXPECT_EQ(r.header().robot_hash(), "0123456789abcdef");
  EXPECT_GT(r.header().start_unix_us(), 1600000000000000LL);
  EXPECT_EQ(r.header().info["joints"].size(), 18u);
  const auto recs = read_all(path, &stop);
  ASSERT_EQ(recs.size(), written.size());
  EXPECT_TRUE(stop.clean) << stop.why;
  for (std::size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(recs[i].kind(), written[i].first);
    EXPECT_EQ(recs[i].payload, written[i].second);
    EXPECT_DOUBLE_EQ(recs[i].robot_time, 0.01 * double(i));
    EXPECT_EQ(recs[i].index, i);
  }
  wire::StateFrame f;
  ASSERT_TRUE(f.ParseFromString(recs[0].payload));
  EXPECT_EQ(f.servos_size(), 18);
}

TEST(SessionLog, RecordsFromManyThreadsAreAllThereInEachThreadsOrder) {
  TempDir d;
  const std::string path = d.file("t.blog");
  constexpr int kThreads = 4, kEach = 2000;
  {
    LogWriter w(path, {});
    std::vector<std::thread> ts;
    for (int t = 0; t < kThreads; ++t)
      ts.emplace_back([&w, t] {
        for (int i = 0; i < kEach; ++i)
          ASSERT_TRUE(w.append(RecordType::kNote, t, std::to_string(t) + ":" + std::to_string(i)));
      });
    for (auto& t : ts) t.join();
    EXPECT_TRUE(w.close());
    EXPECT_EQ(w.stats().records, std::uint64_t(kThreads * kEach));
    EXPECT_EQ(w.stats().lost, 0u);
  }
  const auto recs = read_all(path);
  ASSERT_EQ(recs.size(), std::size_t(kThreads * kEach));
  std::vector<int> next(kThreads, 0);
  for (const auto& r : recs) {
    const auto colon = r.payload.find(':');
    const int t = std::stoi(r.payload.substr(0, colon)), i = std::stoi(r.payload.substr(colon + 1));
    EXPECT_EQ(i, next[std::size_t(t)]) << "thread " << t;
    next[std::size_t(t)] = i + 1;
  }
}

TEST(SessionLog, TruncatedAtAnyByteReadsBackToTheLastWholeRecord) {
  TempDir d;
  const std::string path = d.file("full.blog"), cut = d.file("cut.blog");
  write_mixed(path, 120, 2);
  const std::string bytes = test::read_file(path);
  const auto recs = read_all(path);
  const std::uint64_t header = LogReader(path).header().size;
  std::vector<std::uint64_t> ends;  // where each record ends
  for (const auto& r : recs) ends.push_back(r.offset + kRecordHeaderSize + r.payload.size());
  ASSERT_EQ(ends.back(), bytes.size());
  std::mt19937_64 rng(42);
  std::vector<std::uint64_t> positions;
  for (int i = 0; i < 400; ++i) positions.push_back(rng() % (bytes.size() + 1));
  for (std::uint64_t e : {ends[0], ends[5], ends[5] + 1, ends[5] - 1}) positions.push_back(e);
  for (std::uint64_t p : {header, header + 1, header + 31, header + 32}) positions.push_back(p);
  int headers_cut = 0;
  for (std::uint64_t at : positions) {
    test::write_file(cut, bytes.substr(0, at));
    if (at < header) {
      // inside the header: a clear error, never a crash
      EXPECT_THROW(LogReader r(cut), LogError) << "cut at " << at;
      ++headers_cut;
      continue;
    }
    LogStop stop;
    const auto got = read_all(cut, &stop);
    std::size_t whole = 0;
    while (whole < ends.size() && ends[whole] <= at) ++whole;
    ASSERT_EQ(got.size(), whole) << "cut at " << at;
    const std::uint64_t boundary = whole ? ends[whole - 1] : header;
    EXPECT_EQ(stop.offset, boundary) << "cut at " << at;
    EXPECT_EQ(stop.index, whole);
    EXPECT_EQ(stop.clean, at == boundary) << "cut at " << at << ": " << stop.why;
    if (!stop.clean) {
      EXPECT_NE(stop.why.find("truncated"), std::string::npos) << stop.why;
    }
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].payload, recs[i].payload);
  }
  EXPECT_GT(headers_cut, 0);
}

TEST(SessionLog, CorruptedBytesAreCaughtByTheCrc) {
  TempDir d;
  const std::string path = d.file("full.blog"), bad = d.file("bad.blog");
  write_mixed(path, 80, 3);
  const std::string bytes = test::read_file(path);
  const auto recs = read_all(path);
  const std::uint64_t header = LogReader(path).header().size;
  std::mt19937_64 rng(7);
  int header_flips = 0;
  for (int i = 0; i < 400; ++i) {
    std::string b = bytes;
    const std::uint64_t at = rng() % b.size();
    const auto mask = static_cast<unsigned char>(1u + rng() % 255u);
    b[at] = static_cast<char>(static_cast<unsigned char>(b[at]) ^ mask);
    test::write_file(bad, b);
    if (at < header) {
      EXPECT_THROW(LogReader r(bad), LogError) << "flip at " << at;
      ++header_flips;
      continue;
    }
    // the record holding the flipped byte and everything after it are not read
    std::size_t hit = 0;
    while (hit + 1 < recs.size() && recs[hit + 1].offset <= at) ++hit;
    LogStop stop;
    const auto got = read_all(bad, &stop);
    ASSERT_EQ(got.size(), hit) << "flip at " << at;
    EXPECT_FALSE(stop.clean);
    EXPECT_EQ(stop.offset, recs[hit].offset);
    EXPECT_FALSE(stop.why.empty());
    for (std::size_t k = 0; k < got.size(); ++k) ASSERT_EQ(got[k].payload, recs[k].payload);
  }
  EXPECT_GT(header_flips, 0);
}

TEST(SessionLog, NotALogAndMissingFilesAreClearErrors) {
  TempDir d;
  test::write_file(d.file("text.blog"), "hello, I am not a log\n");
  try {
    LogReader r(d.file("text.blog"));
    FAIL();
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("not a BipedLab session log"), std::string::npos);
  }
  try {
    LogReader r(d.file("missing.blog"));
    FAIL();
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LogReader r(d.path), LogError);
  EXPECT_THROW(LogWriter w(d.file("no/such/dir.blog"), {}), LogError);
}

TEST(SessionLog, AFullDiskIsReportedNotSilent) {
  // /dev/full: every write fails with ENOSPC, the header already
  try {
    LogWriter w("/dev/full", {});
    FAIL() << "a log on /dev/full was created";
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos) << e.what();
  }
}

TEST(SessionLog, AWriteFailingMidStreamIsReportedAndTheFileReadsBack) {
  TempDir d;
  const std::string path = d.file("limited.blog");
  // a file size limit (as a full disk, mid-stream): writes beyond it fail with EFBIG
  struct rlimit old {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  auto* old_handler = ::signal(SIGXFSZ, SIG_IGN);
  struct rlimit lim = old;
  lim.rlim_cur = 64 * 1024;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &lim), 0);
  std::string error_seen;
  WriterStats st;
  std::uint64_t accepted = 0;
  bool closed_ok = true;
  {
    SessionRecorder rec(path, test::test_info());
    rec.writer().on_error([&](const std::string& e) { error_seen = e; });
    for (std::uint64_t k = 0; k < 400; ++k) {
      if (rec.state(make_frame(k))) ++accepted;
      if (k % 20 == 0) rec.flush();
    }
    closed_ok = rec.close();
    st = rec.stats();
    EXPECT_FALSE(rec.ok());
    EXPECT_NE(rec.error().find("File too large"), std::string::npos) << rec.error();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  ::signal(SIGXFSZ, old_handler);
  EXPECT_FALSE(closed_ok);
  EXPECT_FALSE(error_seen.empty());
  EXPECT_GT(st.lost, 0u);
  LogStop stop;
  const auto recs = read_all(path, &stop);
  EXPECT_GT(recs.size(), 10u);
  EXPECT_LT(recs.size(), 400u);
  // nothing vanishes silently: every record appended (400 frames, 2 mode changes) is in the
  // file or counted as lost
  EXPECT_LE(recs.size(), st.records);
  EXPECT_GE(recs.size() + st.lost, 402u);
  EXPECT_LT(accepted, 400u);
}

// a child records a 100 Hz stream in real time and is killed with SIGKILL at a seeded random
// moment: the log reads back to within the flush interval (50 ms) + scheduling of the kill
TEST(SessionLog, SigkilledRecorderReadsBackToTheLastFlush) {
  TempDir d;
  const std::string path = d.file("killed.blog");
  std::mt19937 rng(2024);
  const int kill_after_ms = 400 + int(rng() % 400);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    SessionRecorder rec(path, test::test_info());
    const auto start = std::chrono::steady_clock::now();
    for (std::uint64_t k = 0; k < 3000; ++k) {  // 30 s at most
      rec.state(make_frame(k));
      if (k % 10 == 0) rec.note("step " + std::to_string(k));
      std::this_thread::sleep_until(start + std::chrono::milliseconds(10 * (k + 1)));
    }
    ::_exit(3);
  }
  // wait until the child has written its header, then let it run and kill it
  for (int i = 0; i < 500 && test::read_file(path).size() < 64; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(kill_after_ms));
  const std::int64_t kill_us = wall_time_us();
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  LogStop stop;
  const auto recs = read_all(path, &stop);
  ASSERT_FALSE(recs.empty());
  // no gap: the frames read are consecutive from the first
  std::uint64_t frames = 0;
  for (const auto& r : recs) {
    if (r.kind() != RecordType::kState) continue;
    wire::StateFrame f;
    ASSERT_TRUE(f.ParseFromString(r.payload));
    ASSERT_EQ(f.cycle(), frames);
    ++frames;
  }
  const double lost_ms = double(kill_us - recs.back().wall_us) / 1000.0;
  std::cout << "[ killed ] after " << kill_after_ms << " ms: " << frames << " frames read back, "
            << "the last one " << lost_ms
            << " ms before the kill (tail: " << (stop.clean ? "clean" : stop.why) << ")"
            << std::endl;
  EXPECT_GT(frames, 10u);
  // the flush interval is 50 ms; ~100 ms + scheduling on a loaded 2-core machine
  EXPECT_LT(lost_ms, 100.0 + 200.0);
  EXPECT_GE(lost_ms, 0.0);
}

TEST(EpisodeMarker, JsonRoundTrip) {
  EpisodeMarker m;
  m.episode = 7;
  m.reward = -1.5;
  m.steps = 420;
  m.fall = true;
  m.speed_cm_s = 2.25;
  m.extra["seed"] = 3;
  EpisodeMarker back;
  std::string why;
  ASSERT_TRUE(EpisodeMarker::from_json(m.to_json(), back, &why)) << why;
  EXPECT_EQ(back.episode, 7);
  EXPECT_DOUBLE_EQ(back.reward, -1.5);
  EXPECT_EQ(back.steps, 420);
  EXPECT_TRUE(back.fall);
  EXPECT_EQ(back.extra["seed"], 3);
  EXPECT_FALSE(EpisodeMarker::from_json({{"event", "middle"}, {"episode", 1}}, back, &why));
  EXPECT_FALSE(EpisodeMarker::from_json(nlohmann::json::array(), back, &why));
}

TEST(SessionRecorder, WritesModeChangesAndStampsCommandsWithRobotTime) {
  TempDir d;
  const std::string path = d.file("r.blog");
  {
    SessionRecorder rec(path, test::test_info());
    rec.mode_command(wire::MODE_GAIT);  // before any frame: no robot time
    for (std::uint64_t k = 0; k < 100; ++k) rec.state(make_frame(k));
    rec.joint_targets(JointVector::Zero(), 1.1);
    EpisodeMarker m;
    m.event = EpisodeMarker::Event::kStart;
    m.episode = 1;
    rec.episode(m);
    rec.note("bad \xff utf-8 is replaced");
    EXPECT_EQ(rec.frames(), 100u);
    EXPECT_TRUE(rec.close());
  }
  const auto recs = read_all(path);
  std::vector<nlohmann::json> changes;
  int targets = 0;
  for (const auto& r : recs) {
    if (r.kind() == RecordType::kModeChange) changes.push_back(nlohmann::json::parse(r.payload));
    if (r.kind() == RecordType::kJointTargets) {
      ++targets;
      EXPECT_DOUBLE_EQ(r.robot_time, 0.99);
    }
    if (r.kind() == RecordType::kModeCommand) {
      EXPECT_TRUE(std::isnan(r.robot_time));
    }
    if (r.kind() == RecordType::kNote) {
      EXPECT_TRUE(nlohmann::json::accept(r.payload));
    }
  }
  EXPECT_EQ(targets, 1);
  ASSERT_EQ(changes.size(), 2u);  // none → stand, stand → gait
  EXPECT_TRUE(changes[0]["from"].is_null());
  EXPECT_EQ(changes[0]["to"], "stand");
  EXPECT_EQ(changes[1]["from"], "stand");
  EXPECT_EQ(changes[1]["to"], "gait");
  EXPECT_EQ(changes[1]["cycle"], 50);
}

}  // namespace
}  // namespace bipedlab::rec
