#include "rec/session_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>

namespace bipedlab::rec {

namespace {

void put_u16(char* p, std::uint16_t v) {
  p[0] = static_cast<char>(v & 0xff);
  p[1] = static_cast<char>(v >> 8);
}
void put_u32(char* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_u64(char* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
std::uint16_t get_u16(const char* p) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(p[0]) |
                                    (static_cast<unsigned char>(p[1]) << 8));
}
std::uint32_t get_u32(const char* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}
std::uint64_t get_u64(const char* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

std::string errno_text(int e) { return std::strerror(e); }

std::string iso_utc(std::int64_t us) {
  const std::time_t s = static_cast<std::time_t>(us / 1000000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

const char* record_type_name(std::uint8_t type) {
  switch (static_cast<RecordType>(type)) {
    case RecordType::kState:
      return "state";
    case RecordType::kModeCommand:
      return "mode_command";
    case RecordType::kJointTargets:
      return "joint_targets";
    case RecordType::kPostureUpload:
      return "posture_upload";
    case RecordType::kGaitUpload:
      return "gait_upload";
    case RecordType::kServoWrite:
      return "servo_write";
    case RecordType::kSimControl:
      return "sim_control";
    case RecordType::kModeChange:
      return "mode_change";
    case RecordType::kEpisode:
      return "episode";
    case RecordType::kNote:
      return "note";
    case RecordType::kServerInfo:
      return "server_info";
  }
  return "unknown";
}

std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc) {
  const auto* p = static_cast<const Bytef*>(data);
  while (n > 0) {
    const uInt chunk = n > (1u << 30) ? (1u << 30) : static_cast<uInt>(n);
    crc = static_cast<std::uint32_t>(::crc32(crc, p, chunk));
    p += chunk;
    n -= chunk;
  }
  return crc;
}

std::int64_t wall_time_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// --- writer ---

LogWriter::LogWriter(const std::string& path, nlohmann::json info, WriterOptions options)
    : path_(path), header_(std::move(info)), opt_(options) {
  if (!header_.is_object()) header_ = nlohmann::json::object();
  const std::int64_t now = wall_time_us();
  header_["format"] = kLogFormat;
  header_["version"] = kLogVersion;
  header_["start_unix_us"] = now;
  header_["start_time"] = iso_utc(now);
  const std::string json = header_.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (json.size() > kMaxHeaderJson)
    throw LogError(path + ": the session log header is too large (" + std::to_string(json.size()) +
                   " bytes)");
  std::string head(kLogHeaderFixed, '\0');
  std::memcpy(&head[0], kLogMagic, 8);
  put_u16(&head[8], kLogVersion);
  put_u32(&head[12], static_cast<std::uint32_t>(json.size()));
  head += json;
  char crc[4];
  put_u32(crc, crc32(head.data(), head.size()));
  head.append(crc, 4);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw LogError("cannot create " + path + ": " + errno_text(errno));
  if (!write_out(head, 0)) {
    const std::string why = error_;
    ::close(fd_);
    fd_ = -1;
    throw LogError(why);
  }
  thread_ = std::thread([this] { run(); });
}

LogWriter::~LogWriter() { close(); }

void LogWriter::on_error(std::function<void(const std::string&)> handler) {
  std::lock_guard<std::mutex> lk(mu_);
  handler_ = std::move(handler);
}

void LogWriter::fail(const std::string& why) {
  std::function<void(const std::string&)> h;
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (!error_.empty()) return;
    error_ = why;
    h = handler_;
  }
  if (h) h(why);
}

bool LogWriter::append(RecordType type, double robot_time, const std::string& payload) {
  char head[kRecordHeaderSize];
  std::memcpy(head, kRecordSync, 4);
  head[4] = static_cast<char>(type);
  head[5] = 0;
  put_u16(head + 6, 0);
  std::uint64_t tbits = 0;
  static_assert(sizeof(double) == 8, "IEEE double");
  std::memcpy(&tbits, &robot_time, 8);
  put_u64(head + 12, tbits);
  put_u64(head + 20, static_cast<std::uint64_t>(wall_time_us()));
  enum { kNone, kTooBig, kBehind } problem = kNone;
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (closed_ || !error_.empty()) {
      ++stats_.lost;
      return false;
    }
    if (payload.size() > kMaxRecordPayload) {
      problem = kTooBig;
    } else if (buf_.size() + kRecordHeaderSize + payload.size() > opt_.max_buffer_bytes) {
      problem = kBehind;
    } else {
      put_u32(head + 8, static_cast<std::uint32_t>(payload.size()));
      std::uint32_t crc = crc32(head, 28);
      crc = crc32(payload.data(), payload.size(), crc);
      put_u32(head + 28, crc);
      buf_.append(head, kRecordHeaderSize);
      buf_.append(payload);
      ++buf_records_;
      ++stats_.records;
      return true;
    }
    ++stats_.lost;
  }
  if (problem == kTooBig)
    fail(path_ + ": a " + std::string(record_type_name(static_cast<std::uint8_t>(type))) +
         " record of " + std::to_string(payload.size()) + " bytes exceeds the 16 MiB limit");
  else
    fail(path_ + ": the disk does not keep up: more than " +
         std::to_string(opt_.max_buffer_bytes >> 20) + " MiB waiting to be written");
  return false;
}

bool LogWriter::write_out(const std::string& bytes, std::uint64_t records) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      {
        std::lock_guard<std::mutex> lk(mu_);
        stats_.lost += records;
        stats_.bytes_written += done;
      }
      fail("cannot write " + path_ + ": " + errno_text(e) + " (" + std::to_string(records) +
           " records lost)");
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  std::lock_guard<std::mutex> lk(mu_);
  stats_.bytes_written += done;
  ++stats_.flushes;
  return true;
}

bool LogWriter::flush() {
  std::lock_guard<std::mutex> io(io_mu_);
  std::string out;
  std::uint64_t records = 0;
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (fd_ < 0) return error_.empty();
    out.swap(buf_);
    records = buf_records_;
    buf_records_ = 0;
    if (!error_.empty()) {
      stats_.lost += records;
      return false;
    }
  }
  if (out.empty()) return true;
  return write_out(out, records);
}

