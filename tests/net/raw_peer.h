// raw_peer: what the server tests share to speak frames by hand — a plain connection, its
// Errors, and a wall-clock wait
#pragma once

#include <boost/asio.hpp>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "net/auth.h"
#include "net/bipedlab.pb.h"
#include "net/frame.h"
#include "tests/net/support.h"

namespace bipedlab::net::test {

namespace asio = boost::asio;
using asio::ip::tcp;

// a raw connection speaking frames by hand
struct Raw {
  asio::io_context io;
  tcp::socket sock{io};
  FrameDecoder dec;
  explicit Raw(std::uint16_t port, const std::string& host = "127.0.0.1") {
    sock.connect({asio::ip::make_address(host), port});
  }
  void send_bytes(const std::string& b) { asio::write(sock, asio::buffer(b)); }
  // seq 0: the one after the last sent (the server requires increasing numbers)
  void send(MsgType t, const google::protobuf::MessageLite& m, std::uint32_t seq = 0) {
    last_seq = seq ? seq : last_seq + 1;
    send_bytes(encode_frame(t, last_seq, m.SerializeAsString()));
  }
  std::uint32_t last_seq = 0;
  // the next frame, or false when the server closed the connection
  bool next(Frame& f, double timeout_s = 3.0) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!dec.next(f)) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      sock.non_blocking(true);
      char buf[4096];
      boost::system::error_code ec;
      std::size_t n = sock.read_some(asio::buffer(buf), ec);
      if (ec == asio::error::would_block) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      if (ec) return false;
      dec.feed(buf, n);
    }
    return true;
  }
  // read until the server closes; the Error frames seen on the way
  std::vector<wire::Error> until_closed(double timeout_s = 3.0) {
    std::vector<wire::Error> errs;
    Frame f;
    while (next(f, timeout_s))
      if (f.type == MsgType::kError) {
        wire::Error e;
        e.ParseFromString(f.payload);
        errs.push_back(e);
      }
    return errs;
  }
  // Hello + correct (or wrong) authentication
  bool authenticate(const std::string& key = kKey) {
    wire::Hello h;
    h.set_protocol_version(1);
    send(MsgType::kHello, h);
    Frame f;
    if (!next(f) || f.type != MsgType::kServerInfo) return false;
    wire::ServerInfo si;
    si.ParseFromString(f.payload);
    wire::AuthResponse r;
    r.set_hmac(auth_hmac(key, si.nonce(), si.session_id()));
    send(MsgType::kAuthResponse, r, 2);
    return next(f) && f.type == MsgType::kAck;
  }
};

// the text of the first closing Error with code `c` ("" when none)
inline std::string closing_text(const std::vector<wire::Error>& errs, wire::ErrorCode c) {
  for (const auto& e : errs)
    if (e.code() == c && e.closing()) return e.text();
  return "";
}

inline bool has_code(const std::vector<wire::Error>& errs, wire::ErrorCode c) {
  for (const auto& e : errs)
    if (e.code() == c && e.closing()) return true;
  return false;
}

// wait (wall clock) until the condition holds or the timeout passes
template <class F>
bool eventually(F f, double timeout_s) {
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return f();
}

}  // namespace bipedlab::net::test
