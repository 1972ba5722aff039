#include "hw/emulator/bus_emulator.h"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "core/ax12.h"

namespace bipedlab::hw {

using Clock = std::chrono::steady_clock;
namespace {
constexpr double kPi = 3.14159265358979323846;
// AX-12+ factory defaults of the control table (docs/hardware.md, "AX-12+ control table")
std::array<std::uint8_t, 50> default_table(int id, int position) {
  std::array<std::uint8_t, 50> t{};
  t[ax12::kModelNumber] = 12;  // AX-12: model number 12 (0x000C)
  t[ax12::kModelNumber + 1] = 0;
  t[ax12::kFirmwareVersion] = 24;
  t[ax12::kId] = static_cast<std::uint8_t>(id);
  t[ax12::kBaudRate] = 1;       // 1 Mbps
  t[ax12::kReturnDelay] = 250;  // 500 µs
  t[ax12::kCwAngleLimit] = 0;
  t[ax12::kCcwAngleLimit] = lo(1023);
  t[ax12::kCcwAngleLimit + 1] = hi(1023);
  t[ax12::kTemperatureLimit] = 70;
  t[ax12::kMinVoltage] = 60;
  t[ax12::kMaxVoltage] = 140;
  t[ax12::kMaxTorque] = lo(1023);
  t[ax12::kMaxTorque + 1] = hi(1023);
  t[ax12::kStatusReturnLevel] = 2;
  t[ax12::kAlarmLed] = 36;
  t[ax12::kShutdown] = 36;  // overheating + overload
  t[ax12::kCwComplianceMargin] = 1;
  t[ax12::kCcwComplianceMargin] = 1;
  t[ax12::kCwComplianceSlope] = 32;
  t[ax12::kCcwComplianceSlope] = 32;
  const auto pos = static_cast<std::uint16_t>(std::clamp(position, 0, 1023));
  t[ax12::kGoalPosition] = lo(pos);
  t[ax12::kGoalPosition + 1] = hi(pos);
  t[ax12::kTorqueLimit] = lo(1023);
  t[ax12::kTorqueLimit + 1] = hi(1023);
  t[ax12::kPresentPosition] = lo(pos);
  t[ax12::kPresentPosition + 1] = hi(pos);
  t[ax12::kPresentVoltage] = 120;
  t[ax12::kPresentTemperature] = 32;
  t[ax12::kPunch] = 32;
  return t;
}
std::uint16_t get16(const std::array<std::uint8_t, 50>& t, int a) {
  return word(t[static_cast<std::size_t>(a)], t[static_cast<std::size_t>(a + 1)]);
}
void put16(std::array<std::uint8_t, 50>& t, int a, std::uint16_t v) {
  t[static_cast<std::size_t>(a)] = lo(v);
  t[static_cast<std::size_t>(a + 1)] = hi(v);
}
}  // namespace

BusEmulator::BusEmulator(EmulatorOptions opt) : opt_(std::move(opt)) {
  for (int id : opt_.ids) {
    Servo s;
    auto it = opt_.positions.find(id);
    const int pos = it != opt_.positions.end() ? it->second : opt_.initial_position;
    s.table = default_table(id, pos);
    s.position = pos;
    servos_[id] = s;
  }
}

BusEmulator::~BusEmulator() { stop(); }

bool BusEmulator::start(std::string* error) {
  auto fail = [&](const std::string& what) {
    if (error) *error = "bus emulator: " + what + ": " + std::strerror(errno);
    if (master_ >= 0) ::close(master_);
    master_ = -1;
    return false;
  };
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0) return fail("posix_openpt");
  if (::grantpt(master_) != 0 || ::unlockpt(master_) != 0) return fail("grantpt/unlockpt");
  const char* name = ::ptsname(master_);
  if (!name) return fail("ptsname");
  path_ = name;
  // hold the slave open: without it the master reads EIO whenever the client closes its end
  // (a scan followed by the resident), and set raw mode so nothing is echoed or translated
  slave_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY);
  if (slave_ < 0) return fail("open " + path_);
  termios tio{};
  ::tcgetattr(slave_, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave_, TCSANOW, &tio);
  if (!opt_.symlink.empty()) {
    ::unlink(opt_.symlink.c_str());
    if (::symlink(path_.c_str(), opt_.symlink.c_str()) != 0) return fail("symlink " + opt_.symlink);
  }
  last_advance_ = wire_free_ = Clock::now();
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void BusEmulator::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
  if (!opt_.symlink.empty()) ::unlink(opt_.symlink.c_str());
}

