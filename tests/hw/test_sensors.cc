// The ADIS16360 on raw spidev without a device: the register decoding and scaling (14-bit two's
// complement, ND/EA flags, 0.05 °/s and 3.333 mg per LSB; docs/hardware.md, "ADIS16360"), the burst
// read and the pipelined register reads byte by byte, through an injected SPI transfer that
// answers as the datasheet's SPI protocol does; the device errors (missing, not an SPI device,
// wrong product).
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/config.h"
#include "hw/hw_config.h"
#include "hw/sensors.h"
#include "support.h"

using namespace bipedlab;
using namespace bipedlab::hw;
namespace adis = bipedlab::hw::adis16360;

namespace {
constexpr double kPi = 3.14159265358979323846;

// the SPI side of an ADIS16360: 16-bit registers; a word asks for a register and the next word
// (its own chip select) returns it; a GLOB_CMD read followed by more words in the same chip
// select is a burst read of the 11 output words
struct FakeAdis {
  std::map<std::uint8_t, std::uint16_t> reg;
  std::uint8_t pending = adis::kFlashCnt;       // the register asked for by the last word
  std::vector<std::vector<std::uint8_t>> seen;  // every segment's transmitted bytes
  int messages = 0;

  FakeAdis() { reg[adis::kProductId] = adis::kProductIdValue; }
  std::uint16_t get(std::uint8_t a) const {
    auto it = reg.find(a);
    return it == reg.end() ? 0 : it->second;
  }
  static void put(std::vector<std::uint8_t>& rx, std::size_t at, std::uint16_t v) {
    rx[at] = static_cast<std::uint8_t>(v >> 8);  // MSB first
    rx[at + 1] = static_cast<std::uint8_t>(v & 0xFF);
  }
  SpiTransfer transfer() {
    return [this](const std::vector<std::vector<std::uint8_t>>& tx,
                  std::vector<std::vector<std::uint8_t>>& rx, std::string*) {
      ++messages;
      for (std::size_t i = 0; i < tx.size(); ++i) {
        seen.push_back(tx[i]);
        EXPECT_EQ(tx[i].size() % 2, 0u) << "16-bit words only";
        put(rx[i], 0, get(pending));
        const std::uint8_t a = tx[i][0];
        EXPECT_EQ(a & 0x80, 0) << "only reads are sent";
        if (a == adis::kGlobCmd && tx[i].size() > 2) {
          // the burst: supply, gyro, accel, temperatures, aux ADC
          const std::uint8_t order[adis::kBurstWords] = {0x02, 0x04, 0x06, 0x08, 0x0A, 0x0C,
                                                         0x0E, 0x10, 0x12, 0x14, 0x16};
          for (std::size_t w = 0; w < adis::kBurstWords && 2 + 2 * w < tx[i].size(); ++w)
            put(rx[i], 2 + 2 * w, get(order[w]));
          pending = adis::kFlashCnt;
        } else {
          EXPECT_EQ(tx[i].size(), 2u) << "one word per chip select outside a burst";
          pending = a;
        }
      }
      return true;
    };
  }
  // 14-bit two's complement with the ND flag (and EA when asked)
  static std::uint16_t out14(int v, bool alarm = false) {
    return static_cast<std::uint16_t>((v & 0x3FFF) | adis::kNewData |
                                      (alarm ? adis::kErrorAlarm : 0));
  }
  void set_motion(const std::array<int, 3>& g, const std::array<int, 3>& a, bool alarm = false) {
    reg[adis::kSupplyOut] = static_cast<std::uint16_t>(adis::kNewData | 2068);  // 5.0 V
    for (std::uint8_t k = 0; k < 3; ++k) {
      reg[static_cast<std::uint8_t>(adis::kXGyroOut + 2 * k)] = out14(g[k], alarm && k == 1);
      reg[static_cast<std::uint8_t>(adis::kXAcclOut + 2 * k)] = out14(a[k]);
      reg[static_cast<std::uint8_t>(adis::kXTempOut + 2 * k)] = 0x8000;
    }
  }
};

ImuConfig spidev_config(bool burst) {
  ImuConfig c;
  c.type = "spidev";
  c.device = "/dev/spidev0.0";
  c.burst = burst;
  return c;
}
}  // namespace