void LogWriter::run() {
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(
      std::chrono::duration<double>(opt_.flush_interval_s > 0 ? opt_.flush_interval_s : 0.05));
  auto next_sync = clock::now() + std::chrono::duration_cast<clock::duration>(
                                      std::chrono::duration<double>(opt_.sync_interval_s));
  auto next = clock::now() + period;
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(mu_);
      cv_.wait_until(lk, next, [&] { return stop_; });
      if (stop_) return;
    }
    next += period;
    const auto now = clock::now();
    if (next < now) next = now + period;  // fell behind (a slow disk): no burst of flushes
    flush();
    if (opt_.sync_interval_s > 0 && now >= next_sync) {
      std::lock_guard<std::mutex> io(io_mu_);
      if (fd_ >= 0 && ::fdatasync(fd_) != 0 && errno != EINVAL && errno != EROFS)
        fail("cannot sync " + path_ + ": " + errno_text(errno));
      next_sync = now + std::chrono::duration_cast<clock::duration>(
                            std::chrono::duration<double>(opt_.sync_interval_s));
    }
  }
}

bool LogWriter::close() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (closed_) return error_.empty();
    closed_ = true;
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  flush();
  {
    std::lock_guard<std::mutex> io(io_mu_);
    if (fd_ >= 0) {
      // a character device (/dev/full, a pipe) cannot be synced: not an error of the log
      if (::fdatasync(fd_) != 0 && errno != EINVAL && errno != EROFS)
        fail("cannot sync " + path_ + ": " + errno_text(errno));
      if (::close(fd_) != 0) fail("cannot close " + path_ + ": " + errno_text(errno));
      fd_ = -1;
    }
  }
  std::lock_guard<std::mutex> lk(mu_);
  return error_.empty();
}

bool LogWriter::ok() const {
  std::lock_guard<std::mutex> lk(mu_);
  return error_.empty();
}

std::string LogWriter::error() const {
  std::lock_guard<std::mutex> lk(mu_);
  return error_;
}

WriterStats LogWriter::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

// --- header ---

std::string LogHeader::robot_name() const { return info.value("robot_name", std::string()); }
std::string LogHeader::robot_hash() const { return info.value("robot_hash", std::string()); }
std::int64_t LogHeader::start_unix_us() const {
  const auto it = info.find("start_unix_us");
  return it != info.end() && it->is_number_integer() ? it->get<std::int64_t>() : 0;
}

std::string LogStop::text(std::uint64_t file_size) const {
  if (clean) return "ends cleanly after " + std::to_string(index) + " records";
  std::string s =
      "stops at byte " + std::to_string(offset) + " (record " + std::to_string(index) + "): " + why;
  if (file_size > offset)
    s += " (" + std::to_string(file_size - offset) + " bytes from there not read)";
  return s;
}

