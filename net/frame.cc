#include "net/frame.h"

#include <array>
#include <stdexcept>

namespace bipedlab::net {

namespace {
std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
const std::array<std::uint32_t, 256> kCrcTable = make_crc_table();
}  // namespace

std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = kCrcTable[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

void put_u32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
  p[2] = static_cast<std::uint8_t>(v >> 16);
  p[3] = static_cast<std::uint8_t>(v >> 24);
}

std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

bool known_type(std::uint8_t t) { return t >= 1 && t <= kMaxMsgType; }

const char* type_name(MsgType t) {
  switch (t) {
    case MsgType::kHello:
      return "Hello";
    case MsgType::kServerInfo:
      return "ServerInfo";
    case MsgType::kAuthResponse:
      return "AuthResponse";
    case MsgType::kSubscribe:
      return "Subscribe";
    case MsgType::kAck:
      return "Ack";
    case MsgType::kError:
      return "Error";
    case MsgType::kHeartbeat:
      return "Heartbeat";
    case MsgType::kStateFrame:
      return "StateFrame";
    case MsgType::kModeCommand:
      return "ModeCommand";
    case MsgType::kJointTargets:
      return "JointTargets";
    case MsgType::kPostureUpload:
      return "PostureUpload";
    case MsgType::kGaitUpload:
      return "GaitUpload";
    case MsgType::kServoWrite:
      return "ServoWrite";
    case MsgType::kLockstepStep:
      return "LockstepStep";
    case MsgType::kSimControl:
      return "SimControl";
    case MsgType::kFaultRecovery:
      return "FaultRecovery";
  }
  return "?";
}

const char* frame_error_text(FrameError e) {
  switch (e) {
    case FrameError::kNone:
      return "no error";
    case FrameError::kBadMagic:
      return "bad magic";
    case FrameError::kBadVersion:
      return "unsupported protocol version";
    case FrameError::kUnknownType:
      return "unknown message type";
    case FrameError::kTooLong:
      return "payload length over 64 KiB";
    case FrameError::kBadCrc:
      return "CRC mismatch";
    case FrameError::kTruncated:
      return "truncated frame";
  }
  return "?";
}

std::string encode_frame(MsgType type, std::uint32_t seq, const std::string& payload) {
  if (payload.size() > kMaxPayload) throw std::length_error("frame payload over 64 KiB");
  std::string out(kHeaderSize + payload.size(), '\0');
  auto* h = reinterpret_cast<std::uint8_t*>(out.data());
  h[0] = kMagic0;
  h[1] = kMagic1;
  h[2] = kProtocolVersion;
  h[3] = static_cast<std::uint8_t>(type);
  put_u32(h + 4, seq);
  put_u32(h + 8, static_cast<std::uint32_t>(payload.size()));
  std::uint32_t crc = crc32(h, 12);
  crc = crc32(payload.data(), payload.size(), crc);
  put_u32(h + 12, crc);
  out.replace(kHeaderSize, payload.size(), payload);
  return out;
}

void FrameDecoder::feed(const void* data, std::size_t n) {
  if (error_ != FrameError::kNone) return;
  // compact the consumed prefix before it grows large
  if (pos_ > 0 && pos_ >= buf_.size() / 2) {
    buf_.erase(0, pos_);
    pos_ = 0;
  }
  buf_.append(static_cast<const char*>(data), n);
}

bool FrameDecoder::next(Frame& out) {
  if (error_ != FrameError::kNone) return false;
  const std::size_t avail = buf_.size() - pos_;
  const auto* h = reinterpret_cast<const std::uint8_t*>(buf_.data() + pos_);
  // reject a bad header as early as its bytes arrive
  if (avail >= 1 && h[0] != kMagic0) return (error_ = FrameError::kBadMagic), false;
  if (avail >= 2 && h[1] != kMagic1) return (error_ = FrameError::kBadMagic), false;
  if (avail >= 3 && h[2] != kProtocolVersion) return (error_ = FrameError::kBadVersion), false;
  if (avail >= 4 && !known_type(h[3])) return (error_ = FrameError::kUnknownType), false;
  if (avail < kHeaderSize) return false;
  const std::uint32_t len = get_u32(h + 8);
  if (len > kMaxPayload) return (error_ = FrameError::kTooLong), false;
  if (avail < kHeaderSize + len) return false;
  std::uint32_t crc = crc32(h, 12);
  crc = crc32(h + kHeaderSize, len, crc);
  if (crc != get_u32(h + 12)) return (error_ = FrameError::kBadCrc), false;
  out.type = static_cast<MsgType>(h[3]);
  out.seq = get_u32(h + 4);
  out.payload.assign(reinterpret_cast<const char*>(h + kHeaderSize), len);
  pos_ += kHeaderSize + len;
  return true;
}

void FrameDecoder::finish() {
  if (error_ == FrameError::kNone && buffered() > 0) error_ = FrameError::kTruncated;
}

}  // namespace bipedlab::net
