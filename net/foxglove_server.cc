#include "net/foxglove_server.h"

#include <boost/beast/core.hpp>
#include <boost/beast/http/field.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <map>
#include <nlohmann/json.hpp>

namespace bipedlab::net {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = unsigned(static_cast<unsigned char>(bytes[i])) << 16 |
                       unsigned(static_cast<unsigned char>(bytes[i + 1])) << 8 |
                       unsigned(static_cast<unsigned char>(bytes[i + 2]));
    for (int s = 18; s >= 0; s -= 6) out += k[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    const bool two = i + 1 < bytes.size();
    const unsigned v = unsigned(static_cast<unsigned char>(bytes[i])) << 16 |
                       (two ? unsigned(static_cast<unsigned char>(bytes[i + 1])) << 8 : 0u);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += two ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// one WebSocket client: its subscriptions (subscription id → channel) and its send queue
class FoxgloveServer::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(FoxgloveServer& srv, tcp::socket sock) : srv_(srv), ws_(std::move(sock)) {}

  void start() {
    beast::error_code ec;
    // a small kernel buffer: a stalled client fills its queue (and loses messages) quickly
    beast::get_lowest_layer(ws_).set_option(asio::socket_base::send_buffer_size(64 * 1024), ec);
    beast::get_lowest_layer(ws_).set_option(tcp::no_delay(true), ec);
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
      res.set(beast::http::field::server, "bipedlab");
    }));
    ws_.async_accept([self = shared_from_this()](beast::error_code e) {
      if (e) return self->close();
      ++self->srv_.stats_.connections;
      ++self->srv_.open_;
      self->counted_ = true;
      nlohmann::json info = {{"op", "serverInfo"},
                             {"name", self->srv_.cfg_.name},
                             {"capabilities", nlohmann::json::array()},
                             {"supportedEncodings", nlohmann::json::array()},
                             {"metadata", nlohmann::json::object()}};
      self->send(std::make_shared<std::string>(info.dump()), true, false);
      self->send(std::make_shared<std::string>(self->srv_.advertise()), true, false);
      self->read();
    });
  }

  // the subscription ids of a channel (empty when not subscribed)
  const std::map<std::uint32_t, std::size_t>& subscriptions() const { return subs_; }

  void send(std::shared_ptr<const std::string> data, bool text, bool droppable) {
    if (closed_) return;
    if (droppable && queue_.size() >= srv_.cfg_.max_queue) {
      ++srv_.stats_.messages_dropped;
      return;
    }
    queue_.push_back({std::move(data), text});
    if (!writing_) write_next();
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).close(ec);
    if (counted_) --srv_.open_;
    srv_.sessions_.erase(shared_from_this());
  }

 private:
  struct Out {
    std::shared_ptr<const std::string> data;
    bool text;
  };

  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code e, std::size_t) {
      if (e) return self->close();
      self->request(beast::buffers_to_string(self->in_.data()));
      self->in_.consume(self->in_.size());
      self->read();
    });
  }

  // a client request: subscribe and unsubscribe; anything else is counted and ignored
  void request(const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    const std::string op = j.is_object() ? j.value("op", "") : "";
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const auto& s : j["subscriptions"]) {
        if (!s.is_object() || !s.value("id", nlohmann::json()).is_number_unsigned() ||
            !s.value("channelId", nlohmann::json()).is_number_unsigned() ||
            s["channelId"].get<std::size_t>() >= srv_.channels_.size()) {
          ++srv_.stats_.bad_requests;
          continue;
        }
        subs_[s["id"].get<std::uint32_t>()] = s["channelId"].get<std::size_t>();
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") &&
               j["subscriptionIds"].is_array()) {
      for (const auto& id : j["subscriptionIds"])
        if (id.is_number_unsigned()) subs_.erase(id.get<std::uint32_t>());
    } else {
      ++srv_.stats_.bad_requests;  // read-only: no client channels, services or parameters
    }
  }

  void write_next() {
    writing_ = true;
    ws_.text(queue_.front().text);
    ws_.async_write(asio::buffer(*queue_.front().data),
                    [self = shared_from_this()](beast::error_code e, std::size_t) {
                      if (e) return self->close();
                      if (!self->queue_.front().text) ++self->srv_.stats_.messages_sent;
                      self->queue_.pop_front();
                      self->writing_ = false;
                      if (!self->queue_.empty()) self->write_next();
                    });
  }

  FoxgloveServer& srv_;
  websocket::stream<tcp::socket> ws_;
  beast::flat_buffer in_;
  std::map<std::uint32_t, std::size_t> subs_;
  std::deque<Out> queue_;
  bool writing_ = false, closed_ = false, counted_ = false;
};

