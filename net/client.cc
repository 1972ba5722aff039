#include "net/client.h"

#include <boost/asio.hpp>
#include <deque>
#include <thread>

#include "net/auth.h"
#include "net/command_messages.h"
#include "net/frame.h"
#include "net/tls.h"
#include "net/transport.h"

namespace bipedlab::net {

namespace asio = boost::asio;
using asio::ip::tcp;

bool parse_host_port(const std::string& s, std::string& host, std::uint16_t& port) {
  auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= s.size()) return false;
  host = s.substr(0, colon);
  const std::string p = s.substr(colon + 1);
  if (p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos) return false;
  unsigned long v = std::stoul(p);
  if (v == 0 || v > 65535) return false;
  port = static_cast<std::uint16_t>(v);
  return true;
}

struct Client::Impl : std::enable_shared_from_this<Client::Impl> {
  enum class Phase { kIdle, kConnecting, kHello, kAuth, kSubscribe, kReady, kFailed, kClosed };

  explicit Impl(ClientOptions o)
      : opts(std::move(o)),
        work(asio::make_work_guard(io)),
        sock(io),
        hb_timer(io),
        retry_timer(io) {}

  ClientOptions opts;
  asio::io_context io;
  asio::executor_work_guard<asio::io_context::executor_type> work;
  tcp::socket sock;               // while connecting; then the transport's
  std::shared_ptr<Transport> tr;  // the connection (plain or TLS)
  std::unique_ptr<asio::ssl::context> tls;
  asio::steady_timer hb_timer, retry_timer;
  std::thread thread;
  std::array<char, 65536> buf{};
  FrameDecoder decoder;
  std::deque<std::shared_ptr<std::string>> outq;
  bool writing = false;
  double backoff = 0.1;

  mutable std::mutex mu;
  std::condition_variable cv;
  Phase phase = Phase::kIdle;
  std::string err;
  wire::ServerInfo info;
  bool controller = false;
  bool have_state = false;
  wire::StateFrame state;
  std::map<std::uint32_t, std::pair<bool, std::string>> replies;  // seq → (ok, text)
  std::uint64_t received = 0, reconnects = 0;
  std::uint32_t seq = 0;
  std::uint64_t generation = 0;  // connections made: a frame queued for one never reaches the next
  std::uint32_t auth_seq = 0, sub_seq = 0;
  StateCallback callback;
  bool closing = false;

  std::uint32_t next_seq() {
    std::lock_guard<std::mutex> lk(mu);
    return ++seq;
  }

  void set_phase(Phase p, const std::string& e = "") {
    std::lock_guard<std::mutex> lk(mu);
    phase = p;
    if (!e.empty()) err = e;
    cv.notify_all();
  }

  // I/O thread: queue a frame
  void write(std::shared_ptr<std::string> f) {
    if (!tr) return;  // dropped: reconnecting or failed
    outq.push_back(std::move(f));
    if (!writing) write_next();
  }
  void write_next() {
    if (outq.empty()) {
      writing = false;
      return;
    }
    writing = true;
    auto self = shared_from_this();
    auto keep = tr;
    tr->async_write(asio::buffer(*outq.front()),
                    [self, keep](const boost::system::error_code& ec, std::size_t) {
                      if (keep != self->tr) return;  // a connection since dropped
                      if (ec) return self->dropped("send failed: " + ec.message());
                      self->outq.pop_front();
                      self->write_next();
                    });
  }
  // any thread, ready: send a message. Its sequence number is taken and its write posted under
  // one lock, so frames leave in the order of their numbers (the server requires it)
  std::uint32_t send(MsgType t, const google::protobuf::MessageLite& m) {
    const std::string payload = m.SerializeAsString();
    std::lock_guard<std::mutex> lk(mu);
    if (phase != Phase::kReady) return 0;
    const std::uint32_t s = ++seq;
    auto frame = std::make_shared<std::string>(encode_frame(t, s, payload));
    auto self = shared_from_this();
    const std::uint64_t gen = generation;
    asio::post(io, [self, frame, gen] {
      if (gen == self->generation) self->write(frame);
    });
    return s;
  }

