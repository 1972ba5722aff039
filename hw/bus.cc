#include "hw/bus.h"

#include <fcntl.h>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

namespace bipedlab::hw {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

struct Bus::Io {
  asio::io_context ctx;
  asio::serial_port port{ctx};
  PacketParser parser;
};

Bus::Bus(PortOptions opt) : opt_(std::move(opt)), io_(std::make_unique<Io>()) {}
Bus::~Bus() { close(); }

bool Bus::is_open() const { return io_->port.is_open(); }

void Bus::close() {
  boost::system::error_code ec;
  if (io_->port.is_open()) io_->port.close(ec);
}

bool Bus::open(std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = opt_.device + ": " + why;
    close();
    return false;
  };
  // name the usual causes before Asio's generic message
  if (::access(opt_.device.c_str(), F_OK) != 0) return fail("no such serial device");
  if (::access(opt_.device.c_str(), R_OK | W_OK) != 0)
    return fail("permission denied (add the user to group 'dialout' or fix the device's mode)");
  boost::system::error_code ec;
  io_->port.open(opt_.device, ec);
  if (ec) return fail("cannot open: " + ec.message());
  // 8N1, no flow control; Asio's open already put the line in raw mode
  io_->port.set_option(asio::serial_port_base::baud_rate(opt_.baud), ec);
  if (ec) return fail("cannot set " + std::to_string(opt_.baud) + " baud: " + ec.message());
  io_->port.set_option(asio::serial_port_base::character_size(8), ec);
  if (!ec)
    io_->port.set_option(asio::serial_port_base::parity(asio::serial_port_base::parity::none), ec);
  if (!ec)
    io_->port.set_option(asio::serial_port_base::stop_bits(asio::serial_port_base::stop_bits::one),
                         ec);
  if (!ec)
    io_->port.set_option(
        asio::serial_port_base::flow_control(asio::serial_port_base::flow_control::none), ec);
  if (ec) return fail("cannot set 8N1: " + ec.message());
  const int fd = io_->port.native_handle();
  // one process per bus: a second resident on the same adapter would garble both
  ::ioctl(fd, TIOCEXCL);
  if (opt_.rs485) {
    serial_rs485 rs{};
    rs.flags = SER_RS485_ENABLED | SER_RS485_RTS_ON_SEND;
    if (::ioctl(fd, TIOCSRS485, &rs) != 0)
      return fail(std::string("cannot enable RS-485 mode (TIOCSRS485): ") + std::strerror(errno));
  }
  set_latency_timer();
  ::tcflush(fd, TCIOFLUSH);
  io_->parser.reset();
  dead_ = false;
  return true;
}

// FTDI adapters buffer received bytes for the latency timer (default 16 ms) before sending
// them over USB: a 10 ms cycle needs 1 ms (docs/hardware.md, "Dynamixel Protocol 1.0")
void Bus::set_latency_timer() {
  latency_note_ = "no latency timer (not a USB serial adapter)";
  if (opt_.latency_timer_ms <= 0) {
    latency_note_ = "latency timer left as it is";
    return;
  }
  char real[PATH_MAX];
  if (!::realpath(opt_.device.c_str(), real)) return;
  std::string name(real);
  name = name.substr(name.find_last_of('/') + 1);
  const std::string path = "/sys/bus/usb-serial/devices/" + name + "/latency_timer";
  std::ifstream in(path);
  int current = -1;
  if (!(in >> current)) return;
  if (current <= opt_.latency_timer_ms) {
    latency_note_ = "latency timer " + std::to_string(current) + " ms";
    return;
  }
  std::ofstream out(path);
  out << opt_.latency_timer_ms << "\n";
  out.close();
  if (out)
    latency_note_ = "latency timer set from " + std::to_string(current) + " to " +
                    std::to_string(opt_.latency_timer_ms) + " ms";
  else
    latency_note_ = "latency timer is " + std::to_string(current) + " ms and " + path +
                    " is not writable: cycles will be slow";
}

std::chrono::microseconds Bus::reply_timeout(std::size_t instruction_len,
                                             std::size_t status_params) const {
  const double wire =
      static_cast<double>(instruction_len + status_bytes(status_params)) * byte_time_us();
  const double delay = 2.0 * return_delay_units_;  // register 5 counts 2 µs units
  return std::chrono::microseconds(
      static_cast<long long>(wire + delay + opt_.latency_margin_ms * 1000.0));
}

