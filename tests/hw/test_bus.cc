// The Bus against the emulator on a pty: transactions, transport results classified apart
// from servo errors, the emulator's control table and broadcast rules.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "core/ax12.h"
#include "hw/bus.h"
#include "support.h"

using namespace bipedlab;
using namespace bipedlab::hw;

namespace {
// one emulated bus and a Bus on its pty (b.bus-> after open())
struct OneBus {
  BusEmulator emu;
  std::unique_ptr<Bus> bus;
  double margin_ms;
  explicit OneBus(std::vector<int> ids, double margin = 100.0)
      : emu([&] {
          EmulatorOptions o;
          o.ids = std::move(ids);
          return o;
        }()),
        margin_ms(margin) {}
  void open() {
    std::string err;
    ASSERT_TRUE(emu.start(&err)) << err;
    PortOptions p;
    p.device = emu.path();
    p.latency_margin_ms = margin_ms;
    bus = std::make_unique<Bus>(p);
    ASSERT_TRUE(bus->open(&err)) << err;
  }
};
}  // namespace

TEST(DxlBus, PingReadWriteAgainstTheEmulator) {
  OneBus b({1, 2, 3});
  b.open();
  std::uint8_t err = 0xFF;
  EXPECT_EQ(b.bus->ping(2, &err), Comm::kSuccess);
  EXPECT_EQ(err, 0);
  EXPECT_EQ(b.bus->ping(4, &err), Comm::kRxTimeout);  // nobody has ID 4
  Bytes d;
  ASSERT_EQ(b.bus->read(1, ax12::kModelNumber, 3, d, &err), Comm::kSuccess);
  EXPECT_EQ(word(d[0], d[1]), 12);  // AX-12
  EXPECT_EQ(d[2], 24);
  ASSERT_EQ(b.bus->read(1, ax12::kReturnDelay, 1, d, &err), Comm::kSuccess);
  EXPECT_EQ(d[0], 250);  // factory default
  EXPECT_EQ(b.bus->write(1, ax12::kReturnDelay, {2}, &err), Comm::kSuccess);
  EXPECT_EQ(b.emu.reg8(1, ax12::kReturnDelay), 2);
  // an address past the table: the servo's range error, a successful exchange
  EXPECT_EQ(b.bus->read(1, 45, 10, d, &err), Comm::kSuccess);
  EXPECT_EQ(err, ax12::kErrRange);
  EXPECT_TRUE(d.empty());
  auto st = b.bus->stats();
  EXPECT_EQ(st.timeouts, 1u);
  EXPECT_EQ(st.device_errors, 1u);
}

TEST(DxlBus, SyncWriteIsNotAnsweredAndReachesEveryServo) {
  OneBus b({1, 2, 3});
  b.open();
  const auto before = b.emu.stats().replies;
  ASSERT_EQ(
      b.bus->sync_write(ax12::kGoalPosition, 2, {{1, {lo(600), hi(600)}}, {3, {lo(400), hi(400)}}}),
      Comm::kSuccess);
  std::uint8_t err;
  EXPECT_EQ(b.bus->ping(kBroadcastId, &err), Comm::kRxTimeout);  // broadcast: never answered
  EXPECT_EQ(b.emu.stats().replies, before);
  EXPECT_EQ(b.emu.reg16(1, ax12::kGoalPosition), 600);
  EXPECT_EQ(b.emu.reg16(2, ax12::kGoalPosition), 512);
  EXPECT_EQ(b.emu.reg16(3, ax12::kGoalPosition), 400);
  EXPECT_EQ(b.emu.stats().sync_writes, 1u);
}

TEST(DxlBus, ServoMovesTowardItsGoal) {
  OneBus b({1});
  b.open();
  std::uint8_t err;
  ASSERT_EQ(b.bus->write(1, ax12::kGoalPosition, {lo(700), hi(700)}, &err), Comm::kSuccess);
  ASSERT_EQ(b.bus->write(1, ax12::kTorqueEnable, {1}, &err), Comm::kSuccess);
  Bytes d;
  int pos = 512;
  for (int i = 0; i < 60 && pos < 695; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(b.bus->read(1, ax12::kPresentPosition, 2, d, &err), Comm::kSuccess);
    pos = word(d[0], d[1]);
  }
  EXPECT_GE(pos, 695);
}

