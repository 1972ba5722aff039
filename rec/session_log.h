// session_log: BipedLab's crash-safe session log (docs/session-log.md). A file header, then
// records appended as events happen — state frames, commands sent, mode changes, episode
// markers, notes — each with its robot time, wall time, length and a CRC-32, so that a reader
// takes every whole, valid record and stops, saying where and why, at a torn or corrupted tail.
//
//   header: 0 magic "BLOG\r\n\x1a\n" | 8 version u16 | 10 reserved u16 | 12 JSON length u32 |
//           16 JSON (UTF-8 object) | CRC-32 u32 of all the header bytes before it
//   record: 0 sync "REC\xa5" | 4 type u8 | 5 flags u8 | 6 reserved u16 | 8 payload length u32 |
//           12 robot time f64 | 20 wall time i64 (µs since the Unix epoch) |
//           28 CRC-32 u32 of bytes 0..27 and the payload | 32 payload
// All integers little-endian; the CRC-32 is zlib's (IEEE 802.3).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <fstream>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>

namespace bipedlab::rec {

// a log that cannot be created, opened or is not a session log; what() is one line naming the
// file and the problem
class LogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr char kLogMagic[8] = {'B', 'L', 'O', 'G', '\r', '\n', '\x1a', '\n'};
constexpr std::uint16_t kLogVersion = 1;
constexpr std::size_t kLogHeaderFixed = 16;  // magic, version, reserved, JSON length
constexpr std::size_t kRecordHeaderSize = 32;
constexpr std::uint32_t kMaxHeaderJson = 1u << 20;      // 1 MiB
constexpr std::uint32_t kMaxRecordPayload = 16u << 20;  // 16 MiB
constexpr char kRecordSync[4] = {'R', 'E', 'C', '\xa5'};
constexpr const char* kLogFormat = "bipedlab-session-log";

// what a record holds; its payload is the named protobuf message (net/proto/bipedlab.proto)
// serialized, or a JSON object
enum class RecordType : std::uint8_t {
  kState = 1,          // wire::StateFrame, as received from the robot
  kModeCommand = 2,    // wire::ModeCommand sent
  kJointTargets = 3,   // wire::JointTargets sent (external mode)
  kPostureUpload = 4,  // wire::PostureUpload sent
  kGaitUpload = 5,     // wire::GaitUpload sent
  kServoWrite = 6,     // wire::ServoWrite sent
  kSimControl = 7,     // wire::SimControl sent
  kModeChange = 8,   // JSON {"from", "to", "status"}: the robot's mode changed (seen in the stream)
  kEpisode = 9,      // JSON episode marker {"event", "episode", "reward", "steps", "fall", ...}
  kNote = 10,        // JSON {"text"}: a free-text note
  kServerInfo = 11,  // wire::ServerInfo of the robot the session connected to
};
// "state", "mode_command", ... ("unknown" for a type this version does not know)
const char* record_type_name(std::uint8_t type);

// the zlib CRC-32 of `n` bytes, continued from `crc`
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);

// system clock, µs since the Unix epoch
std::int64_t wall_time_us();

struct WriterOptions {
  double flush_interval_s = 0.05;  // the writer thread write(2)s what is buffered this often
  double sync_interval_s = 1.0;    // and fdatasync()s the file this often (0: only at close)
  std::size_t max_buffer_bytes = 64u << 20;  // beyond this, records are dropped (an error)
};

struct WriterStats {
  std::uint64_t records = 0;        // appended (buffered or written)
  std::uint64_t bytes_written = 0;  // handed to the kernel, header included
  std::uint64_t flushes = 0;        // write(2) batches
  std::uint64_t lost = 0;           // records not in the file: a failed write or dropped after it
};

// appends records to a new log from any thread; a writer thread hands the buffer to the kernel
// every flush_interval_s, so a killed process loses at most that much. The first error (full
// disk, file too large, I/O error) is kept, reported by ok()/error() and the error handler, and
// every later record counts as lost: data is never dropped silently.
class LogWriter {
 public:
  // creates (or truncates) `path` and writes the header at once; `info` is the header's JSON
  // object (the format name, version and start time are added). Throws LogError.
  LogWriter(const std::string& path, nlohmann::json info, WriterOptions options = {});
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  // thread-safe; stamps the wall time; false once the writer has failed or is closed
  bool append(RecordType type, double robot_time, const std::string& payload);
  // hand what is buffered to the kernel now; false on an error
  bool flush();
  // flush, fdatasync and close (idempotent); false if any error happened since the start
  bool close();

  bool ok() const;
  std::string error() const;  // "" while ok
  WriterStats stats() const;
  const std::string& path() const { return path_; }
  const nlohmann::json& header() const { return header_; }
  // called once, on the failing thread, with error() when the first error happens
  void on_error(std::function<void(const std::string&)> handler);

 private:
  void run();
  bool write_out(const std::string& bytes, std::uint64_t records);
  void fail(const std::string& why);

  std::string path_;
  nlohmann::json header_;
  WriterOptions opt_;
  int fd_ = -1;
  mutable std::mutex mu_;  // buffer, stats, error, state
  std::mutex io_mu_;       // the file descriptor (taken before mu_)
  std::condition_variable cv_;
  std::string buf_;
  std::uint64_t buf_records_ = 0;
  WriterStats stats_;
  std::string error_;
  std::function<void(const std::string&)> handler_;
  bool closed_ = false, stop_ = false;
  std::thread thread_;
};

struct LogHeader {
  std::uint16_t version = 0;
  nlohmann::json info;     // the header object: format, robot_name, robot_hash, start_unix_us, ...
  std::uint64_t size = 0;  // bytes of the header on disk
  std::string robot_name() const;
  std::string robot_hash() const;
  std::int64_t start_unix_us() const;
};

struct LogRecord {
  std::uint8_t type = 0;  // a RecordType (unknown types are passed through)
  double robot_time = 0.0;
  std::int64_t wall_us = 0;
  std::string payload;
  std::uint64_t offset = 0;  // of the record's first byte in the file
  std::uint64_t index = 0;   // 0-based among the records
  RecordType kind() const { return static_cast<RecordType>(type); }
};

// where and why reading stopped
struct LogStop {
  bool clean = true;         // the file ended exactly after a whole record
  std::uint64_t offset = 0;  // byte offset of the first byte not read as a valid record
  std::uint64_t index = 0;   // index of the record that could not be read (= records read)
  std::string why;           // "" when clean, else e.g. "CRC mismatch", "truncated record ..."
  // "stops at byte 1234 (record 56): CRC mismatch (1180 bytes after it not read)"
  std::string text(std::uint64_t file_size) const;
};

// reads a log record by record; never throws on the records' contents
class LogReader {
 public:
  // opens and checks the header; throws LogError: cannot open, not a session log (magic), an
  // unsupported version, a truncated or corrupt header
  explicit LogReader(const std::string& path);
  const LogHeader& header() const { return header_; }
  // the next whole, CRC-valid record; false at the end of the file or at the first torn or
  // corrupted record (then stop() says where and why)
  bool next(LogRecord& out);
  const LogStop& stop() const { return stop_; }
  std::uint64_t file_size() const { return size_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0, pos_ = 0, index_ = 0;
  LogHeader header_;
  LogStop stop_;
  bool done_ = false;
};

}  // namespace bipedlab::rec
