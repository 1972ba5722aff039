#include "core/ax12.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bipedlab::ax12 {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kRadSPerSpeedUnit = kRpmPerSpeedUnit * 2.0 * kPi / 60.0;

int clamp_magnitude(double units) {
  return static_cast<int>(std::min<double>(kMagnitudeMax, std::round(std::fabs(units))));
}
}  // namespace

int position_from_deg(double deg) {
  if (std::isnan(deg)) return kPositionCenter;
  double raw = std::round(kPositionCenter + deg / kDegPerPositionUnit);
  return static_cast<int>(std::clamp<double>(raw, kPositionMin, kPositionMax));
}

double deg_from_position(int position) {
  int p = std::clamp(position, kPositionMin, kPositionMax);
  return (p - kPositionCenter) * kDegPerPositionUnit;
}

std::uint16_t encode_directional(int units) {
  int mag = std::min(std::abs(units), kMagnitudeMax);
  return static_cast<std::uint16_t>(static_cast<unsigned>(mag) | (units < 0 ? kDirectionBit : 0u));
}

int decode_directional(std::uint16_t raw) {
  int mag = raw & 0x3FF;
  return (raw & kDirectionBit) ? -mag : mag;
}

double speed_rad_s_from_raw(std::uint16_t raw) {
  return decode_directional(raw) * kRadSPerSpeedUnit;
}

std::uint16_t raw_from_speed_rad_s(double rad_s) {
  if (!std::isfinite(rad_s)) rad_s = std::isnan(rad_s) ? 0.0 : std::copysign(1e9, rad_s);
  int mag = clamp_magnitude(rad_s / kRadSPerSpeedUnit);
  return encode_directional(rad_s < 0 ? -mag : mag);
}

std::uint16_t moving_speed_from_rad_s(double rad_s) {
  // 0 would mean "no limit": a requested cap always maps to at least 1
  if (std::isnan(rad_s)) return 1;
  int mag = clamp_magnitude(rad_s / kRadSPerSpeedUnit);
  return static_cast<std::uint16_t>(std::max(1, mag));
}

double rad_s_from_moving_speed(std::uint16_t units) {
  int mag = units & 0x3FF;
  if (mag == 0) return std::numeric_limits<double>::infinity();
  return mag * kRadSPerSpeedUnit;
}

double load_fraction_from_raw(std::uint16_t raw) {
  return decode_directional(raw) * kLoadFractionPerUnit;
}

std::uint16_t raw_from_load_fraction(double fraction) {
  if (std::isnan(fraction)) fraction = 0.0;
  fraction = std::clamp(fraction, -1.0, 1.0);
  int mag = clamp_magnitude(fraction / kLoadFractionPerUnit);
  return encode_directional(fraction < 0 ? -mag : mag);
}

double volts_from_raw(std::uint8_t raw) { return raw / 10.0; }

std::uint8_t raw_from_volts(double volts) {
  if (std::isnan(volts)) return 0;
  return static_cast<std::uint8_t>(std::clamp<double>(std::round(volts * 10.0), 0, 255));
}

}  // namespace bipedlab::ax12
