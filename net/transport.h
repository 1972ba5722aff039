// transport: the byte stream a protocol connection runs on — plain TCP or TLS 1.3 over TCP
// (net/tls.h) — behind one interface, so that the server's sessions and the clients speak
// frames the same way on both. The server's session fuzzer gives a session a transport of
// its own (tests/fuzz/fuzz_session.cc).
#pragma once

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace bipedlab::net {

class Transport {
 public:
  using Handler = std::function<void(const boost::system::error_code&, std::size_t)>;
  using Done = std::function<void(const boost::system::error_code&)>;
  virtual ~Transport() = default;

  // asynchronous (on the socket's executor): the TLS handshake (at once for plain TCP), a read
  // of at least one byte, a write of the whole buffer
  virtual void async_start(Done done) = 0;
  virtual void async_read_some(boost::asio::mutable_buffer b, Handler h) = 0;
  virtual void async_write(boost::asio::const_buffer b, Handler h) = 0;
  // synchronous (the lockstep client): the same three
  virtual void start(boost::system::error_code& ec) = 0;
  virtual std::size_t read_some(boost::asio::mutable_buffer b, boost::system::error_code& ec) = 0;
  virtual void write(boost::asio::const_buffer b, boost::system::error_code& ec) = 0;
  // close the connection (no TLS close_notify: the protocol's own Error says why)
  virtual void close() = 0;
  virtual bool is_open() const = 0;
  virtual bool secure() const = 0;
  // the peer's address ("" when unknown)
  virtual std::string peer() const = 0;
};

// TCP, with or without TLS (`tls` null: plain); `server` is the TLS role
std::shared_ptr<Transport> make_transport(boost::asio::ip::tcp::socket sock,
                                          boost::asio::ssl::context* tls, bool server);

}  // namespace bipedlab::net
