#include "hw/protocol.h"

#include <stdexcept>

namespace bipedlab::hw {

const char* comm_name(Comm c) {
  switch (c) {
    case Comm::kSuccess:
      return "success";
    case Comm::kTxFail:
      return "tx fail";
    case Comm::kRxTimeout:
      return "rx timeout";
    case Comm::kRxCorrupt:
      return "rx corrupt";
    case Comm::kPortError:
      return "port error";
  }
  return "?";
}

std::uint8_t checksum(const std::uint8_t* body, std::size_t n) {
  unsigned sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += body[i];
  return static_cast<std::uint8_t>(~sum & 0xFFu);
}

namespace {
Bytes frame(std::uint8_t id, std::uint8_t code, const Bytes& params) {
  if (params.size() > 250) throw std::invalid_argument("dynamixel packet: too many parameters");
  Bytes p;
  p.reserve(params.size() + 6);
  p.push_back(0xFF);
  p.push_back(0xFF);
  p.push_back(id);
  p.push_back(static_cast<std::uint8_t>(params.size() + 2));  // LEN = N + 2
  p.push_back(code);
  p.insert(p.end(), params.begin(), params.end());
  p.push_back(checksum(p.data() + 2, p.size() - 2));
  return p;
}
}  // namespace

Bytes make_instruction(std::uint8_t id, std::uint8_t inst, const Bytes& params) {
  return frame(id, inst, params);
}
Bytes make_ping(std::uint8_t id) { return frame(id, kPing, {}); }
Bytes make_read(std::uint8_t id, std::uint8_t address, std::uint8_t length) {
  return frame(id, kRead, {address, length});
}
Bytes make_write(std::uint8_t id, std::uint8_t address, const Bytes& data) {
  Bytes p{address};
  p.insert(p.end(), data.begin(), data.end());
  return frame(id, kWrite, p);
}
Bytes make_sync_write(std::uint8_t address, std::uint8_t length,
                      const std::vector<std::pair<std::uint8_t, Bytes>>& entries) {
  Bytes p{address, length};
  for (const auto& [id, data] : entries) {
    if (data.size() != length)
      throw std::invalid_argument("sync write: an entry's data length differs from L");
    p.push_back(id);
    p.insert(p.end(), data.begin(), data.end());
  }
  return frame(kBroadcastId, kSyncWrite, p);
}
Bytes make_status(std::uint8_t id, std::uint8_t error, const Bytes& params) {
  return frame(id, error, params);
}

void PacketParser::reset() { buf_.clear(); }

PacketParser::Status PacketParser::feed(std::uint8_t b, Packet& out) {
  // header: two 0xFF; a third 0xFF keeps the parser in sync (the ID is never 0xFF)
  if (buf_.size() < 2) {
    if (b == 0xFF)
      buf_.push_back(b);
    else
      buf_.clear();
    return Status::kNeedMore;
  }
  if (buf_.size() == 2) {
    if (b == 0xFF) return Status::kNeedMore;
    buf_.push_back(b);  // ID
    return Status::kNeedMore;
  }
  if (buf_.size() == 3) {
    if (b < 2) {
      buf_.clear();
      return Status::kBadLength;
    }
    buf_.push_back(b);  // LEN
    return Status::kNeedMore;
  }
  buf_.push_back(b);
  const std::size_t len = buf_[3];
  if (buf_.size() < 4 + len) return Status::kNeedMore;
  // complete: FF FF ID LEN CODE P.. CHK
  const std::uint8_t want = checksum(buf_.data() + 2, buf_.size() - 3);
  if (want != buf_.back()) {
    buf_.clear();
    return Status::kBadChecksum;
  }
  out.id = buf_[2];
  out.code = buf_[4];
  out.params.assign(buf_.begin() + 5, buf_.end() - 1);
  buf_.clear();
  return Status::kPacket;
}

const char* error_bit_name(int bit) {
  static const char* names[] = {"input voltage", "angle limit", "overheating", "range",
                                "checksum",      "overload",    "instruction"};
  if (bit < 0 || bit > 6) return "reserved";
  return names[bit];
}

std::string error_text(std::uint8_t error) {
  std::string s;
  for (int b = 0; b < 8; ++b) {
    if (!(error & (1u << b))) continue;
    if (!s.empty()) s += ", ";
    s += error_bit_name(b);
  }
  return s;
}

}  // namespace bipedlab::hw
