#include "hw/sensors.h"

#include <gpiod.h>
#include <unistd.h>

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
  // device axes to the head frame
  for (std::size_t k = 0; k < 3; ++k) {
    gyro[static_cast<int>(k)] = cfg_.axis_sign[k] * g[cfg_.axis_map[k]];
    accel[static_cast<int>(k)] = cfg_.axis_sign[k] * a[cfg_.axis_map[k]];
  }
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
  auto imu = std::make_unique<IioImu>(cfg);
  std::string err;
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