TEST(Adis16360, FourteenBitTwosComplementAndFlags) {
  EXPECT_EQ(adis::decode14(0x0000), 0);
  EXPECT_EQ(adis::decode14(0x0001), 1);
  EXPECT_EQ(adis::decode14(0x1FFF), 8191);
  EXPECT_EQ(adis::decode14(0x2000), -8192);
  EXPECT_EQ(adis::decode14(0x3FFF), -1);
  EXPECT_EQ(adis::decode14(0x3F9C), -100);
  // ND (bit 15) and EA (bit 14) are flags, never part of the value
  EXPECT_EQ(adis::decode14(0x8001), 1);
  EXPECT_EQ(adis::decode14(0xC000 | 0x3FFF), -1);
  EXPECT_EQ(adis::decode14(0x4000 | 0x2000), -8192);
  EXPECT_EQ(adis::decode12(0x8000 | 2068), 2068);
  // every bit 1 (MISO floating high) or 0 is nobody's answer
  std::uint16_t ones[7], zeros[7] = {};
  for (auto& w : ones) w = 0xFFFF;
  adis::Sample s;
  std::string why;
  EXPECT_FALSE(adis::decode_sample(ones, s, &why));
  EXPECT_NE(why.find("every bit reads 1"), std::string::npos) << why;
  EXPECT_FALSE(adis::decode_sample(zeros, s, &why));
  EXPECT_NE(why.find("every bit reads 0"), std::string::npos) << why;
}

TEST(Adis16360, BurstReadDecodesAndScales) {
  FakeAdis dev;
  dev.set_motion({100, -100, -8192}, {8191, -300, 300});
  SpidevImu imu(spidev_config(true), dev.transfer());
  std::string err;
  ASSERT_TRUE(imu.open(&err)) << err;
  EXPECT_EQ(imu.product_id(), 16360);
  // open: PRODUCT_ID asked for, then one more word to collect it (each its own chip select)
  ASSERT_EQ(dev.seen.size(), 2u);
  EXPECT_EQ(dev.seen[0], (std::vector<std::uint8_t>{0x56, 0x00}));
  dev.seen.clear();
  Eigen::Vector3d g, a;
  ASSERT_TRUE(imu.read(g, a, &err)) << err;
  // one chip select: GLOB_CMD (0x3E00), then 11 words clocked out
  ASSERT_EQ(dev.seen.size(), 1u);
  EXPECT_EQ(dev.seen[0].size(), 24u);
  EXPECT_EQ(dev.seen[0][0], 0x3E);
  EXPECT_EQ(dev.seen[0][1], 0x00);
  const double lsb_g = 0.05 * kPi / 180.0;  // 0.05 °/s per LSB (docs/hardware.md, "ADIS16360")
  const double lsb_a = 3.333e-3 * 9.80665;  // 3.333 mg per LSB
  EXPECT_NEAR(g.x(), 100 * lsb_g, 1e-12);
  EXPECT_NEAR(g.y(), -100 * lsb_g, 1e-12);
  EXPECT_NEAR(g.z(), -8192 * lsb_g, 1e-12);  // -409.6 °/s: the 14-bit minimum
  EXPECT_NEAR(a.x(), 8191 * lsb_a, 1e-12);
  EXPECT_NEAR(a.y(), -300 * lsb_a, 1e-12);
  EXPECT_NEAR(a.z(), 300 * lsb_a, 1e-12);  // ≈ 1 g
  EXPECT_NEAR(a.z(), 9.81, 0.01);
  EXPECT_NEAR(imu.sample().supply_v, 2068 * 2.418e-3, 1e-12);
  EXPECT_TRUE(imu.sample().new_data);
  EXPECT_EQ(imu.alarms(), 0u);
  // EA on a word: the data are used, the alarm counted
  dev.set_motion({1, 2, 3}, {4, 5, 6}, true);
  ASSERT_TRUE(imu.read(g, a, &err)) << err;
  EXPECT_NEAR(g.y(), 2 * lsb_g, 1e-12);
  EXPECT_EQ(imu.alarms(), 1u);
}

TEST(Adis16360, RegisterReadsArePipelinedOneWordPerChipSelect) {
  FakeAdis dev;
  dev.set_motion({-1, 0, 42}, {-8192, 1, 299});
  ImuConfig cfg = spidev_config(false);
  // the head frame: x = -device y, y = device x, z = device z
  cfg.axis_map = {1, 0, 2};
  cfg.axis_sign = {-1.0, 1.0, 1.0};
  SpidevImu imu(cfg, dev.transfer());
  std::string err;
  ASSERT_TRUE(imu.open(&err)) << err;
  dev.seen.clear();
  Eigen::Vector3d g, a;
  ASSERT_TRUE(imu.read(g, a, &err)) << err;
  // supply, gyro x y z, accel x y z asked in order, then one word collects the last answer
  const std::vector<std::uint8_t> asked = {0x02, 0x04, 0x06, 0x08, 0x0A, 0x0C, 0x0E};
  ASSERT_EQ(dev.seen.size(), asked.size() + 1);
  for (std::size_t i = 0; i < asked.size(); ++i) {
    EXPECT_EQ(dev.seen[i].size(), 2u);
    EXPECT_EQ(dev.seen[i][0], asked[i]) << i;
  }
  const double lsb_g = 0.05 * kPi / 180.0, lsb_a = 3.333e-3 * 9.80665;
  EXPECT_NEAR(g.x(), -0.0 * lsb_g, 1e-12);  // -(device y = 0)
  EXPECT_NEAR(g.y(), -1 * lsb_g, 1e-12);    // device x
  EXPECT_NEAR(g.z(), 42 * lsb_g, 1e-12);
  EXPECT_NEAR(a.x(), -1 * lsb_a, 1e-12);
  EXPECT_NEAR(a.y(), -8192 * lsb_a, 1e-12);
  EXPECT_NEAR(a.z(), 299 * lsb_a, 1e-12);
  EXPECT_EQ(dev.messages, 2);  // one SPI message per read
}

