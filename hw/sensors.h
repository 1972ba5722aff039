// sensors: the ADIS16360 IMU through Linux IIO sysfs and the foot touch sensors through GPIO,
// each behind a small device interface. Every reader works on plain files too (a "fake device
// directory"), which is how CI runs them.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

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
// a missing scale file falls back to the datasheet's (facts.md §3b)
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
