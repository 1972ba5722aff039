// bus: one Dynamixel bus — a serial port (Boost.Asio serial_port, 1 Mbps 8N1, half duplex,
// optional Linux RS-485 mode, the USB-serial latency timer lowered) and the Protocol 1.0
// transactions on it, each with a deadline, counted per bus.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "hw/protocol.h"

namespace bipedlab::hw {

struct PortOptions {
  std::string device;        // e.g. /dev/ttyUSB0 (or an emulator's pty)
  unsigned baud = 1000000;   // AX-12+ baud register 1 = 1 Mbps
  bool rs485 = false;        // enable the kernel's RS-485 mode (TIOCSRS485, RTS on send)
  int latency_timer_ms = 1;  // FTDI latency timer to set where the adapter has one; 0: leave it
  double latency_margin_ms = 3.0;  // added to every reply deadline (USB turnaround, scheduling)
};

// the bus's counters (copied out under the bus's lock)
struct BusStats {
  std::uint64_t cycles = 0;           // control cycles run on this bus
  std::uint64_t transactions = 0;     // instructions sent
  std::uint64_t timeouts = 0;         // COMM_RX_TIMEOUT
  std::uint64_t checksum_errors = 0;  // COMM_RX_CORRUPT (bad checksum, length or ID)
  std::uint64_t device_errors = 0;    // status packets with a nonzero error byte
  std::uint64_t tx_failures = 0;      // COMM_TX_FAIL
  std::uint64_t port_errors = 0;      // the port failed (closed, hang-up)
  std::uint64_t late_replies = 0;     // status packets that came after their exchange had ended
  double cycle_ms_last = 0, cycle_ms_mean = 0, cycle_ms_max = 0;
};

class Bus {
 public:
  explicit Bus(PortOptions opt);
  ~Bus();
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  // open and configure the port; false with a one-line reason naming the device
  bool open(std::string* error);
  void close();
  bool is_open() const;
  // the port failed (EOF / hang-up / I/O error) since it was opened
  bool dead() const { return dead_; }
  const PortOptions& options() const { return opt_; }
  // what was done about the latency timer ("set to 1 ms", "not a USB serial adapter", ...)
  const std::string& latency_note() const { return latency_note_; }

  // the return delay (register 5, 2 µs units) the servos on this bus use: part of deadlines
  void set_return_delay(int units) { return_delay_units_ = units; }
  int return_delay() const { return return_delay_units_; }

  // transactions; `error` receives the servo's error byte on kSuccess. An exchange can wait
  // longer than its deadline (`timeout_scale` × it: a retry)
  Comm ping(std::uint8_t id, std::uint8_t* error, double timeout_scale = 1.0);
  Comm read(std::uint8_t id, std::uint8_t address, std::uint8_t length, Bytes& data,
            std::uint8_t* error, double timeout_scale = 1.0);
  Comm write(std::uint8_t id, std::uint8_t address, const Bytes& data, std::uint8_t* error,
             double timeout_scale = 1.0);
  // no status follows a broadcast
  Comm sync_write(std::uint8_t address, std::uint8_t length,
                  const std::vector<std::pair<std::uint8_t, Bytes>>& entries);

  // time on the wire of n bytes: 10 bits a byte (8N1) at the baud rate
  double byte_time_us() const { return 10.0e6 / opt_.baud; }
  // the deadline of a transaction: instruction and status bytes on the wire + the servo's
  // return delay (2 µs a unit) + the latency margin
  std::chrono::microseconds reply_timeout(std::size_t instruction_len,
                                          std::size_t status_params) const;

  // Late replies. A reply can come after its deadline (a loaded host: a USB or pty transport
  // stalled 100 ms or more), when the host has moved on. Such a packet is never taken as the
  // answer of another exchange: before every instruction the input is emptied, and a status
  // from another ID (or of another length) is skipped. Each one is counted and kept (the newest
  // kMaxLate): the scan takes them as proof that the ID is on the bus.
  static constexpr std::size_t kMaxLate = 64;
  // wait `duration` for late replies (no instruction is sent)
  void collect_late(std::chrono::microseconds duration);
  // the late replies kept since the last call, oldest first
  std::vector<Packet> take_late();

  BusStats stats() const;
  void record_cycle(double ms);

 private:
  Comm transact(const Bytes& packet, std::uint8_t id, Packet* status, std::size_t status_params,
                double timeout_scale = 1.0);
  Comm send(const Bytes& packet);
  Comm receive(std::uint8_t id, std::size_t expected_params, Packet& out,
               std::chrono::microseconds timeout);
  // feed received bytes to the parser: kSuccess with `out` once the awaited status is complete,
  // kRxCorrupt on a malformed packet, else kRxTimeout (keep waiting); `pending` tells whether a
  // packet is under way
  Comm feed(const std::uint8_t* data, std::size_t n, std::uint8_t id, std::size_t expected_params,
            Packet& out, bool& pending);
  // the bytes that can be read without waiting; -1 if the port failed
  long read_ready(std::uint8_t* buf, std::size_t cap);
  // empty the input before an instruction: whatever is there answers an earlier one
  void drain_input();
  void keep_late(Packet p);
  void set_latency_timer();

  struct Io;
  PortOptions opt_;
  std::unique_ptr<Io> io_;
  std::atomic<bool> dead_{false};
  int return_delay_units_ = 250;  // the AX-12+'s default until configured
  std::string latency_note_;
  mutable std::mutex stats_mu_;
  BusStats stats_;
  std::deque<Packet> late_;  // under stats_mu_
};

}  // namespace bipedlab::hw