  void start_connect() {
    set_phase(Phase::kConnecting);
    decoder = FrameDecoder();
    outq.clear();
    writing = false;
    auto self = shared_from_this();
    boost::system::error_code ec;
    auto addr = asio::ip::make_address(opts.host, ec);
    if (ec) {
      // resolve a host name
      tcp::resolver res(io);
      auto eps = res.resolve(opts.host, std::to_string(opts.port), ec);
      if (ec || eps.empty()) return dropped("cannot resolve '" + opts.host + "'");
      addr = eps.begin()->endpoint().address();
    }
    sock = tcp::socket(io);
    const bool secure =
        opts.tls == TlsMode::kOn || (opts.tls == TlsMode::kAuto && !addr.is_loopback());
    sock.async_connect(tcp::endpoint(addr, opts.port),
                       [self, secure](const boost::system::error_code& e) {
                         if (e) return self->dropped("cannot connect: " + e.message());
                         boost::system::error_code ig;
                         self->sock.set_option(tcp::no_delay(true), ig);
                         self->start_session(secure);
                       });
  }

  // the TLS handshake (if secure), then Hello
  void start_session(bool secure) {
    if (secure && !tls)
      tls = std::make_unique<asio::ssl::context>(make_tls_context(opts.key, false));
    {
      std::lock_guard<std::mutex> lk(mu);
      ++generation;
    }
    tr = make_transport(std::move(sock), secure ? tls.get() : nullptr, false);
    auto self = shared_from_this();
    auto keep = tr;
    tr->async_start([self, keep](const boost::system::error_code& ec) {
      if (keep != self->tr) return;
      // a wrong key fails here: the server gives a TLS peer nothing else
      if (ec) return self->dropped("TLS handshake failed (wrong key?): " + ec.message(), true);
      self->set_phase(Phase::kHello);
      wire::Hello h;
      h.set_protocol_version(kProtocolVersion);
      h.set_client_name(self->opts.name);
      h.set_client_version("0.1.0");
      self->write(std::make_shared<std::string>(
          encode_frame(MsgType::kHello, self->next_seq(), h.SerializeAsString())));
      self->read();
    });
  }

  void read() {
    auto self = shared_from_this();
    auto keep = tr;
    tr->async_read_some(asio::buffer(buf),
                        [self, keep](const boost::system::error_code& ec, std::size_t n) {
                          if (keep != self->tr) return;
                          if (ec) return self->dropped("connection closed: " + ec.message());
                          self->decoder.feed(self->buf.data(), n);
                          Frame f;
                          while (self->decoder.next(f)) {
                            if (!self->handle(f)) return;
                          }
                          if (self->decoder.error() != FrameError::kNone)
                            return self->dropped(std::string("bad frame from the server: ") +
                                                 frame_error_text(self->decoder.error()));
                          self->read();
                        });
  }

  // false: the connection was dropped
  bool handle(const Frame& f) {
    Phase p;
    {
      std::lock_guard<std::mutex> lk(mu);
      p = phase;
    }
    if (f.type == MsgType::kError) {
      wire::Error e;
      e.ParseFromString(f.payload);
      const std::string text = e.text();
      if (p != Phase::kReady || e.closing()) {
        dropped("server: " + text, p != Phase::kReady);
        return false;
      }
      std::lock_guard<std::mutex> lk(mu);
      if (e.code() == wire::ERR_LEASE_LOST) controller = false;
      replies[e.ack_seq()] = {false, text};
      cv.notify_all();
      return true;
    }
    switch (p) {
      case Phase::kHello: {
        wire::ServerInfo si;
        if (f.type != MsgType::kServerInfo || !si.ParseFromString(f.payload)) {
          dropped("expected ServerInfo", true);
          return false;
        }
        {
          std::lock_guard<std::mutex> lk(mu);
          info = si;
          phase = Phase::kAuth;
        }
        wire::AuthResponse r;
        r.set_hmac(auth_hmac(opts.key, si.nonce(), si.session_id()));
        auth_seq = next_seq();
        write(std::make_shared<std::string>(
            encode_frame(MsgType::kAuthResponse, auth_seq, r.SerializeAsString())));
        return true;
      }
      case Phase::kAuth: {
        if (f.type != MsgType::kAck) {
          dropped("expected the authentication result", true);
          return false;
        }
        set_phase(Phase::kSubscribe);
        wire::Subscribe s;
        s.set_role(opts.controller ? wire::ROLE_CONTROLLER : wire::ROLE_OBSERVER);
        s.set_force(opts.force);
        s.set_ground_truth(opts.ground_truth);
        s.set_state_stream(opts.state_stream);
        sub_seq = next_seq();
        write(std::make_shared<std::string>(
            encode_frame(MsgType::kSubscribe, sub_seq, s.SerializeAsString())));
        return true;
      }
      case Phase::kSubscribe: {
        if (f.type != MsgType::kAck) {
          dropped("expected the subscription's Ack", true);
          return false;
        }
        wire::Ack a;
        a.ParseFromString(f.payload);
        {
          std::lock_guard<std::mutex> lk(mu);
          controller = a.text() == "controller";
          phase = Phase::kReady;
          backoff = 0.1;
          cv.notify_all();
        }
        heartbeat();
        return true;
      }
      case Phase::kReady:
        return on_ready_frame(f);
      default:
        return true;
    }
  }

