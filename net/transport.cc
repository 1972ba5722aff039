#include "net/transport.h"

namespace bipedlab::net {

namespace asio = boost::asio;
using asio::ip::tcp;
using TlsStream = asio::ssl::stream<tcp::socket>;

namespace {

// what differs between plain TCP and TLS: the socket below, and the handshake
tcp::socket& socket_of(tcp::socket& s) { return s; }
tcp::socket& socket_of(TlsStream& s) { return s.next_layer(); }
const tcp::socket& socket_of(const tcp::socket& s) { return s; }
const tcp::socket& socket_of(const TlsStream& s) { return s.next_layer(); }

void async_handshake(tcp::socket& s, bool, const Transport::Done& done) {
  asio::post(s.get_executor(), [done] { done({}); });  // nothing to agree on
}
void async_handshake(TlsStream& s, bool server, const Transport::Done& done) {
  s.async_handshake(server ? TlsStream::server : TlsStream::client, done);
}
void handshake(tcp::socket&, bool, boost::system::error_code& ec) { ec = {}; }
void handshake(TlsStream& s, bool server, boost::system::error_code& ec) {
  s.handshake(server ? TlsStream::server : TlsStream::client, ec);
}

// a Transport over a stream: a TCP socket or a TLS stream on one
template <class Stream>
class StreamTransport final : public Transport {
 public:
  template <class... A>
  StreamTransport(bool server, A&&... a) : s_(std::forward<A>(a)...), server_(server) {}
  void async_start(Done done) override { async_handshake(s_, server_, done); }
  void async_read_some(asio::mutable_buffer b, Handler h) override {
    s_.async_read_some(b, std::move(h));
  }
  void async_write(asio::const_buffer b, Handler h) override {
    asio::async_write(s_, b, std::move(h));
  }
  void start(boost::system::error_code& ec) override { handshake(s_, server_, ec); }
  std::size_t read_some(asio::mutable_buffer b, boost::system::error_code& ec) override {
    return s_.read_some(b, ec);
  }
  void write(asio::const_buffer b, boost::system::error_code& ec) override {
    asio::write(s_, b, ec);
  }
  void close() override {
    boost::system::error_code ec;
    socket_of(s_).shutdown(tcp::socket::shutdown_both, ec);
    socket_of(s_).close(ec);
  }
  bool is_open() const override { return socket_of(s_).is_open(); }
  bool secure() const override { return !std::is_same<Stream, tcp::socket>::value; }
  std::string peer() const override {
    boost::system::error_code ec;
    auto ep = socket_of(s_).remote_endpoint(ec);
    return ec ? std::string() : ep.address().to_string();
  }

 private:
  Stream s_;
  bool server_;
};

}  // namespace

std::shared_ptr<Transport> make_transport(tcp::socket sock, asio::ssl::context* tls, bool server) {
  if (tls) return std::make_shared<StreamTransport<TlsStream>>(server, std::move(sock), *tls);
  return std::make_shared<StreamTransport<tcp::socket>>(server, std::move(sock));
}

}  // namespace bipedlab::net