// --- reader ---

LogReader::LogReader(const std::string& path) : path_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw LogError("cannot open " + path + ": " + errno_text(errno));
  if (S_ISDIR(st.st_mode)) throw LogError(path + ": is a directory, not a session log");
  in_.open(path, std::ios::binary);
  if (!in_) throw LogError("cannot open " + path + ": " + errno_text(errno));
  size_ = static_cast<std::uint64_t>(st.st_size);
  char fixed[kLogHeaderFixed];
  in_.read(fixed, kLogHeaderFixed);
  const auto got = static_cast<std::size_t>(in_.gcount());
  if (got < 8 || std::memcmp(fixed, kLogMagic, 8) != 0)
    throw LogError(path + ": not a BipedLab session log (no BLOG magic at its start)");
  if (got < kLogHeaderFixed)
    throw LogError(path + ": the session log header is truncated (" + std::to_string(got) +
                   " bytes)");
  header_.version = get_u16(fixed + 8);
  if (header_.version != kLogVersion)
    throw LogError(path + ": session log version " + std::to_string(header_.version) +
                   " is not supported (this program reads version " + std::to_string(kLogVersion) +
                   ")");
  const std::uint32_t n = get_u32(fixed + 12);
  if (n > kMaxHeaderJson)
    throw LogError(path + ": the session log header is corrupt (JSON length " + std::to_string(n) +
                   ")");
  std::string json(n, '\0');
  in_.read(&json[0], n);
  char crcb[4];
  if (static_cast<std::uint32_t>(in_.gcount()) != n || !in_.read(crcb, 4))
    throw LogError(path + ": the session log header is truncated");
  std::uint32_t crc = crc32(fixed, kLogHeaderFixed);
  crc = crc32(json.data(), json.size(), crc);
  if (crc != get_u32(crcb)) throw LogError(path + ": the session log header is corrupt (CRC)");
  header_.info = nlohmann::json::parse(json, nullptr, false);
  if (!header_.info.is_object() || header_.info.value("format", std::string()) != kLogFormat)
    throw LogError(path + ": the session log header is not a " + std::string(kLogFormat) +
                   " object");
  header_.size = kLogHeaderFixed + n + 4;
  pos_ = header_.size;
}

bool LogReader::next(LogRecord& out) {
  if (done_) return false;
  auto stop_at = [&](const std::string& why) {
    done_ = true;
    stop_.clean = why.empty();
    stop_.offset = pos_;
    stop_.index = index_;
    stop_.why = why;
    return false;
  };
  if (pos_ == size_) return stop_at("");
  char head[kRecordHeaderSize];
  in_.read(head, kRecordHeaderSize);
  const auto got = static_cast<std::size_t>(in_.gcount());
  if (got < kRecordHeaderSize) {
    in_.clear();
    if (got == 0 && pos_ >= size_) return stop_at("");
    return stop_at("truncated record (" + std::to_string(got) + " of its " +
                   std::to_string(kRecordHeaderSize) + " header bytes)");
  }
  if (std::memcmp(head, kRecordSync, 4) != 0) return stop_at("no record marker (corrupt data)");
  const std::uint32_t n = get_u32(head + 8);
  if (n > kMaxRecordPayload)
    return stop_at("implausible payload length " + std::to_string(n) + " (corrupt header)");
  if (pos_ + kRecordHeaderSize + n > size_)
    return stop_at("truncated record (payload " + std::to_string(size_ - pos_ - kRecordHeaderSize) +
                   " of " + std::to_string(n) + " bytes)");
  std::string payload(n, '\0');
  if (n > 0) in_.read(&payload[0], n);
  if (static_cast<std::uint32_t>(in_.gcount()) != n && n > 0) {
    in_.clear();
    return stop_at("truncated record (the file shrank while reading)");
  }
  std::uint32_t crc = crc32(head, 28);
  crc = crc32(payload.data(), payload.size(), crc);
  if (crc != get_u32(head + 28)) return stop_at("CRC mismatch (corrupt record)");
  out.type = static_cast<std::uint8_t>(head[4]);
  const std::uint64_t tbits = get_u64(head + 12);
  std::memcpy(&out.robot_time, &tbits, 8);
  out.wall_us = static_cast<std::int64_t>(get_u64(head + 20));
  out.payload = std::move(payload);
  out.offset = pos_;
  out.index = index_++;
  pos_ += kRecordHeaderSize + n;
  return true;
}

}  // namespace bipedlab::rec