  bool on_ready_frame(const Frame& f) {
    if (f.type == MsgType::kAck) {
      wire::Ack a;
      a.ParseFromString(f.payload);
      std::lock_guard<std::mutex> lk(mu);
      replies[a.ack_seq()] = {true, a.text()};
      if (replies.size() > 1000) replies.erase(replies.begin());
      cv.notify_all();
      return true;
    }
    if (f.type == MsgType::kStateFrame) {
      const auto now = Clock::now();
      wire::StateFrame s;
      if (!s.ParseFromString(f.payload)) {
        dropped("a StateFrame does not parse");
        return false;
      }
      StateCallback cb;
      {
        std::lock_guard<std::mutex> lk(mu);
        ++received;
        state = s;
        have_state = true;
        controller = s.controller();
        cb = callback;
        cv.notify_all();
      }
      if (cb) cb(s, now);
    }
    return true;
  }

  // every heartbeat_s while ready (0: never)
  void heartbeat() {
    if (opts.heartbeat_s <= 0) return;
    auto self = shared_from_this();
    hb_timer.expires_after(std::chrono::microseconds(static_cast<long>(opts.heartbeat_s * 1e6)));
    hb_timer.async_wait([self](const boost::system::error_code& ec) {
      if (ec) return;
      {
        std::lock_guard<std::mutex> lk(self->mu);
        if (self->phase != Phase::kReady) return;
      }
      wire::Heartbeat h;
      h.set_client_time_us(static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::microseconds>(Clock::now().time_since_epoch())
              .count()));
      self->send(MsgType::kHeartbeat, h);  // numbered in order with the other threads' commands
      self->heartbeat();
    });
  }

  // the connection ended; reconnect with backoff if asked (never after an auth refusal)
  void dropped(const std::string& why, bool fatal = false) {
    boost::system::error_code ig;
    sock.close(ig);
    // the connection's pending handlers see another transport (none) and do nothing
    if (auto old = std::move(tr)) old->close();
    tr.reset();
    hb_timer.cancel();
    bool retry;
    {
      std::lock_guard<std::mutex> lk(mu);
      retry = opts.reconnect && !fatal && !closing && phase != Phase::kClosed;
      ++generation;
      err = why;
      phase = retry ? Phase::kConnecting : Phase::kFailed;
      cv.notify_all();
    }
    if (!retry) return;
    auto self = shared_from_this();
    retry_timer.expires_after(std::chrono::milliseconds(static_cast<long>(backoff * 1000)));
    backoff = std::min(5.0, backoff * 2);
    retry_timer.async_wait([self](const boost::system::error_code& ec) {
      if (ec) return;
      {
        std::lock_guard<std::mutex> lk(self->mu);
        if (self->closing) return;
        ++self->reconnects;
      }
      self->start_connect();
    });
  }
};

Client::Client(ClientOptions opts) : impl_(std::make_shared<Impl>(std::move(opts))) {}

Client::~Client() { close(); }

