#include "net/lockstep_client.h"

#include <array>
#include <boost/asio.hpp>
#include <map>
#include <utility>

#include "net/auth.h"
#include "net/command_messages.h"
#include "net/frame.h"
#include "net/tls.h"
#include "net/transport.h"

namespace bipedlab::net {

namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

// the time point `seconds` from now
Clock::time_point deadline_in(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

}  // namespace

struct LockstepClient::Impl {
  asio::io_context io;
  std::unique_ptr<asio::ssl::context> tls;
  std::shared_ptr<Transport> tr;  // the connection (plain or TLS); null before connect()
  FrameDecoder dec;
  std::array<char, 65536> buf{};
  std::uint32_t seq = 0;
  std::string pending;  // frames to send with the next step
  std::map<std::uint32_t, std::pair<bool, std::string>> replies;
  bool lost = false;  // the server closed the connection

  std::string frame(MsgType t, const google::protobuf::MessageLite& m) {
    return encode_frame(t, ++seq, m.SerializeAsString());
  }
  // a command for the next step; its sequence number
  std::uint32_t queue(MsgType t, const google::protobuf::MessageLite& m) {
    pending += frame(t, m);
    return seq;
  }

  // the next frame, blocking up to the deadline
  bool next(Frame& f, Clock::time_point deadline, std::string& err) {
    while (!dec.next(f)) {
      if (dec.error() != FrameError::kNone) {
        err = std::string("bad frame from the server: ") + frame_error_text(dec.error());
        return false;
      }
      if (Clock::now() > deadline) {
        err = "timed out waiting for the server";
        return false;
      }
      boost::system::error_code ec;
      std::size_t n = tr->read_some(asio::buffer(buf), ec);
      if (ec) {
        err = "connection closed: " + ec.message();
        lost = true;
        return false;
      }
      dec.feed(buf.data(), n);
    }
    return true;
  }

  // the next frame must be `want`; an Error or another type fails with its text
  bool expect(MsgType want, Frame& f, Clock::time_point deadline, std::string& err) {
    if (!next(f, deadline, err)) return false;
    if (f.type == MsgType::kError) {
      wire::Error e;
      e.ParseFromString(f.payload);
      err = "server: " + e.text();
      return false;
    }
    if (f.type != want) {
      err = std::string("expected ") + type_name(want) + ", got " + type_name(f.type);
      return false;
    }
    return true;
  }

  // the TCP connection, without Nagle's delay, and its TLS handshake unless it is plain
  bool open(const ClientOptions& o, std::string& err) {
    boost::system::error_code ec;
    tcp::resolver res(io);
    tcp::socket sock(io);
    auto eps = res.resolve(o.host, std::to_string(o.port), ec);
    if (!ec) asio::connect(sock, eps, ec);
    const std::string where = o.host + ":" + std::to_string(o.port);
    if (ec) {
      err = "cannot connect to " + where + ": " + ec.message();
      return false;
    }
    sock.set_option(tcp::no_delay(true), ec);
    const bool secure =
        o.tls == TlsMode::kOn ||
        (o.tls == TlsMode::kAuto && !sock.remote_endpoint(ec).address().is_loopback());
    if (secure && !tls) tls = std::make_unique<asio::ssl::context>(make_tls_context(o.key, false));
    tr = make_transport(std::move(sock), secure ? tls.get() : nullptr, false);
    tr->start(ec);
    if (ec) {
      err = "TLS handshake with " + where + " failed (wrong key?): " + ec.message();
      tr->close();
      return false;
    }
    lost = false;
    return true;
  }

  // Hello → ServerInfo; false with err ("" when the reason is unknown)
  bool hello(const ClientOptions& o, wire::ServerInfo& info, Clock::time_point deadline,
             std::string& err) {
    wire::Hello h;
    h.set_protocol_version(kProtocolVersion);
    h.set_client_name(o.name);
    boost::system::error_code ec;
    tr->write(asio::buffer(frame(MsgType::kHello, h)), ec);
    Frame f;
    return !ec && expect(MsgType::kServerInfo, f, deadline, err) && info.ParseFromString(f.payload);
  }

  // AuthResponse and Subscribe (controller, no stream) in one write, then their two Acks
  bool join(const ClientOptions& o, const wire::ServerInfo& info, Clock::time_point deadline,
            std::string& err) {
    wire::AuthResponse r;
    r.set_hmac(auth_hmac(o.key, info.nonce(), info.session_id()));
    wire::Subscribe s;
    s.set_role(wire::ROLE_CONTROLLER);
    s.set_force(o.force);
    s.set_ground_truth(o.ground_truth);
    s.set_state_stream(false);
    // one after the other: the numbers must increase in the order sent
    std::string out = frame(MsgType::kAuthResponse, r);
    out += frame(MsgType::kSubscribe, s);
    boost::system::error_code ec;
    tr->write(asio::buffer(out), ec);
    Frame f;
    return !ec && expect(MsgType::kAck, f, deadline, err) &&
           expect(MsgType::kAck, f, deadline, err);
  }