TEST(Adis16360, WrongOrSilentDeviceIsNamed) {
  FakeAdis other;
  other.reg[adis::kProductId] = 16405;  // an ADIS16405
  SpidevImu imu(spidev_config(true), other.transfer());
  std::string err;
  EXPECT_FALSE(imu.open(&err));
  EXPECT_NE(err.find("/dev/spidev0.0: PRODUCT_ID is 16405 (0x4015), expected 16360"),
            std::string::npos)
      << err;
  FakeAdis none;
  none.reg.clear();  // MISO low: every word reads 0
  SpidevImu silent(spidev_config(true), none.transfer());
  EXPECT_FALSE(silent.open(&err));
  EXPECT_NE(err.find("/dev/spidev0.0: no answer (PRODUCT_ID reads 0x0000"), std::string::npos)
      << err;
  // a read of all-zero words after a good open is a failed read, not a zero sample
  FakeAdis dev;
  SpidevImu imu2(spidev_config(true), dev.transfer());
  ASSERT_TRUE(imu2.open(&err)) << err;
  Eigen::Vector3d g, a;
  EXPECT_FALSE(imu2.read(g, a, &err));
  EXPECT_NE(err.find("/dev/spidev0.0: IMU read failed: every bit reads 0"), std::string::npos)
      << err;
}

TEST(Adis16360, MissingDeviceAndNotAnSpiDeviceAreOneLineErrors) {
  const std::string dir = test::make_temp_dir();
  auto config = [&](const std::string& imu) {
    test::write_file(dir + "/hw.json", R"({"format": "bipedlab-hardware", "version": 1,
      "buses": [{"bus": 1, "device": "/dev/null"}], "imu": )" +
                                           imu + "}");
    return HardwareConfig::load(dir + "/hw.json");
  };
  auto open_error = [&](const std::string& imu) {
    try {
      HardwareConfig c = config(imu);
      open_imu(c.imu, c.source);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string m = open_error(R"({"type": "spidev", "device": "/dev/spidevBIPEDLAB9.9"})");
  EXPECT_NE(m.find("hw.json: imu: /dev/spidevBIPEDLAB9.9: no such SPI device"), std::string::npos)
      << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  // a device that is not an SPI one: the spidev ioctl fails, named
  m = open_error(R"({"type": "spidev", "device": "/dev/null"})");
  EXPECT_NE(m.find("imu: /dev/null: not an SPI device (SPI_IOC_WR_MODE"), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  // the config's checks: the burst read's 1 MHz limit, the read kinds, unknown keys
  try {
    config(R"({"type": "spidev", "device": "/dev/null", "speed_hz": 2000000})");
    ADD_FAILURE() << "no error for a 2 MHz burst read";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("imu.speed_hz"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(config(
      R"({"type": "spidev", "device": "/dev/null", "read": "registers", "speed_hz": 2000000})"));
  try {
    config(R"({"type": "spidev", "device": "/dev/null", "read": "dma"})");
    ADD_FAILURE() << "no error for read: dma";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("imu.read"), std::string::npos) << e.what();
  }
  try {
    config(R"({"type": "spidev", "device_dir": "/dev"})");
    ADD_FAILURE() << "no error for device_dir on spidev";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("imu.device_dir: unknown field"), std::string::npos)
        << e.what();
  }
  const HardwareConfig c = config(
      R"({"type": "spidev", "device": "/dev/spidev1.2", "read": "registers", "speed_hz": 300000,
          "stall_us": 75})");
  EXPECT_EQ(c.imu.device, "/dev/spidev1.2");
  EXPECT_FALSE(c.imu.burst);
  EXPECT_EQ(c.imu.speed_hz, 300000u);
  EXPECT_EQ(c.imu.stall_us, 75);
  std::system(("rm -rf '" + dir + "'").c_str());
}
