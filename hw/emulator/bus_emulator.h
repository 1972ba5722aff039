// bus_emulator: AX-12+ servos on a pseudo-terminal, for tests and benchmarks without hardware.
// Each emulated servo has the control table of docs/hardware.md, "AX-12+ control table"
// (EEPROM 0-23, RAM 24-49), answers Protocol 1.0 instructions after its return delay (+ a
// configurable turnaround), follows the broadcast rules (no status to 0xFE; SYNC_WRITE), moves
// first-order toward its goal, and can be given faults: silence, bad checksums, error bits,
// overheating (→ shutdown), a closed pty.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hw/protocol.h"

namespace bipedlab::hw {

struct EmulatorOptions {
  std::vector<int> ids;          // servo IDs on this bus
  double turnaround_us = 0.0;    // extra delay before every reply (adapter turnaround)
  bool wire_time = true;         // hold replies for the bytes' time on a 1 Mbps wire
  unsigned baud = 1000000;       // wire speed emulated with wire_time
  double motion_tau_s = 0.03;    // first-order time constant of the position response
  int initial_position = 512;    // present position at start (all servos)
  std::map<int, int> positions;  // per-ID initial positions (override initial_position)
  std::string symlink;           // if set: a symlink to the pty's slave path
};

struct EmulatorStats {
  std::uint64_t packets = 0;        // well-formed instruction packets received
  std::uint64_t bad_packets = 0;    // checksum / length errors received
  std::uint64_t replies = 0;        // status packets sent
  std::uint64_t sync_writes = 0;    // SYNC_WRITE packets applied
  std::uint64_t reads = 0;          // READ instructions answered
  std::uint64_t eeprom_writes = 0;  // writes touching addresses < 24
};

class BusEmulator {
 public:
  explicit BusEmulator(EmulatorOptions opt);
  ~BusEmulator();
  BusEmulator(const BusEmulator&) = delete;
  BusEmulator& operator=(const BusEmulator&) = delete;

  // open the pty (posix_openpt) and start serving; false with the reason in *error
  bool start(std::string* error);
  // stop serving and close the pty
  void stop();
  // close the pty mid-run: the other end sees a hang-up (the USB adapter unplugged)
  void close_pty();
  // the slave side's path (/dev/pts/N), what the backend opens
  const std::string& path() const { return path_; }

  // --- injected faults (thread-safe) ---
  // the servo answers nothing
  void set_silent(int id, bool silent);
  // the next `count` replies of the servo carry a bad checksum (-1: all of them)
  void set_bad_checksum(int id, int count);
  // error bits ORed into every status of the servo (0 clears)
  void set_error_bits(int id, std::uint8_t bits);
  // present temperature (°C); above the temperature limit (11): the overheating bit, and with
  // the shutdown register's overheating bit the servo turns its torque off and its torque
  // limit to 0 until a nonzero torque limit is written
  void set_temperature(int id, int celsius);
  // present voltage (10 × V); outside min/max voltage (12/13): the input voltage bit
  void set_voltage(int id, int raw);
  // a reply cut short: the status packet with its last `bytes` bytes missing
  void set_truncate(int id, int bytes);

  // --- inspection ---
  int reg8(int id, int address) const;
  int reg16(int id, int address) const;
  bool has(int id) const;
  EmulatorStats stats() const;

 private:
  struct Servo {
    std::array<std::uint8_t, 50> table{};
    double position = 512.0;  // continuous present position (units)
    double speed = 0.0;       // units/s
    bool silent = false;
    int bad_checksum = 0;
    int truncate = 0;
    std::uint8_t forced_error = 0;
    bool shutdown = false;
  };
  void run();
  void handle(const Packet& p, std::size_t wire_bytes);
  void advance(Servo& s, double dt);
  std::uint8_t error_byte(Servo& s);
  void apply_write(Servo& s, std::uint8_t address, const std::uint8_t* data, std::size_t n);
  void reply(Servo& s, const Bytes& params, std::uint8_t extra_error,
             std::chrono::steady_clock::time_point rx_done);
  Servo* find(int id);
  const Servo* find(int id) const;

  EmulatorOptions opt_;
  std::map<int, Servo> servos_;
  mutable std::mutex mu_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  int master_ = -1, slave_ = -1;
  std::string path_;
  EmulatorStats stats_;
  std::chrono::steady_clock::time_point last_advance_;
  std::chrono::steady_clock::time_point wire_free_;
};

}  // namespace bipedlab::hw
