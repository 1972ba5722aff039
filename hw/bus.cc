#include "hw/bus.h"

#include <fcntl.h>
#include <linux/serial.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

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
// them over USB: a 10 ms cycle needs 1 ms (facts.md §3)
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
  // a late reply from an earlier transaction is skipped by receive() (another ID or length)
  io_->parser.reset();
  boost::system::error_code ec;
  asio::write(io_->port, asio::buffer(packet), ec);
  if (ec) {
    dead_ = true;
    return Comm::kTxFail;
  }
  return Comm::kSuccess;
}

Comm Bus::receive(std::uint8_t id, std::size_t expected_params, Packet& out,
                  std::chrono::microseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  std::uint8_t buf[256];
  bool got_bytes = false;  // a packet under way at the deadline: corrupt, not silent
  for (;;) {
    const auto now = Clock::now();
    if (now >= deadline) return got_bytes ? Comm::kRxCorrupt : Comm::kRxTimeout;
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
    if (ec == asio::error::operation_aborted || ec == asio::error::would_block)
      return got_bytes ? Comm::kRxCorrupt : Comm::kRxTimeout;
    if (ec) {
      // EOF or EIO: the device went away (USB unplugged, the emulator's pty closed)
      dead_ = true;
      return Comm::kPortError;
    }
    for (std::size_t i = 0; i < n; ++i) {
      Packet p;
      switch (io_->parser.feed(buf[i], p)) {
        case PacketParser::Status::kNeedMore:
          got_bytes = io_->parser.pending() > 0;  // a packet under way
          break;
        case PacketParser::Status::kPacket:
          got_bytes = false;
          // a late reply to an earlier, timed-out transaction (another ID, or ours with another
          // length and no error) is not this one's: wait on. A servo refusing the instruction
          // (error byte set) answers without the data: a valid exchange carrying its error.
          if (p.id != id || (p.params.size() != expected_params && p.code == 0)) {
            break;
          }
          out = std::move(p);
          return Comm::kSuccess;
        case PacketParser::Status::kBadChecksum:
        case PacketParser::Status::kBadLength:
          return Comm::kRxCorrupt;
      }
    }
  }
}

Comm Bus::transact(const Bytes& packet, std::uint8_t id, Packet* status,
                   std::size_t status_params) {
  {
    std::lock_guard<std::mutex> lk(stats_mu_);
    ++stats_.transactions;
  }
  Comm c = send(packet);
  if (c == Comm::kSuccess && status) {
    c = receive(id, status_params, *status, reply_timeout(packet.size(), status_params));
  }
  if (c != Comm::kSuccess && std::getenv("BIPEDLAB_HW_DEBUG"))
    std::fprintf(stderr, "bus %s: id %d inst %d: %s\n", opt_.device.c_str(), id, packet[4],
                 comm_name(c));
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

Comm Bus::ping(std::uint8_t id, std::uint8_t* error) {
  Packet st;
  Comm c = transact(make_ping(id), id, &st, 0);
  if (c == Comm::kSuccess && error) *error = st.code;
  return c;
}

Comm Bus::read(std::uint8_t id, std::uint8_t address, std::uint8_t length, Bytes& data,
               std::uint8_t* error) {
  Packet st;
  Comm c = transact(make_read(id, address, length), id, &st, length);
  if (c == Comm::kSuccess) {
    data = std::move(st.params);
    if (error) *error = st.code;
  }
  return c;
}

Comm Bus::write(std::uint8_t id, std::uint8_t address, const Bytes& data, std::uint8_t* error) {
  Packet st;
  Comm c = transact(make_write(id, address, data), id, &st, 0);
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