Comm Bus::send(const Bytes& packet) {
  if (!is_open() || dead_) return Comm::kTxFail;
  // half duplex, one master: whatever waits in the input now answers an earlier, timed-out
  // instruction. Emptied here (kept as late replies), it cannot pass for this one's reply.
  drain_input();
  if (dead_) return Comm::kTxFail;
  io_->parser.reset();
  boost::system::error_code ec;
  asio::write(io_->port, asio::buffer(packet), ec);
  if (ec) {
    dead_ = true;
    return Comm::kTxFail;
  }
  return Comm::kSuccess;
}

long Bus::read_ready(std::uint8_t* buf, std::size_t cap) {
  const int fd = io_->port.native_handle();
  pollfd pfd{fd, POLLIN, 0};
  const int r = ::poll(&pfd, 1, 0);
  if (r < 0) return errno == EINTR ? 0 : -1;
  if (r == 0) return 0;
  const ssize_t n = ::read(fd, buf, cap);
  if (n > 0) return static_cast<long>(n);
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return 0;
  return -1;  // EOF or EIO: the device went away
}

void Bus::keep_late(Packet p) {
  std::lock_guard<std::mutex> lk(stats_mu_);
  ++stats_.late_replies;
  late_.push_back(std::move(p));
  while (late_.size() > kMaxLate) late_.pop_front();
}

void Bus::drain_input() {
  PacketParser parser;  // a late reply's tail without its header is dropped by the parser
  std::uint8_t buf[256];
  for (;;) {
    const long n = read_ready(buf, sizeof buf);
    if (n < 0) {
      dead_ = true;
      return;
    }
    if (n == 0) return;
    for (long i = 0; i < n; ++i) {
      Packet p;
      if (parser.feed(buf[i], p) == PacketParser::Status::kPacket) keep_late(std::move(p));
    }
  }
}

Comm Bus::feed(const std::uint8_t* data, std::size_t n, std::uint8_t id,
               std::size_t expected_params, Packet& out, bool& pending) {
  for (std::size_t i = 0; i < n; ++i) {
    Packet p;
    switch (io_->parser.feed(data[i], p)) {
      case PacketParser::Status::kNeedMore:
        pending = io_->parser.pending() > 0;  // a packet under way
        break;
      case PacketParser::Status::kPacket:
        pending = false;
        // a late reply to an earlier, timed-out transaction (another ID, or ours with another
        // length and no error) is not this one's: kept, and wait on. A servo refusing the
        // instruction (error byte set) answers without the data: a valid exchange carrying its
        // error.
        if (p.id != id || (p.params.size() != expected_params && p.code == 0)) {
          keep_late(std::move(p));
          break;
        }
        out = std::move(p);
        return Comm::kSuccess;
      case PacketParser::Status::kBadChecksum:
      case PacketParser::Status::kBadLength:
        pending = false;
        return Comm::kRxCorrupt;
    }
  }
  return Comm::kRxTimeout;
}

Comm Bus::receive(std::uint8_t id, std::size_t expected_params, Packet& out,
                  std::chrono::microseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  std::uint8_t buf[256];
  bool pending = false;  // a packet under way at the deadline: corrupt, not silent
  for (;;) {
    const auto now = Clock::now();
    if (now >= deadline) break;
    boost::system::error_code ec = asio::error::would_block;
    std::size_t n = 0;
    io_->port.async_read_some(asio::buffer(buf),
                              [&](const boost::system::error_code& e, std::size_t k) {
                                ec = e;
                                n = k;
                              });
    io_->ctx.restart();
    io_->ctx.run_for(deadline - now);
    if (!io_->ctx.stopped()) {
      // the deadline passed with the read pending: cancel it and let its handler run
      boost::system::error_code ignored;
      io_->port.cancel(ignored);
      io_->ctx.restart();
      io_->ctx.run();
    }
    if (ec == asio::error::operation_aborted || ec == asio::error::would_block) break;
    if (ec) {
      // EOF or EIO: the device went away (USB unplugged, the emulator's pty closed)
      dead_ = true;
      return Comm::kPortError;
    }
    const Comm c = feed(buf, n, id, expected_params, out, pending);
    if (c != Comm::kRxTimeout) return c;
  }
  // the deadline passed. This thread may have been descheduled across it (a loaded machine)
  // while the reply came in time: what has arrived by now is read before giving up.
  for (;;) {
    const long n = read_ready(buf, sizeof buf);
    if (n < 0) {
      dead_ = true;
      return Comm::kPortError;
    }
    if (n == 0) break;
    const Comm c = feed(buf, static_cast<std::size_t>(n), id, expected_params, out, pending);
    if (c != Comm::kRxTimeout) return c;
  }
  return pending ? Comm::kRxCorrupt : Comm::kRxTimeout;
}

