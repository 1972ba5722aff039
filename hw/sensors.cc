#include "hw/sensors.h"

#include <fcntl.h>
#include <gpiod.h>
#include <linux/spi/spidev.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/config.h"

namespace bipedlab::hw {

namespace {
// one number from a sysfs attribute (or a plain file)
bool read_number(const std::string& path, double& out) {
  std::ifstream in(path);
  if (!in) return false;
  in >> out;
  return static_cast<bool>(in);
}
const char* kAxis[3] = {"x", "y", "z"};
// device axes to the head frame (axis_map / axis_sign of the config)
void to_head(const ImuConfig& cfg, const Eigen::Vector3d& g, const Eigen::Vector3d& a,
             Eigen::Vector3d& gyro, Eigen::Vector3d& accel) {
  for (std::size_t k = 0; k < 3; ++k) {
    gyro[static_cast<int>(k)] = cfg.axis_sign[k] * g[cfg.axis_map[k]];
    accel[static_cast<int>(k)] = cfg.axis_sign[k] * a[cfg.axis_map[k]];
  }
}
std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v & 0xFFFFu);
  return b;
}
}  // namespace

IioImu::IioImu(const ImuConfig& cfg)
    : cfg_(cfg), gyro_scale_(cfg.gyro_scale), accel_scale_(cfg.accel_scale) {}

bool IioImu::open(std::string* error) {
  if (::access(cfg_.device_dir.c_str(), F_OK) != 0) {
    if (error) *error = cfg_.device_dir + ": no such IIO device directory";
    return false;
  }
  for (const char* kind : {"anglvel", "accel"})
    for (const char* ax : kAxis) {
      const std::string f = cfg_.device_dir + "/in_" + kind + "_" + ax + "_raw";
      double v;
      if (!read_number(f, v)) {
        if (error) *error = f + ": cannot read (not an ADIS16360 IIO device, or permissions)";
        return false;
      }
    }
  double s;
  if (read_number(cfg_.device_dir + "/in_anglvel_scale", s) && s > 0) gyro_scale_ = s;
  if (read_number(cfg_.device_dir + "/in_accel_scale", s) && s > 0) accel_scale_ = s;
  return true;
}

bool IioImu::read(Eigen::Vector3d& gyro, Eigen::Vector3d& accel, std::string* error) {
  Eigen::Vector3d g, a;
  for (int k = 0; k < 3; ++k) {
    double rg, ra;
    const std::string fg = cfg_.device_dir + "/in_anglvel_" + kAxis[k] + "_raw";
    const std::string fa = cfg_.device_dir + "/in_accel_" + kAxis[k] + "_raw";
    if (!read_number(fg, rg) || !read_number(fa, ra)) {
      if (error) *error = cfg_.device_dir + ": IMU read failed";
      return false;
    }
    g[k] = rg * gyro_scale_;
    a[k] = ra * accel_scale_;
  }
  to_head(cfg_, g, a, gyro, accel);
  return true;
}

// --- the ADIS16360 on raw spidev ---

namespace adis16360 {
int decode14(std::uint16_t word) {
  const int v = word & 0x3FFF;
  return (v & 0x2000) ? v - 0x4000 : v;  // bit 13 is the sign
}
int decode12(std::uint16_t word) { return word & 0x0FFF; }

bool decode_sample(const std::uint16_t* w, Sample& out, std::string* error) {
  bool zeros = true, ones = true;
  for (std::size_t i = 0; i < 7; ++i) {
    zeros = zeros && w[i] == 0x0000;
    ones = ones && w[i] == 0xFFFF;
  }
  if (zeros || ones) {
    if (error)
      *error = std::string("every bit reads ") + (ones ? "1" : "0") +
               " (nothing drives MISO: the IMU is not connected or not powered?)";
    return false;
  }
  Sample s;
  s.supply_v = decode12(w[0]) * kSupplyVoltsPerLsb;
  s.new_data = true;
  s.alarm = (w[0] & kErrorAlarm) != 0;
  for (std::size_t k = 0; k < 3; ++k) {
    s.gyro[k] = decode14(w[1 + k]);
    s.accel[k] = decode14(w[4 + k]);
    s.new_data = s.new_data && (w[1 + k] & kNewData) && (w[4 + k] & kNewData);
    s.alarm = s.alarm || (w[1 + k] & kErrorAlarm) || (w[4 + k] & kErrorAlarm);
  }
  out = s;
  return true;
}
}  // namespace adis16360

SpidevImu::SpidevImu(const ImuConfig& cfg) : cfg_(cfg) {}
SpidevImu::SpidevImu(const ImuConfig& cfg, SpiTransfer transfer)
    : cfg_(cfg), inject_(std::move(transfer)) {}
SpidevImu::~SpidevImu() {
  if (fd_ >= 0) ::close(fd_);
}