void BusEmulator::close_pty() { stop(); }

BusEmulator::Servo* BusEmulator::find(int id) {
  auto it = servos_.find(id);
  return it == servos_.end() ? nullptr : &it->second;
}
const BusEmulator::Servo* BusEmulator::find(int id) const {
  auto it = servos_.find(id);
  return it == servos_.end() ? nullptr : &it->second;
}

void BusEmulator::set_silent(int id, bool silent) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id)) s->silent = silent;
}
void BusEmulator::set_bad_checksum(int id, int count) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id)) s->bad_checksum = count;
}
void BusEmulator::set_error_bits(int id, std::uint8_t bits) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id)) s->forced_error = bits;
}
void BusEmulator::set_temperature(int id, int celsius) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id))
    s->table[ax12::kPresentTemperature] = static_cast<std::uint8_t>(std::clamp(celsius, 0, 255));
}
void BusEmulator::set_voltage(int id, int raw) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id))
    s->table[ax12::kPresentVoltage] = static_cast<std::uint8_t>(std::clamp(raw, 0, 255));
}
void BusEmulator::set_truncate(int id, int bytes) {
  std::lock_guard<std::mutex> lk(mu_);
  if (Servo* s = find(id)) s->truncate = bytes;
}
int BusEmulator::reg8(int id, int address) const {
  std::lock_guard<std::mutex> lk(mu_);
  const Servo* s = find(id);
  return s ? s->table[static_cast<std::size_t>(address)] : -1;
}
int BusEmulator::reg16(int id, int address) const {
  std::lock_guard<std::mutex> lk(mu_);
  const Servo* s = find(id);
  return s ? get16(s->table, address) : -1;
}
bool BusEmulator::has(int id) const {
  std::lock_guard<std::mutex> lk(mu_);
  return find(id) != nullptr;
}
EmulatorStats BusEmulator::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

// the error byte of a status: conditions of the servo now, plus the injected bits; a
// condition named in the shutdown register (18) turns the torque off and the torque limit to 0
std::uint8_t BusEmulator::error_byte(Servo& s) {
  std::uint8_t e = s.forced_error;
  auto& t = s.table;
  if (t[ax12::kPresentTemperature] > t[ax12::kTemperatureLimit]) e |= ax12::kErrOverheating;
  if (t[ax12::kPresentVoltage] < t[ax12::kMinVoltage] ||
      t[ax12::kPresentVoltage] > t[ax12::kMaxVoltage])
    e |= ax12::kErrInputVoltage;
  if (e & t[ax12::kShutdown]) {
    t[ax12::kTorqueEnable] = 0;
    put16(t, ax12::kTorqueLimit, 0);
    s.shutdown = true;
  }
  return e;
}

// first-order response toward the goal, capped by the moving speed (0: the no-load speed)
void BusEmulator::advance(Servo& s, double dt) {
  auto& t = s.table;
  error_byte(s);  // a shutdown condition acts even while nobody asks
  const bool driving = t[ax12::kTorqueEnable] != 0 && get16(t, ax12::kTorqueLimit) > 0;
  const double before = s.position;
  if (driving && dt > 0) {
    const double goal = get16(t, ax12::kGoalPosition);
    double step = (goal - s.position) * (1.0 - std::exp(-dt / opt_.motion_tau_s));
    const std::uint16_t ms = get16(t, ax12::kMovingSpeed);
    double rpm = ms == 0 ? ax12::kNoLoadSpeedRpm
                         : std::min(ms * ax12::kRpmPerSpeedUnit, ax12::kNoLoadSpeedRpm);
    // rpm → position units per second: rpm · 360°/60 s ÷ (300°/1023 units)
    const double cap = rpm * 6.0 / ax12::kDegPerPositionUnit * dt;
    step = std::clamp(step, -cap, cap);
    s.position += step;
  }
  s.speed = dt > 0 ? (s.position - before) / dt : 0.0;
  const auto pos = static_cast<std::uint16_t>(std::clamp(std::lround(s.position), 0L, 1023L));
  put16(t, ax12::kPresentPosition, pos);
  const double rad_s = s.speed * ax12::kDegPerPositionUnit * kPi / 180.0;
  put16(t, ax12::kPresentSpeed, ax12::raw_from_speed_rad_s(rad_s));
  // load: a rough proportional estimate of the position error (the servo's is estimated too)
  const double err = driving ? get16(t, ax12::kGoalPosition) - s.position : 0.0;
  put16(t, ax12::kPresentLoad, ax12::raw_from_load_fraction(std::clamp(err / 64.0, -1.0, 1.0)));
  t[ax12::kMoving] = std::abs(s.position - before) > 0.01 ? 1 : 0;
}