  // the queued commands, a heartbeat (if any) and the step, in one buffer
  std::string step_bytes(const JointVector* targets, double expiry, bool heartbeat) {
    // a heartbeat keeps the watchdog content in steps without targets
    std::string bytes = std::move(pending);
    pending.clear();
    if (heartbeat) bytes += frame(MsgType::kHeartbeat, wire::Heartbeat{});
    bytes += frame(MsgType::kLockstepStep, lockstep_step(targets, expiry));
    return bytes;
  }

  // read up to the StateFrame that follows step `step_seq`, collecting replies on the way
  bool await_step(std::uint32_t step_seq, wire::StateFrame& out, Clock::time_point deadline,
                  std::string& err) {
    Frame f;
    while (next(f, deadline, err)) {
      if (f.type == MsgType::kAck) {
        wire::Ack a;
        a.ParseFromString(f.payload);
        replies[a.ack_seq()] = {true, a.text()};
      } else if (f.type == MsgType::kError) {
        wire::Error e;
        e.ParseFromString(f.payload);
        replies[e.ack_seq()] = {false, e.text()};
        if (e.ack_seq() == step_seq || e.closing()) {
          lost = lost || e.closing();
          err = "server: " + e.text();
          return false;
        }
      } else if (f.type == MsgType::kStateFrame) {
        if (!out.ParseFromString(f.payload)) {
          err = "a StateFrame does not parse";
          return false;
        }
        if (out.last_command_seq() >= step_seq) return true;
      }
    }
    return false;
  }
};

LockstepClient::LockstepClient(ClientOptions opts) : impl_(new Impl), opts_(std::move(opts)) {}

LockstepClient::~LockstepClient() { close(); }

void LockstepClient::close() {
  if (impl_->tr) impl_->tr->close();
}

bool LockstepClient::connected() const { return impl_->tr && impl_->tr->is_open() && !impl_->lost; }

bool LockstepClient::connect(double timeout_s) {
  const auto deadline = deadline_in(timeout_s);
  if (!impl_->open(opts_, error_)) return false;
  auto fail = [&](const std::string& why) {
    error_ = why;
    close();
    return false;
  };
  if (!impl_->hello(opts_, info_, deadline, error_))
    return fail(error_.empty() ? "handshake failed" : error_);
  if (!info_.lockstep()) return fail("the resident does not run in lockstep (--lockstep)");
  if (!impl_->join(opts_, info_, deadline, error_)) return fail(error_);
  return true;
}

std::uint32_t LockstepClient::send_mode(wire::ModeKind mode) {
  return impl_->queue(MsgType::kModeCommand, mode_command(mode));
}

std::uint32_t LockstepClient::send_posture(const JointVector& q) {
  return impl_->queue(MsgType::kPostureUpload, posture_upload(q));
}

std::uint32_t LockstepClient::send_gait(const std::string& gait_json) {
  return impl_->queue(MsgType::kGaitUpload, gait_upload(gait_json));
}

std::uint32_t LockstepClient::send_servo_write(const wire::ServoWrite& w) {
  return impl_->queue(MsgType::kServoWrite, w);
}

std::uint32_t LockstepClient::send_sim_control(const wire::SimControl& c) {
  return impl_->queue(MsgType::kSimControl, c);
}

std::uint32_t LockstepClient::send_fault_recovery(int joint) {
  return impl_->queue(MsgType::kFaultRecovery, fault_recovery(joint));
}

bool LockstepClient::step(const JointVector* targets, double expiry, wire::StateFrame& out,
                          double timeout_s) {
  Impl& im = *impl_;
  // all in one write: one round trip per control step
  const std::string bytes = im.step_bytes(targets, expiry, opts_.heartbeat_s > 0);
  const std::uint32_t step_seq = im.seq;
  boost::system::error_code ec;
  if (!im.tr) {
    error_ = "not connected";
    return false;
  }
  im.tr->write(asio::buffer(bytes), ec);
  if (ec) {
    error_ = "send failed: " + ec.message();
    im.lost = true;
    return false;
  }
  return im.await_step(step_seq, out, deadline_in(timeout_s), error_);
}

bool LockstepClient::reply(std::uint32_t seq, std::string* why) const {
  auto it = impl_->replies.find(seq);
  if (it == impl_->replies.end()) {
    if (why) *why = "no reply yet";
    return false;
  }
  if (why) *why = it->second.second;
  return it->second.first;
}

}  // namespace bipedlab::net
