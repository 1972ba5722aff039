// sensors: the ADIS16360 IMU through Linux IIO sysfs (or, without the driver, raw spidev) and
// the foot touch sensors through GPIO, each behind a small device interface. The file readers
// work on plain files too (a "fake device directory") and the spidev reader on an injected
// transfer function, which is how CI runs them.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hw/hw_config.h"

namespace bipedlab::hw {

class ImuDevice {
 public:
  virtual ~ImuDevice() = default;
  // gyro (rad/s) and specific force (m/s²) in the head frame; false with *error on failure
  virtual bool read(Eigen::Vector3d& gyro, Eigen::Vector3d& accel, std::string* error) = 0;
};

// the adis16400-family IIO driver's sysfs attributes: in_anglvel_{x,y,z}_raw with
// in_anglvel_scale (rad/s per LSB), in_accel_{x,y,z}_raw with in_accel_scale (m/s² per LSB);
// a missing scale file falls back to the datasheet's (docs/hardware.md, "ADIS16360")
class IioImu final : public ImuDevice {
 public:
  explicit IioImu(const ImuConfig& cfg);
  // check the directory and its raw files, read the scales; false with a one-line reason
  bool open(std::string* error);
  bool read(Eigen::Vector3d& gyro, Eigen::Vector3d& accel, std::string* error) override;
  double gyro_scale() const { return gyro_scale_; }
  double accel_scale() const { return accel_scale_; }

 private:
  ImuConfig cfg_;
  double gyro_scale_, accel_scale_;
};

// the ADIS16360's SPI register map and output format (datasheet; docs/hardware.md, "ADIS16360"):
// 16-bit registers, MSB first, SPI mode 3. An output register holds ND (bit 15: new data since
// the last read), EA (bit 14: an error/alarm, details in DIAG_STAT) and the value in bits 13..0:
// gyro and accelerometer as 14-bit two's complement (0.05 °/s, 3.333 mg per LSB), the supply as
// 12-bit unsigned (2.418 mV per LSB)
namespace adis16360 {
constexpr std::uint8_t kFlashCnt = 0x00;
constexpr std::uint8_t kSupplyOut = 0x02;
constexpr std::uint8_t kXGyroOut = 0x04;  // y 0x06, z 0x08
constexpr std::uint8_t kXAcclOut = 0x0A;  // y 0x0C, z 0x0E
constexpr std::uint8_t kXTempOut = 0x10;  // y 0x12, z 0x14
constexpr std::uint8_t kAuxAdc = 0x16;
constexpr std::uint8_t kDiagStat = 0x3C;
constexpr std::uint8_t kGlobCmd = 0x3E;  // reading it starts a burst read
constexpr std::uint8_t kProductId = 0x56;
constexpr std::uint16_t kProductIdValue = 16360;      // 0x3FE8
constexpr std::uint16_t kProductIdAdis16365 = 16365;  // the same part with another range option
constexpr std::uint16_t kNewData = 0x8000;
constexpr std::uint16_t kErrorAlarm = 0x4000;
// the burst read: the command word, then these 11 words (supply, gyro x y z, accel x y z,
// temperature x y z, aux ADC)
constexpr std::size_t kBurstWords = 11;
constexpr double kSupplyVoltsPerLsb = 2.418e-3;

// bits 13..0 of an output register as 14-bit two's complement (the flags dropped)
int decode14(std::uint16_t word);
// bits 11..0 unsigned
int decode12(std::uint16_t word);

struct Sample {
  std::array<int, 3> gyro{};   // LSB
  std::array<int, 3> accel{};  // LSB
  double supply_v = 0.0;
  bool new_data = false;  // ND on every inertial word
  bool alarm = false;     // EA on any word
};
// supply, gyro x y z, accel x y z (the first 7 words of a burst, or the same registers read one
// by one) → a sample; false with *error when the words cannot be an ADIS16360's (all bits 0 or
// all 1: nobody drives MISO)
bool decode_sample(const std::uint16_t* words, Sample& out, std::string* error);
}  // namespace adis16360

// one SPI message: each segment is its own chip-select assertion, full duplex (the received
// bytes replace rx[i], as many as tx[i]); false with *error
using SpiTransfer =
    std::function<bool(const std::vector<std::vector<std::uint8_t>>& tx,
                       std::vector<std::vector<std::uint8_t>>& rx, std::string* error)>;

// the ADIS16360 on raw spidev (/dev/spidevB.C, the Linux spidev ioctls: SPI mode 3, 8-bit words,
// speed_hz): a burst read (GLOB_CMD, then 11 words in one chip select, SCLK ≤ 1 MHz) or the six
// output registers read one per 16-bit word (each word returns the register asked for in the
// word before; chip select high for stall_us between words). open() checks PRODUCT_ID.
class SpidevImu final : public ImuDevice {
 public:
  explicit SpidevImu(const ImuConfig& cfg);
  // a transfer function in place of the device (the seam the tests use; open() checks the
  // product ID through it)
  SpidevImu(const ImuConfig& cfg, SpiTransfer transfer);
  ~SpidevImu() override;
  SpidevImu(const SpidevImu&) = delete;
  SpidevImu& operator=(const SpidevImu&) = delete;
  // open and set up the device, read PRODUCT_ID; false with a one-line reason naming the device
  bool open(std::string* error);
  bool read(Eigen::Vector3d& gyro, Eigen::Vector3d& accel, std::string* error) override;
  // the newest sample in register units
  const adis16360::Sample& sample() const { return sample_; }
  std::uint16_t product_id() const { return product_id_; }
  // samples with EA (error/alarm) set: the data are used, DIAG_STAT says why
  std::uint64_t alarms() const { return alarms_; }