bool SpidevImu::open(std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = cfg_.device + ": " + why;
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    return false;
  };
  if (!inject_) {
    if (::access(cfg_.device.c_str(), F_OK) != 0)
      return fail("no such SPI device (spidev not enabled, or the wrong bus/chip select?)");
    fd_ = ::open(cfg_.device.c_str(), O_RDWR | O_CLOEXEC);
    if (fd_ < 0) {
      if (errno == EACCES || errno == EPERM)
        return fail("permission denied (add the user to group 'spi' or fix the device's mode)");
      return fail(std::string("cannot open: ") + std::strerror(errno));
    }
    // SPI mode 3 (CPOL = CPHA = 1), MSB first, 8-bit words, the configured clock
    std::uint8_t mode = SPI_MODE_3, bits = 8;
    std::uint32_t hz = cfg_.speed_hz;
    if (::ioctl(fd_, SPI_IOC_WR_MODE, &mode) < 0)
      return fail(std::string("not an SPI device (SPI_IOC_WR_MODE: ") + std::strerror(errno) + ")");
    if (::ioctl(fd_, SPI_IOC_WR_BITS_PER_WORD, &bits) < 0 ||
        ::ioctl(fd_, SPI_IOC_WR_MAX_SPEED_HZ, &hz) < 0)
      return fail(std::string("cannot set 8-bit words at ") + std::to_string(hz) +
                  " Hz: " + std::strerror(errno));
  }
  std::vector<std::uint16_t> id;
  std::string err;
  if (!read_registers({adis16360::kProductId}, id, &err)) return fail(err);
  product_id_ = id[0];
  if (id[0] == 0x0000 || id[0] == 0xFFFF)
    return fail("no answer (PRODUCT_ID reads " + hex4(id[0]) +
                ": the IMU is not connected or not powered?)");
  if (id[0] != adis16360::kProductIdValue && id[0] != adis16360::kProductIdAdis16365)
    return fail("PRODUCT_ID is " + std::to_string(id[0]) + " (" + hex4(id[0]) +
                "), expected 16360: not an ADIS16360");
  return true;
}

bool SpidevImu::transfer(const std::vector<std::vector<std::uint8_t>>& tx,
                         std::vector<std::vector<std::uint8_t>>& rx, std::string* error) {
  rx.assign(tx.size(), {});
  for (std::size_t i = 0; i < tx.size(); ++i) rx[i].assign(tx[i].size(), 0);
  if (inject_) {
    if (!inject_(tx, rx, error)) return false;
    for (std::size_t i = 0; i < tx.size(); ++i)
      if (rx[i].size() != tx[i].size()) {
        if (error) *error = "SPI transfer returned a short segment";
        return false;
      }
    return true;
  }
  if (fd_ < 0) {
    if (error) *error = "not open";
    return false;
  }
  // one message: each segment its own chip select, released for stall_us in between
  std::vector<spi_ioc_transfer> x(tx.size());
  for (std::size_t i = 0; i < tx.size(); ++i) {
    std::memset(&x[i], 0, sizeof x[i]);
    x[i].tx_buf = reinterpret_cast<std::uintptr_t>(tx[i].data());
    x[i].rx_buf = reinterpret_cast<std::uintptr_t>(rx[i].data());
    x[i].len = static_cast<std::uint32_t>(tx[i].size());
    x[i].speed_hz = cfg_.speed_hz;
    x[i].bits_per_word = 8;
    const bool last = i + 1 == tx.size();
    x[i].cs_change = last ? 0 : 1;
    x[i].delay_usecs = last ? 0 : static_cast<std::uint16_t>(cfg_.stall_us);
  }
  if (::ioctl(fd_, SPI_IOC_MESSAGE(x.size()), x.data()) < 0) {
    if (error) *error = std::string("SPI transfer failed: ") + std::strerror(errno);
    return false;
  }
  return true;
}

bool SpidevImu::read_registers(const std::vector<std::uint8_t>& addr,
                               std::vector<std::uint16_t>& out, std::string* error) {
  // word i asks for addr[i] (bit 7 clear: a read) and returns the answer to word i - 1; one
  // more word collects the last answer
  std::vector<std::vector<std::uint8_t>> tx, rx;
  for (std::uint8_t a : addr) tx.push_back({static_cast<std::uint8_t>(a & 0x7F), 0x00});
  tx.push_back({adis16360::kFlashCnt, 0x00});
  if (!transfer(tx, rx, error)) return false;
  out.resize(addr.size());
  for (std::size_t i = 0; i < addr.size(); ++i)
    out[i] = static_cast<std::uint16_t>(rx[i + 1][0] << 8 | rx[i + 1][1]);
  return true;
}