void BusEmulator::apply_write(Servo& s, std::uint8_t address, const std::uint8_t* data,
                              std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = address + i;
    if (a >= s.table.size()) break;
    // read-only: model, firmware, the present values, registered/moving
    if (a <= 2 || (a >= ax12::kPresentPosition && a <= ax12::kMoving)) continue;
    if (a == ax12::kId) continue;  // the emulator keeps its IDs
    if (a < ax12::kTorqueEnable) ++stats_.eeprom_writes;
    s.table[a] = data[i];
  }
  // a nonzero torque limit after a shutdown re-arms the servo (docs/hardware.md,
  // "AX-12+ control table")
  if (address <= ax12::kTorqueLimit + 1 && address + n > ax12::kTorqueLimit &&
      get16(s.table, ax12::kTorqueLimit) > 0)
    s.shutdown = false;
  // a goal outside the angle limits is clamped (the angle limit bit is reported by reply())
  const std::uint16_t cw = get16(s.table, ax12::kCwAngleLimit);
  const std::uint16_t ccw = get16(s.table, ax12::kCcwAngleLimit);
  const std::uint16_t goal = get16(s.table, ax12::kGoalPosition);
  if (goal < cw) put16(s.table, ax12::kGoalPosition, cw);
  if (goal > ccw) put16(s.table, ax12::kGoalPosition, ccw);
}

void BusEmulator::reply(Servo& s, const Bytes& params, std::uint8_t extra_error,
                        Clock::time_point rx_done) {
  if (s.silent) return;
  Bytes out = make_status(s.table[ax12::kId],
                          static_cast<std::uint8_t>(error_byte(s) | extra_error), params);
  if (s.bad_checksum != 0) {
    out.back() = static_cast<std::uint8_t>(out.back() ^ 0x5A);
    if (s.bad_checksum > 0) --s.bad_checksum;
  }
  if (s.truncate > 0)
    out.resize(out.size() -
               std::min<std::size_t>(out.size(), static_cast<std::size_t>(s.truncate)));
  const double bt_us = opt_.wire_time ? 10.0e6 / opt_.baud : 0.0;
  // the servo waits its return delay (2 µs units) before it answers, then the bytes take
  // their time on the wire
  const auto delay = std::chrono::microseconds(
      static_cast<long long>(2.0 * s.table[ax12::kReturnDelay] + opt_.turnaround_us +
                             bt_us * static_cast<double>(out.size())));
  const auto when = rx_done + delay;
  wire_free_ = when;
  ++stats_.replies;
  mu_.unlock();
  std::this_thread::sleep_until(when);
  std::size_t off = 0;
  while (off < out.size() && master_ >= 0) {
    const ssize_t n = ::write(master_, out.data() + off, out.size() - off);
    if (n <= 0) break;
    off += static_cast<std::size_t>(n);
  }
  mu_.lock();
}