TEST(DxlBus, TransportResultsAreClassified) {
  OneBus b({1, 2, 3, 4}, 30.0);
  b.open();
  std::uint8_t err = 0;
  b.emu.set_silent(1, true);
  EXPECT_EQ(b.bus->ping(1, &err), Comm::kRxTimeout);
  b.emu.set_bad_checksum(2, 1);
  EXPECT_EQ(b.bus->ping(2, &err), Comm::kRxCorrupt);
  EXPECT_EQ(b.bus->ping(2, &err), Comm::kSuccess);  // only one bad reply was injected
  b.emu.set_truncate(3, 2);
  EXPECT_EQ(b.bus->ping(3, &err), Comm::kRxCorrupt);  // bytes came, the packet did not
  b.emu.set_truncate(3, 0);
  // a servo error is not a transport error
  b.emu.set_error_bits(4, ax12::kErrOverload);
  EXPECT_EQ(b.bus->ping(4, &err), Comm::kSuccess);
  EXPECT_EQ(err, ax12::kErrOverload);
  auto st = b.bus->stats();
  EXPECT_EQ(st.timeouts, 1u);
  EXPECT_EQ(st.checksum_errors, 2u);
  EXPECT_EQ(st.device_errors, 1u);
  // the pty closed: the port fails, then every send is a TX failure; nothing hangs
  b.emu.close_pty();
  const Comm c = b.bus->ping(4, &err);
  EXPECT_TRUE(c == Comm::kPortError || c == Comm::kTxFail || c == Comm::kRxTimeout) << comm_name(c);
  b.bus->ping(4, &err);
  EXPECT_TRUE(b.bus->dead());
  EXPECT_EQ(b.bus->ping(4, &err), Comm::kTxFail);
}

TEST(DxlBus, OverheatingShutsTheServoDown) {
  OneBus b({5});
  b.open();
  std::uint8_t err = 0;
  ASSERT_EQ(b.bus->write(5, ax12::kTorqueEnable, {1}, &err), Comm::kSuccess);
  b.emu.set_temperature(5, 80);  // above the 70 °C limit
  ASSERT_EQ(b.bus->ping(5, &err), Comm::kSuccess);
  EXPECT_EQ(err, ax12::kErrOverheating);
  EXPECT_EQ(b.emu.reg8(5, ax12::kTorqueEnable), 0);
  EXPECT_EQ(b.emu.reg16(5, ax12::kTorqueLimit), 0);
  b.emu.set_temperature(5, 40);
  ASSERT_EQ(b.bus->ping(5, &err), Comm::kSuccess);
  EXPECT_EQ(err, 0);
  EXPECT_EQ(b.emu.reg16(5, ax12::kTorqueLimit), 0);  // stays 0 until rewritten
  ASSERT_EQ(b.bus->write(5, ax12::kTorqueLimit, {lo(1023), hi(1023)}, &err), Comm::kSuccess);
  EXPECT_EQ(b.emu.reg16(5, ax12::kTorqueLimit), 1023);
}

TEST(DxlBus, DeadlinesFromByteTimeReturnDelayAndMargin) {
  PortOptions p;
  p.latency_margin_ms = 1.0;
  Bus bus(p);
  EXPECT_DOUBLE_EQ(bus.byte_time_us(), 10.0);  // 1 Mbps, 10 bits a byte
  bus.set_return_delay(2);
  // READ of 8: 8 + 14 bytes = 220 µs, + 4 µs return delay, + 1000 µs margin
  EXPECT_EQ(bus.reply_timeout(8, 8).count(), 1224);
  bus.set_return_delay(250);
  EXPECT_EQ(bus.reply_timeout(8, 8).count(), 1720);
  std::string err;
  PortOptions missing;
  missing.device = "/dev/does-not-exist-bipedlab";
  Bus nobus(missing);
  EXPECT_FALSE(nobus.open(&err));
  EXPECT_EQ(err, "/dev/does-not-exist-bipedlab: no such serial device");
}
