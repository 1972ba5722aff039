// frame: the wire protocol's framing (docs/protocol.md). A frame is a 16-byte header, all
// fields little-endian, then a protobuf payload of at most 64 KiB:
//   0 magic 'B' 'L' | 2 version | 3 type | 4 seq (u32) | 8 length (u32) | 12 crc32 (u32)
// The CRC-32 (IEEE) covers header bytes 0..11 and the payload.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace bipedlab::net {

constexpr std::uint8_t kMagic0 = 'B';
constexpr std::uint8_t kMagic1 = 'L';
constexpr std::uint8_t kProtocolVersion = 1;
constexpr std::size_t kHeaderSize = 16;
constexpr std::size_t kMaxPayload = 64 * 1024;

// the message a frame carries
enum class MsgType : std::uint8_t {
  kHello = 1,
  kServerInfo = 2,
  kAuthResponse = 3,
  kSubscribe = 4,
  kAck = 5,
  kError = 6,
  kHeartbeat = 7,
  kStateFrame = 8,
  kModeCommand = 9,
  kJointTargets = 10,
  kPostureUpload = 11,
  kGaitUpload = 12,
  kServoWrite = 13,
  kLockstepStep = 14,
  kSimControl = 15,
  kFaultRecovery = 16,
};
constexpr std::uint8_t kMaxMsgType = 16;
bool known_type(std::uint8_t t);
const char* type_name(MsgType t);

struct Frame {
  MsgType type = MsgType::kHeartbeat;
  std::uint32_t seq = 0;
  std::string payload;
};

// one frame's bytes; throws std::length_error if the payload exceeds kMaxPayload
std::string encode_frame(MsgType type, std::uint32_t seq, const std::string& payload);

enum class FrameError {
  kNone,
  kBadMagic,
  kBadVersion,
  kUnknownType,
  kTooLong,
  kBadCrc,
  kTruncated,  // the stream ended inside a frame
};
const char* frame_error_text(FrameError e);

// incremental decoder of a byte stream into frames; after an error it stays failed
class FrameDecoder {
 public:
  // append received bytes
  void feed(const void* data, std::size_t n);
  // the next complete frame: true and `out` filled; false when more bytes are needed or on
  // an error (then error() != kNone)
  bool next(Frame& out);
  // the stream ended: an incomplete frame in the buffer is kTruncated
  void finish();
  FrameError error() const { return error_; }
  std::size_t buffered() const { return buf_.size() - pos_; }

 private:
  std::string buf_;
  std::size_t pos_ = 0;
  FrameError error_ = FrameError::kNone;
};

// CRC-32 (IEEE 802.3, reflected, as zlib's), continued from `crc`
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);

// explicit little-endian stores and loads
void put_u32(std::uint8_t* p, std::uint32_t v);
std::uint32_t get_u32(const std::uint8_t* p);

}  // namespace bipedlab::net