 private:
  bool transfer(const std::vector<std::vector<std::uint8_t>>& tx,
                std::vector<std::vector<std::uint8_t>>& rx, std::string* error);
  // registers read one per word, pipelined: out[i] = register addr[i]
  bool read_registers(const std::vector<std::uint8_t>& addr, std::vector<std::uint16_t>& out,
                      std::string* error);
  bool read_burst(std::vector<std::uint16_t>& out, std::string* error);

  ImuConfig cfg_;
  SpiTransfer inject_;
  int fd_ = -1;
  std::uint16_t product_id_ = 0;
  adis16360::Sample sample_;
  std::atomic<std::uint64_t> alarms_{0};
};

class TouchDevice {
 public:
  virtual ~TouchDevice() = default;
  virtual bool read(bool& touched, std::string* error) = 0;
};

// a GPIO value file ("0"/"1"): sysfs GPIO (/sys/class/gpio/gpioN/value) or a fake file
class FileTouch final : public TouchDevice {
 public:
  FileTouch(std::string path, bool active_low) : path_(std::move(path)), active_low_(active_low) {}
  bool open(std::string* error);
  bool read(bool& touched, std::string* error) override;

 private:
  std::string path_;
  bool active_low_;
};

// a line of a GPIO chip through libgpiod (requested as an input)
class GpiodTouch final : public TouchDevice {
 public:
  GpiodTouch(std::string chip, int line, bool active_low);
  ~GpiodTouch() override;
  bool open(std::string* error);
  bool read(bool& touched, std::string* error) override;

 private:
  std::string chip_name_;
  int offset_;
  bool active_low_;
  void* chip_ = nullptr;  // gpiod_chip*
  void* line_ = nullptr;  // gpiod_line*
};

// the configured devices (nullptr for "none"); a device that cannot be opened throws
// ConfigError naming the file and the device
std::unique_ptr<ImuDevice> open_imu(const ImuConfig& cfg, const std::string& config_file);
std::unique_ptr<TouchDevice> open_touch(const TouchConfig& cfg, const std::string& config_file,
                                        const char* side);

}  // namespace bipedlab::hw