bool Client::connect(double timeout_s) {
  auto im = impl_;
  if (!im->thread.joinable()) im->thread = std::thread([im] { im->io.run(); });
  asio::post(im->io, [im] { im->start_connect(); });
  std::unique_lock<std::mutex> lk(im->mu);
  bool done = im->cv.wait_for(lk, std::chrono::duration<double>(timeout_s), [&] {
    return im->phase == Impl::Phase::kReady || im->phase == Impl::Phase::kFailed;
  });
  if (!done)
    im->err = "timed out connecting to " + im->opts.host + ":" + std::to_string(im->opts.port);
  return im->phase == Impl::Phase::kReady;
}

void Client::close() {
  auto im = impl_;
  {
    std::lock_guard<std::mutex> lk(im->mu);
    if (im->closing) return;
    im->closing = true;
    im->phase = Impl::Phase::kClosed;
    im->cv.notify_all();
  }
  asio::post(im->io, [im] {
    boost::system::error_code ig;
    im->hb_timer.cancel();
    im->retry_timer.cancel();
    im->sock.close(ig);
    if (im->tr) im->tr->close();
    im->work.reset();
  });
  if (im->thread.joinable()) {
    if (im->thread.get_id() == std::this_thread::get_id()) {
      im->thread.detach();
    } else {
      im->thread.join();
    }
  }
}

bool Client::connected() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->phase == Impl::Phase::kReady;
}

std::string Client::error() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->err;
}

wire::ServerInfo Client::server_info() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->info;
}

bool Client::is_controller() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->controller;
}

void Client::on_state(StateCallback cb) {
  std::lock_guard<std::mutex> lk(impl_->mu);
  impl_->callback = std::move(cb);
}

bool Client::latest_state(wire::StateFrame& out) const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  if (!impl_->have_state) return false;
  out = impl_->state;
  return true;
}

bool Client::wait_state(std::uint64_t after_cycle, wire::StateFrame& out, double timeout_s) {
  std::unique_lock<std::mutex> lk(impl_->mu);
  bool ok = impl_->cv.wait_for(lk, std::chrono::duration<double>(timeout_s), [&] {
    return (impl_->have_state && impl_->state.cycle() > after_cycle) ||
           impl_->phase == Impl::Phase::kFailed || impl_->phase == Impl::Phase::kClosed;
  });
  if (!ok || !impl_->have_state || impl_->state.cycle() <= after_cycle) return false;
  out = impl_->state;
  return true;
}

std::uint32_t Client::send_mode(wire::ModeKind mode) {
  return impl_->send(MsgType::kModeCommand, mode_command(mode));
}

std::uint32_t Client::send_targets(const JointVector& q, double expiry) {
  return impl_->send(MsgType::kJointTargets, joint_targets(q, expiry));
}

std::uint32_t Client::send_posture(const JointVector& q) {
  return impl_->send(MsgType::kPostureUpload, posture_upload(q));
}

std::uint32_t Client::send_gait(const std::string& gait_json) {
  return impl_->send(MsgType::kGaitUpload, gait_upload(gait_json));
}

std::uint32_t Client::send_servo_write(const wire::ServoWrite& w) {
  return impl_->send(MsgType::kServoWrite, w);
}

std::uint32_t Client::send_sim_control(const wire::SimControl& c) {
  return impl_->send(MsgType::kSimControl, c);
}

std::uint32_t Client::send_fault_recovery(int joint) {
  return impl_->send(MsgType::kFaultRecovery, fault_recovery(joint));
}

bool Client::wait_reply(std::uint32_t seq, double timeout_s, std::string* why) {
  if (seq == 0) {
    if (why) *why = "not connected";
    return false;
  }
  std::unique_lock<std::mutex> lk(impl_->mu);
  bool got = impl_->cv.wait_for(lk, std::chrono::duration<double>(timeout_s), [&] {
    return impl_->replies.count(seq) > 0 || impl_->phase == Impl::Phase::kFailed ||
           impl_->phase == Impl::Phase::kClosed;
  });
  auto it = impl_->replies.find(seq);
  if (!got || it == impl_->replies.end()) {
    if (why) *why = impl_->err.empty() ? "no reply" : impl_->err;
    return false;
  }
  if (why) *why = it->second.second;
  bool ok = it->second.first;
  impl_->replies.erase(it);
  return ok;
}

std::uint64_t Client::frames_received() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->received;
}

std::uint64_t Client::reconnects() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->reconnects;
}

}  // namespace bipedlab::net