void BusEmulator::handle(const Packet& p, std::size_t wire_bytes) {
  std::unique_lock<std::mutex> lk(mu_);
  const auto now = Clock::now();
  const double dt = std::chrono::duration<double>(now - last_advance_).count();
  last_advance_ = now;
  for (auto& [id, s] : servos_) advance(s, dt);
  ++stats_.packets;
  // the instruction's own bytes on the wire end after the previous traffic
  const double bt_us = opt_.wire_time ? 10.0e6 / opt_.baud : 0.0;
  const auto rx_done =
      std::max(now, wire_free_) +
      std::chrono::microseconds(static_cast<long long>(bt_us * static_cast<double>(wire_bytes)));
  wire_free_ = rx_done;
  const bool broadcast = p.id == kBroadcastId;
  Servo* s = broadcast ? nullptr : find(p.id);
  if (!broadcast && !s) return;  // not ours: nobody answers
  const auto& q = p.params;
  switch (p.code) {
    case kPing:
      if (s) reply(*s, {}, 0, rx_done);
      break;
    case kRead: {
      if (!s) break;
      if (q.size() != 2) {
        reply(*s, {}, ax12::kErrInstruction, rx_done);
        break;
      }
      ++stats_.reads;
      if (q[1] == 0 || q[0] + q[1] > 50) {
        reply(*s, {}, ax12::kErrRange, rx_done);
        break;
      }
      if (s->table[ax12::kStatusReturnLevel] < 1) break;
      Bytes data(s->table.begin() + q[0], s->table.begin() + q[0] + q[1]);
      reply(*s, data, 0, rx_done);
      break;
    }
    case kWrite:
    case kRegWrite: {
      if (q.empty()) {
        if (s) reply(*s, {}, ax12::kErrInstruction, rx_done);
        break;
      }
      std::uint8_t extra = 0;
      auto apply = [&](Servo& t) {
        apply_write(t, q[0], q.data() + 1, q.size() - 1);
        if (q[0] + q.size() - 1 > 50) extra |= ax12::kErrRange;
      };
      if (s)
        apply(*s);
      else
        for (auto& [id, t] : servos_) apply(t);
      if (s && s->table[ax12::kStatusReturnLevel] >= 2) reply(*s, {}, extra, rx_done);
      break;
    }
    case kAction:
      if (s && s->table[ax12::kStatusReturnLevel] >= 2) reply(*s, {}, 0, rx_done);
      break;
    case kSyncWrite: {
      // P1 address, P2 L, then N × [ID, L bytes]; only to the broadcast ID, never answered
      if (!broadcast || q.size() < 2) break;
      const std::size_t len = q[1];
      if (len == 0 || (q.size() - 2) % (len + 1) != 0) break;
      ++stats_.sync_writes;
      for (std::size_t i = 2; i + len < q.size() + 1; i += len + 1)
        if (Servo* t = find(q[i])) apply_write(*t, q[0], q.data() + i + 1, len);
      break;
    }
    default:
      if (s) reply(*s, {}, ax12::kErrInstruction, rx_done);
      break;
  }
}

void BusEmulator::run() {
  // a servo answers in microseconds whatever the host is doing: real-time priority where
  // allowed (it only waits on the pty), so a loaded machine does not look like a slow bus
  sched_param sp{};
  sp.sched_priority = 20;
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  PacketParser parser;
  std::size_t wire_bytes = 0;
  std::uint8_t buf[512];
  while (!stop_) {
    pollfd pfd{master_, POLLIN, 0};
    const int r = ::poll(&pfd, 1, 5);
    if (r < 0 && errno != EINTR) break;
    if (r <= 0) continue;
    const ssize_t n = ::read(master_, buf, sizeof buf);
    if (n <= 0) {
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    for (ssize_t i = 0; i < n; ++i) {
      ++wire_bytes;
      Packet p;
      switch (parser.feed(buf[i], p)) {
        case PacketParser::Status::kNeedMore:
          if (parser.pending() == 0) wire_bytes = 0;
          break;
        case PacketParser::Status::kPacket:
          handle(p, wire_bytes);
          wire_bytes = 0;
          break;
        case PacketParser::Status::kBadChecksum:
        case PacketParser::Status::kBadLength: {
          std::lock_guard<std::mutex> lk(mu_);
          ++stats_.bad_packets;
          wire_bytes = 0;
          break;
        }
      }
    }
  }
}

}  // namespace bipedlab::hw
