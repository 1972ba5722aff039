// Dynamixel Protocol 1.0 encodings byte by byte (docs/hardware.md, "Dynamixel Protocol 1.0"),
// status parsing with every error bit, and the transport results kept apart from the servo's
// error byte.
#include <gtest/gtest.h>

#include "core/ax12.h"
#include "hw/protocol.h"

using namespace bipedlab;
using namespace bipedlab::hw;

TEST(DxlProtocol, ChecksumOfTheEManualExample) {
  // e-Manual: WRITE to ID 1, address 0x0C (12), value 0x64 → FF FF 01 05 03 0C 64 AA DC
  const Bytes p = make_instruction(1, kWrite, {0x0C, 0x64, 0xAA});
  EXPECT_EQ(p, (Bytes{0xFF, 0xFF, 0x01, 0x05, 0x03, 0x0C, 0x64, 0xAA, 0xDC}));
  const std::uint8_t body[] = {0x01, 0x05, 0x03, 0x0C, 0x64, 0xAA};
  EXPECT_EQ(checksum(body, sizeof body), 0xDC);
  EXPECT_EQ(make_write(1, 0x0C, {0x64, 0xAA}), p);
}

TEST(DxlProtocol, PingAndReadEncodings) {
  // PING ID 1: FF FF 01 02 01 FB (~(1+2+1) = 0xFB)
  EXPECT_EQ(make_ping(1), (Bytes{0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB}));
  // READ ID 7, address 36, 8 bytes: LEN 4; CHK = ~(7+4+2+36+8) = ~57 = 0xC6
  EXPECT_EQ(make_read(7, 36, 8), (Bytes{0xFF, 0xFF, 0x07, 0x04, 0x02, 0x24, 0x08, 0xC6}));
  EXPECT_EQ(make_read(7, 36, 8).size(), instruction_bytes(2));
}

TEST(DxlProtocol, SyncWriteEncoding) {
  // goal position (30) + moving speed (32), L = 4, to IDs 1 and 2 (the e-Manual's layout)
  const Bytes p =
      make_sync_write(30, 4, {{1, {0x10, 0x00, 0x50, 0x01}}, {2, {0x20, 0x02, 0x60, 0x03}}});
  const Bytes want_body = {0xFE, 0x0E, 0x83, 0x1E, 0x04, 0x01, 0x10, 0x00,
                           0x50, 0x01, 0x02, 0x20, 0x02, 0x60, 0x03};
  ASSERT_EQ(p.size(), 2 + want_body.size() + 1);
  EXPECT_EQ(p[0], 0xFF);
  EXPECT_EQ(p[1], 0xFF);
  for (std::size_t i = 0; i < want_body.size(); ++i) EXPECT_EQ(p[2 + i], want_body[i]) << i;
  // LEN = (L + 1)·N + 4 = 5·2 + 4 = 14
  EXPECT_EQ(p[3], (4 + 1) * 2 + 4);
  EXPECT_EQ(p.back(), checksum(want_body.data(), want_body.size()));
  // docs/hardware.md, "Dynamixel Protocol 1.0": 4 bytes to 9 servos ≈ 53 bytes
  EXPECT_EQ(sync_write_bytes(4, 9), 53u);
  std::vector<std::pair<std::uint8_t, Bytes>> nine;
  for (std::uint8_t id = 1; id <= 9; ++id) nine.push_back({id, {0, 2, 0, 0}});
  EXPECT_EQ(make_sync_write(30, 4, nine).size(), 53u);
  EXPECT_THROW(make_sync_write(30, 2, {{1, {1, 2, 3}}}), std::invalid_argument);
}

TEST(DxlProtocol, StatusParsingWithEveryErrorBit) {
  for (int bit = 0; bit < 7; ++bit) {
    const auto err = static_cast<std::uint8_t>(1u << bit);
    const Bytes st = make_status(5, err, {0x00, 0x02});
    PacketParser parser;
    Packet p;
    PacketParser::Status s = PacketParser::Status::kNeedMore;
    for (std::uint8_t b : st) s = parser.feed(b, p);
    ASSERT_EQ(s, PacketParser::Status::kPacket);
    EXPECT_EQ(p.id, 5);
    EXPECT_EQ(p.code, err);
    EXPECT_EQ(p.params, (Bytes{0x00, 0x02}));
    EXPECT_EQ(error_text(err), error_bit_name(bit));
  }
  EXPECT_EQ(error_text(ax12::kErrOverheating | ax12::kErrOverload), "overheating, overload");
  EXPECT_EQ(error_text(0), "");
  EXPECT_STREQ(error_bit_name(0), "input voltage");
  EXPECT_STREQ(error_bit_name(6), "instruction");
}

TEST(DxlProtocol, ParserRejectsBadChecksumAndLengthAndResyncs) {
  PacketParser parser;
  Packet p;
  Bytes bad = make_status(3, 0, {1, 2});
  bad.back() ^= 0xFF;
  PacketParser::Status s = PacketParser::Status::kNeedMore;
  for (std::uint8_t b : bad) s = parser.feed(b, p);
  EXPECT_EQ(s, PacketParser::Status::kBadChecksum);
  // a length byte below 2 cannot be a packet
  EXPECT_EQ(parser.feed(0xFF, p), PacketParser::Status::kNeedMore);
  EXPECT_EQ(parser.feed(0xFF, p), PacketParser::Status::kNeedMore);
  EXPECT_EQ(parser.feed(0x03, p), PacketParser::Status::kNeedMore);
  EXPECT_EQ(parser.feed(0x01, p), PacketParser::Status::kBadLength);
  // noise, an extra FF, then a good packet
  Bytes stream = {0x12, 0x34, 0xFF};
  const Bytes good = make_status(9, ax12::kErrRange, {});
  stream.insert(stream.end(), good.begin(), good.end());
  s = PacketParser::Status::kNeedMore;
  for (std::uint8_t b : stream) s = parser.feed(b, p);
  ASSERT_EQ(s, PacketParser::Status::kPacket);
  EXPECT_EQ(p.id, 9);
  EXPECT_EQ(p.code, ax12::kErrRange);
}

TEST(DxlProtocol, TransportResultsAreNotServoErrors) {
  EXPECT_STREQ(comm_name(Comm::kSuccess), "success");
  EXPECT_STREQ(comm_name(Comm::kTxFail), "tx fail");
  EXPECT_STREQ(comm_name(Comm::kRxTimeout), "rx timeout");
  EXPECT_STREQ(comm_name(Comm::kRxCorrupt), "rx corrupt");
  EXPECT_STREQ(comm_name(Comm::kPortError), "port error");
  // a status carrying the checksum error bit is a successful exchange with a servo error
  const Bytes st = make_status(1, ax12::kErrChecksum, {});
  PacketParser parser;
  Packet p;
  PacketParser::Status s = PacketParser::Status::kNeedMore;
  for (std::uint8_t b : st) s = parser.feed(b, p);
  EXPECT_EQ(s, PacketParser::Status::kPacket);
  EXPECT_EQ(p.code, ax12::kErrChecksum);
}
