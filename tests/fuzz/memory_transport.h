// memory_transport: a session fuzzer's connection — the bytes the harness delivers are what the
// server's session reads, what it writes is kept for the harness to check. Its handlers run on
// the io_context the harness polls, as a socket's would.
#pragma once

#include <algorithm>
#include <boost/asio.hpp>
#include <cstring>
#include <string>

#include "net/transport.h"

namespace bipedlab::net::fuzz {

class MemoryTransport final : public Transport {
 public:
  explicit MemoryTransport(boost::asio::io_context& io) : io_(io) {}

  void async_start(Done done) override {
    boost::asio::post(io_, [done] { done({}); });
  }
  void async_read_some(boost::asio::mutable_buffer b, Handler h) override {
    read_buf_ = b;
    reader_ = std::move(h);
    pump();
  }
  void async_write(boost::asio::const_buffer b, Handler h) override {
    if (!open_) {
      boost::asio::post(io_, [h] { h(boost::asio::error::broken_pipe, 0); });
      return;
    }
    written.append(static_cast<const char*>(b.data()), b.size());
    const std::size_t n = b.size();
    boost::asio::post(io_, [h, n] { h({}, n); });
  }
  // the synchronous side is the lockstep client's, never a server session's
  void start(boost::system::error_code& ec) override {
    ec = boost::asio::error::operation_not_supported;
  }
  std::size_t read_some(boost::asio::mutable_buffer, boost::system::error_code& ec) override {
    ec = boost::asio::error::operation_not_supported;
    return 0;
  }
  void write(boost::asio::const_buffer, boost::system::error_code& ec) override {
    ec = boost::asio::error::operation_not_supported;
  }
  void close() override {
    open_ = false;
    closed_by_server = true;
    if (!reader_) return;
    auto h = std::move(reader_);
    reader_ = nullptr;
    boost::asio::post(io_, [h] { h(boost::asio::error::operation_aborted, 0); });
  }
  bool is_open() const override { return open_; }
  bool secure() const override { return false; }
  std::string peer() const override { return "memory"; }

  // the harness: bytes from the peer, and the peer's close
  void deliver(const std::string& bytes) {
    in_ += bytes;
    pump();
  }
  void hang_up() {
    eof_ = true;
    pump();
  }

  std::string written;            // everything the server sent
  bool closed_by_server = false;  // close() was called

 private:
  void pump() {
    if (!reader_ || (in_.empty() && !eof_)) return;
    auto h = std::move(reader_);
    reader_ = nullptr;
    if (in_.empty()) {
      boost::asio::post(io_, [h] { h(boost::asio::error::eof, 0); });
      return;
    }
    const std::size_t n = std::min(in_.size(), read_buf_.size());
    std::memcpy(read_buf_.data(), in_.data(), n);
    in_.erase(0, n);
    boost::asio::post(io_, [h, n] { h({}, n); });
  }

  boost::asio::io_context& io_;
  boost::asio::mutable_buffer read_buf_;
  Handler reader_;
  std::string in_;
  bool eof_ = false, open_ = true;
};

}  // namespace bipedlab::net::fuzz