void Bus::collect_late(std::chrono::microseconds duration) {
  const auto end = Clock::now() + duration;
  if (!is_open() || dead_) return;
  drain_input();
  io_->parser.reset();
  for (;;) {
    const auto now = Clock::now();
    if (now >= end || dead_) break;
    // 0xFF is never a status packet's ID (the parser reads a third 0xFF as header): every
    // packet that comes is a late one
    Packet p;
    receive(0xFF, 0, p, std::chrono::duration_cast<std::chrono::microseconds>(end - now));
  }
  io_->parser.reset();
}

std::vector<Packet> Bus::take_late() {
  std::lock_guard<std::mutex> lk(stats_mu_);
  std::vector<Packet> out(std::make_move_iterator(late_.begin()),
                          std::make_move_iterator(late_.end()));
  late_.clear();
  return out;
}

Comm Bus::transact(const Bytes& packet, std::uint8_t id, Packet* status, std::size_t status_params,
                   double timeout_scale) {
  {
    std::lock_guard<std::mutex> lk(stats_mu_);
    ++stats_.transactions;
  }
  Comm c = send(packet);
  if (c == Comm::kSuccess && status) {
    const auto timeout = reply_timeout(packet.size(), status_params);
    c = receive(id, status_params, *status,
                std::chrono::microseconds(static_cast<long long>(
                    static_cast<double>(timeout.count()) * std::max(timeout_scale, 1.0))));
  }
  std::lock_guard<std::mutex> lk(stats_mu_);
  switch (c) {
    case Comm::kSuccess:
      if (status && status->code != 0) ++stats_.device_errors;
      break;
    case Comm::kTxFail:
      ++stats_.tx_failures;
      break;
    case Comm::kRxTimeout:
      ++stats_.timeouts;
      break;
    case Comm::kRxCorrupt:
      ++stats_.checksum_errors;
      break;
    case Comm::kPortError:
      ++stats_.port_errors;
      break;
  }
  return c;
}

Comm Bus::ping(std::uint8_t id, std::uint8_t* error, double timeout_scale) {
  Packet st;
  Comm c = transact(make_ping(id), id, &st, 0, timeout_scale);
  if (c == Comm::kSuccess && error) *error = st.code;
  return c;
}

Comm Bus::read(std::uint8_t id, std::uint8_t address, std::uint8_t length, Bytes& data,
               std::uint8_t* error, double timeout_scale) {
  Packet st;
  Comm c = transact(make_read(id, address, length), id, &st, length, timeout_scale);
  if (c == Comm::kSuccess) {
    data = std::move(st.params);
    if (error) *error = st.code;
  }
  return c;
}

Comm Bus::write(std::uint8_t id, std::uint8_t address, const Bytes& data, std::uint8_t* error,
                double timeout_scale) {
  Packet st;
  Comm c = transact(make_write(id, address, data), id, &st, 0, timeout_scale);
  if (c == Comm::kSuccess && error) *error = st.code;
  return c;
}

Comm Bus::sync_write(std::uint8_t address, std::uint8_t length,
                     const std::vector<std::pair<std::uint8_t, Bytes>>& entries) {
  return transact(make_sync_write(address, length, entries), kBroadcastId, nullptr, 0);
}

BusStats Bus::stats() const {
  std::lock_guard<std::mutex> lk(stats_mu_);
  return stats_;
}

void Bus::record_cycle(double ms) {
  std::lock_guard<std::mutex> lk(stats_mu_);
  ++stats_.cycles;
  stats_.cycle_ms_last = ms;
  stats_.cycle_ms_mean += (ms - stats_.cycle_ms_mean) / static_cast<double>(stats_.cycles);
  if (ms > stats_.cycle_ms_max) stats_.cycle_ms_max = ms;
}

}  // namespace bipedlab::hw