FoxgloveServer::FoxgloveServer(FoxgloveConfig cfg, std::vector<FoxgloveChannel> channels,
                               FoxgloveEncode encode)
    : cfg_(std::move(cfg)),
      channels_(std::move(channels)),
      encode_(std::move(encode)),
      acceptor_(io_) {
  beast::error_code ec;
  asio::ip::make_address(cfg_.address, ec);
  if (ec) throw std::invalid_argument("--foxglove: bad address '" + cfg_.address + "'");
}

FoxgloveServer::~FoxgloveServer() { stop(); }

std::string FoxgloveServer::advertise() const {
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const FoxgloveChannel& c = channels_[i];
    list.push_back({{"id", i},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schemaEncoding", c.schema_encoding},
                    {"schema", c.schema_encoding == "protobuf" ? base64(c.schema) : c.schema}});
  }
  return nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump();
}

void FoxgloveServer::start() {
  beast::error_code ec;
  const auto addr = asio::ip::make_address(cfg_.address, ec);
  if (ec) throw std::runtime_error("--foxglove: bad address '" + cfg_.address + "'");
  const tcp::endpoint ep(addr, cfg_.port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("--foxglove: cannot listen on " + cfg_.address + ":" +
                             std::to_string(cfg_.port) + ": " + ec.message());
  port_ = acceptor_.local_endpoint().port();
  accept();
  started_ = true;
  thread_ = std::thread([this] { io_.run(); });
}

void FoxgloveServer::stop() {
  if (!started_.exchange(false)) return;
  asio::post(io_, [this] {
    beast::error_code ec;
    acceptor_.close(ec);
    for (const auto& s : std::set<std::shared_ptr<Session>>(sessions_)) s->close();
  });
  thread_.join();
}

void FoxgloveServer::accept() {
  acceptor_.async_accept([this](beast::error_code ec, tcp::socket sock) {
    if (ec) return;  // closed by stop()
    auto s = std::make_shared<Session>(*this, std::move(sock));
    sessions_.insert(s);
    s->start();
    accept();
  });
}

void FoxgloveServer::publish(const LoopSnapshot& s) {
  if (!started_ || open_ == 0) return;
  if (pending_ >= 4) {  // the I/O thread is behind: this snapshot is not encoded
    ++stats_.snapshots_dropped;
    return;
  }
  ++pending_;
  auto p = std::make_shared<const LoopSnapshot>(s);
  asio::post(io_, [this, p] { deliver(p); });
}

void FoxgloveServer::deliver(const std::shared_ptr<const LoopSnapshot>& s) {
  --pending_;
  bool any = false;
  for (const auto& c : sessions_) any = any || !c->subscriptions().empty();
  if (!any) return;
  batch_.clear();
  encode_(*s, batch_);
  for (const FoxgloveMessage& m : batch_)
    for (const auto& c : std::set<std::shared_ptr<Session>>(sessions_))
      for (const auto& [sub, channel] : c->subscriptions()) {
        if (channel != m.channel) continue;
        auto frame = std::make_shared<std::string>();
        frame->reserve(13 + m.data.size());
        frame->push_back(char(0x01));  // Message Data
        for (int i = 0; i < 4; ++i) frame->push_back(char((sub >> (8 * i)) & 0xff));
        for (int i = 0; i < 8; ++i) frame->push_back(char((m.time_ns >> (8 * i)) & 0xff));
        *frame += m.data;
        c->send(std::move(frame), false, true);
      }
}

}  // namespace bipedlab::net