bool SpidevImu::read_burst(std::vector<std::uint16_t>& out, std::string* error) {
  // one chip select: the GLOB_CMD read, then the 11 output words
  std::vector<std::vector<std::uint8_t>> tx(1), rx;
  tx[0].assign(2 + 2 * adis16360::kBurstWords, 0x00);
  tx[0][0] = adis16360::kGlobCmd;
  if (!transfer(tx, rx, error)) return false;
  out.resize(adis16360::kBurstWords);
  for (std::size_t i = 0; i < adis16360::kBurstWords; ++i)
    out[i] = static_cast<std::uint16_t>(rx[0][2 + 2 * i] << 8 | rx[0][3 + 2 * i]);
  return true;
}

bool SpidevImu::read(Eigen::Vector3d& gyro, Eigen::Vector3d& accel, std::string* error) {
  using namespace adis16360;
  std::vector<std::uint16_t> w;
  std::string err;
  const bool ok = cfg_.burst ? read_burst(w, &err)
                             : read_registers({kSupplyOut, kXGyroOut, kXGyroOut + 2, kXGyroOut + 4,
                                               kXAcclOut, kXAcclOut + 2, kXAcclOut + 4},
                                              w, &err);
  Sample s;
  if (!ok || !decode_sample(w.data(), s, &err)) {
    if (error) *error = cfg_.device + ": IMU read failed: " + err;
    return false;
  }
  sample_ = s;
  if (s.alarm) ++alarms_;
  Eigen::Vector3d g, a;
  for (std::size_t k = 0; k < 3; ++k) {
    g[static_cast<int>(k)] = s.gyro[k] * cfg_.gyro_scale;    // 0.05 °/s per LSB (facts §3b)
    a[static_cast<int>(k)] = s.accel[k] * cfg_.accel_scale;  // 3.333 mg per LSB (facts §3b)
  }
  to_head(cfg_, g, a, gyro, accel);
  return true;
}

bool FileTouch::open(std::string* error) {
  bool t;
  return read(t, error);
}

bool FileTouch::read(bool& touched, std::string* error) {
  std::ifstream in(path_);
  char c = 0;
  if (!in || !(in >> c) || (c != '0' && c != '1')) {
    if (error) *error = path_ + ": cannot read a GPIO value (0 or 1)";
    return false;
  }
  touched = (c == '1') != active_low_;
  return true;
}

GpiodTouch::GpiodTouch(std::string chip, int line, bool active_low)
    : chip_name_(std::move(chip)), offset_(line), active_low_(active_low) {}

GpiodTouch::~GpiodTouch() {
  if (line_) gpiod_line_release(static_cast<gpiod_line*>(line_));
  if (chip_) gpiod_chip_close(static_cast<gpiod_chip*>(chip_));
}

bool GpiodTouch::open(std::string* error) {
  gpiod_chip* chip = gpiod_chip_open_lookup(chip_name_.c_str());
  if (!chip) {
    if (error) *error = chip_name_ + ": cannot open the GPIO chip (missing, or permissions)";
    return false;
  }
  chip_ = chip;
  gpiod_line* line = gpiod_chip_get_line(chip, static_cast<unsigned>(offset_));
  if (!line) {
    if (error) *error = chip_name_ + ": no GPIO line " + std::to_string(offset_);
    return false;
  }
  if (gpiod_line_request_input(line, "bipedlab-touch") != 0) {
    if (error) *error = chip_name_ + ": GPIO line " + std::to_string(offset_) + " is busy";
    return false;
  }
  line_ = line;
  return true;
}

bool GpiodTouch::read(bool& touched, std::string* error) {
  const int v = line_ ? gpiod_line_get_value(static_cast<gpiod_line*>(line_)) : -1;
  if (v < 0) {
    if (error) *error = chip_name_ + ": GPIO line " + std::to_string(offset_) + " read failed";
    return false;
  }
  touched = (v == 1) != active_low_;
  return true;
}

std::unique_ptr<ImuDevice> open_imu(const ImuConfig& cfg, const std::string& config_file) {
  if (cfg.type == "none") return nullptr;
  std::string err;
  if (cfg.type == "spidev") {
    auto imu = std::make_unique<SpidevImu>(cfg);
    if (!imu->open(&err)) throw ConfigError(config_file + ": imu: " + err);
    return imu;
  }
  auto imu = std::make_unique<IioImu>(cfg);
  if (!imu->open(&err)) throw ConfigError(config_file + ": imu: " + err);
  return imu;
}

std::unique_ptr<TouchDevice> open_touch(const TouchConfig& cfg, const std::string& config_file,
                                        const char* side) {
  std::string err;
  if (cfg.type == "file") {
    auto t = std::make_unique<FileTouch>(cfg.path, cfg.active_low);
    if (!t->open(&err)) throw ConfigError(config_file + ": touch." + side + ": " + err);
    return t;
  }
  if (cfg.type == "gpiod") {
    auto t = std::make_unique<GpiodTouch>(cfg.chip, cfg.line, cfg.active_low);
    if (!t->open(&err)) throw ConfigError(config_file + ": touch." + side + ": " + err);
    return t;
  }
  return nullptr;
}

}  // namespace bipedlab::hw
