// protocol: Dynamixel Protocol 1.0 packets (docs/hardware.md, "Dynamixel Protocol 1.0") —
// instruction encoding, the checksum, status parsing with the error byte decoded. Pure functions
// on byte vectors, no I/O.
//
//   instruction  FF FF ID LEN INST P1..PN CHK     LEN = N + 2
//   status       FF FF ID LEN ERR  P1..PN CHK     CHK = low byte of ~(ID + LEN + INST|ERR + ΣP)
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace bipedlab::hw {

using Bytes = std::vector<std::uint8_t>;

constexpr std::uint8_t kBroadcastId = 0xFE;  // never answered
constexpr int kMaxId = 253;

enum Instruction : std::uint8_t {
  kPing = 0x01,
  kRead = 0x02,
  kWrite = 0x03,
  kRegWrite = 0x04,
  kAction = 0x05,
  kReset = 0x06,
  kSyncWrite = 0x83,
};

// what happened on the wire, kept apart from the servo's own error byte (as DynamixelSDK's
// COMM_SUCCESS / COMM_TX_FAIL / COMM_RX_TIMEOUT / COMM_RX_CORRUPT)
enum class Comm {
  kSuccess,    // a well-formed status packet from the addressed servo arrived
  kTxFail,     // the instruction could not be written (port closed, I/O error)
  kRxTimeout,  // no complete status packet before the deadline
  kRxCorrupt,  // bytes arrived but not a valid status (checksum, length, wrong ID)
  kPortError,  // the port is not open / failed while reading (EOF, hang-up)
};
const char* comm_name(Comm c);

// checksum over ID, LEN, INST/ERR and parameters: low byte of the complement of their sum
std::uint8_t checksum(const std::uint8_t* body, std::size_t n);

// instruction packets
Bytes make_instruction(std::uint8_t id, std::uint8_t inst, const Bytes& params);
Bytes make_ping(std::uint8_t id);
Bytes make_read(std::uint8_t id, std::uint8_t address, std::uint8_t length);
Bytes make_write(std::uint8_t id, std::uint8_t address, const Bytes& data);
// SYNC_WRITE to the broadcast ID: P1 = address, P2 = L, then per servo [ID, L bytes];
// LEN = (L + 1)·N + 4. Every entry must carry exactly `length` bytes.
Bytes make_sync_write(std::uint8_t address, std::uint8_t length,
                      const std::vector<std::pair<std::uint8_t, Bytes>>& entries);
// a status packet (the emulator's replies, tests)
Bytes make_status(std::uint8_t id, std::uint8_t error, const Bytes& params);

// 16-bit registers are little-endian
inline std::uint8_t lo(std::uint16_t v) { return static_cast<std::uint8_t>(v & 0xFF); }
inline std::uint8_t hi(std::uint16_t v) { return static_cast<std::uint8_t>(v >> 8); }
inline std::uint16_t word(std::uint8_t l, std::uint8_t h) {
  return static_cast<std::uint16_t>(l | (h << 8));
}

// a parsed packet (instruction or status share the layout; `code` is INST or ERR)
struct Packet {
  std::uint8_t id = 0;
  std::uint8_t code = 0;
  Bytes params;
};

// incremental parser of a byte stream into packets: resynchronises on FF FF, rejects a bad
// checksum (counted) and a length byte below 2
class PacketParser {
 public:
  enum class Status { kNeedMore, kPacket, kBadChecksum, kBadLength };
  // feed one byte; kPacket: `out` holds a complete packet; kBad*: a malformed packet was
  // dropped (the parser is ready for the next one)
  Status feed(std::uint8_t b, Packet& out);
  void reset();
  // bytes of the packet under way (0: waiting for the header)
  std::size_t pending() const { return buf_.size(); }

 private:
  Bytes buf_;
};

// the error byte decoded: names of the set bits ("input voltage", "overheating", ...) joined
// by ", "; "" for 0
std::string error_text(std::uint8_t error);
// the name of one error bit (0..6), e.g. "overload"
const char* error_bit_name(int bit);

// bytes on the wire of each packet kind (timing budgets): header 2 + ID + LEN + INST + P + CHK
constexpr std::size_t instruction_bytes(std::size_t nparams) { return 6 + nparams; }
constexpr std::size_t status_bytes(std::size_t nparams) { return 6 + nparams; }
constexpr std::size_t sync_write_bytes(std::size_t length, std::size_t servos) {
  return instruction_bytes(2 + (length + 1) * servos);
}

}  // namespace bipedlab::hw
