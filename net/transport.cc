#include "net/transport.h"

namespace bipedlab::net {

namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

std::string peer_of(const tcp::socket& s) {
  boost::system::error_code ec;
  auto ep = s.remote_endpoint(ec);
  return ec ? std::string() : ep.address().to_string();
}

class TcpTransport final : public Transport {
 public:
  explicit TcpTransport(tcp::socket s) : sock_(std::move(s)) {}
  void async_start(Done done) override {
    asio::post(sock_.get_executor(), [done] { done({}); });
  }
  void async_read_some(asio::mutable_buffer b, Handler h) override {
    sock_.async_read_some(b, std::move(h));
  }
  void async_write(asio::const_buffer b, Handler h) override {
    asio::async_write(sock_, b, std::move(h));
  }
  void start(boost::system::error_code& ec) override { ec = {}; }
  std::size_t read_some(asio::mutable_buffer b, boost::system::error_code& ec) override {
    return sock_.read_some(b, ec);
  }
  void write(asio::const_buffer b, boost::system::error_code& ec) override {
    asio::write(sock_, b, ec);
  }
  void close() override {
    boost::system::error_code ec;
    sock_.shutdown(tcp::socket::shutdown_both, ec);
    sock_.close(ec);
  }
  bool is_open() const override { return sock_.is_open(); }
  bool secure() const override { return false; }
  std::string peer() const override { return peer_of(sock_); }

 private:
  tcp::socket sock_;
};

class TlsTransport final : public Transport {
 public:
  TlsTransport(tcp::socket s, asio::ssl::context& ctx, bool server)
      : stream_(std::move(s), ctx), server_(server) {}
  void async_start(Done done) override { stream_.async_handshake(role(), std::move(done)); }
  void async_read_some(asio::mutable_buffer b, Handler h) override {
    stream_.async_read_some(b, std::move(h));
  }
  void async_write(asio::const_buffer b, Handler h) override {
    asio::async_write(stream_, b, std::move(h));
  }
  void start(boost::system::error_code& ec) override { stream_.handshake(role(), ec); }
  std::size_t read_some(asio::mutable_buffer b, boost::system::error_code& ec) override {
    return stream_.read_some(b, ec);
  }
  void write(asio::const_buffer b, boost::system::error_code& ec) override {
    asio::write(stream_, b, ec);
  }
  void close() override {
    boost::system::error_code ec;
    stream_.next_layer().shutdown(tcp::socket::shutdown_both, ec);
    stream_.next_layer().close(ec);
  }
  bool is_open() const override { return stream_.next_layer().is_open(); }
  bool secure() const override { return true; }
  std::string peer() const override { return peer_of(stream_.next_layer()); }

 private:
  asio::ssl::stream_base::handshake_type role() const {
    return server_ ? asio::ssl::stream_base::server : asio::ssl::stream_base::client;
  }
  asio::ssl::stream<tcp::socket> stream_;
  bool server_;
};

}  // namespace

std::shared_ptr<Transport> make_transport(tcp::socket sock, asio::ssl::context* tls, bool server) {
  if (tls) return std::make_shared<TlsTransport>(std::move(sock), *tls, server);
  return std::make_shared<TcpTransport>(std::move(sock));
}

}  // namespace bipedlab::net
