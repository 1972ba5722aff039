// ax12: Dynamixel AX-12+ register units and their conversions (Robotis e-Manual;
// docs/hardware.md, "AX-12+ control table").
#pragma once

#include <cstdint>

namespace bipedlab::ax12 {

// position: 0..1023 over 300°, 512 at the joint's zero
constexpr int kPositionMin = 0;
constexpr int kPositionMax = 1023;
constexpr int kPositionCenter = 512;
constexpr double kPositionRangeDeg = 300.0;
constexpr double kDegPerPositionUnit = kPositionRangeDeg / 1023.0;  // ≈ 0.293°
// speed: 0.111 rpm per unit, magnitude 0..1023, bit 10 the direction (1 = CW)
constexpr double kRpmPerSpeedUnit = 0.111;
constexpr int kMagnitudeMax = 1023;
constexpr std::uint16_t kDirectionBit = 1u << 10;
// load: ~0.1 % of the maximum torque per unit, same encoding as speed
constexpr double kLoadFractionPerUnit = 1.0 / 1023.0;
// electrical and mechanical ratings at 12 V
constexpr double kStallTorqueNm = 1.5;
constexpr double kNoLoadSpeedRpm = 59.0;
constexpr double kGearRatio = 254.0;
constexpr double kMassKg = 0.0535;

// register addresses of the control table (docs/hardware.md, "AX-12+ control table")
enum Address : std::uint8_t {
  kModelNumber = 0,
  kFirmwareVersion = 2,
  kId = 3,
  kBaudRate = 4,
  kReturnDelay = 5,
  kCwAngleLimit = 6,
  kCcwAngleLimit = 8,
  kTemperatureLimit = 11,
  kMinVoltage = 12,
  kMaxVoltage = 13,
  kMaxTorque = 14,
  kStatusReturnLevel = 16,
  kAlarmLed = 17,
  kShutdown = 18,
  kTorqueEnable = 24,
  kLed = 25,
  kCwComplianceMargin = 26,
  kCcwComplianceMargin = 27,
  kCwComplianceSlope = 28,
  kCcwComplianceSlope = 29,
  kGoalPosition = 30,
  kMovingSpeed = 32,
  kTorqueLimit = 34,
  kPresentPosition = 36,
  kPresentSpeed = 38,
  kPresentLoad = 40,
  kPresentVoltage = 42,
  kPresentTemperature = 43,
  kRegistered = 44,
  kMoving = 46,
  kLock = 47,
  kPunch = 48,
};

// error byte bits of a status packet
enum ErrorBit : std::uint8_t {
  kErrInputVoltage = 1u << 0,
  kErrAngleLimit = 1u << 1,
  kErrOverheating = 1u << 2,
  kErrRange = 1u << 3,
  kErrChecksum = 1u << 4,
  kErrOverload = 1u << 5,
  kErrInstruction = 1u << 6,
};

// servo angle in degrees (0 at 512) to a position value, rounded and clamped to 0..1023
int position_from_deg(double deg);
// position value (clamped to 0..1023) to servo angle in degrees
double deg_from_position(int position);

// signed magnitude (units) to the bit-10 encoding: positive = CCW (bit clear), negative = CW
std::uint16_t encode_directional(int units);
// bit-10 encoding to signed units (CW negative); bits above 10 are ignored
int decode_directional(std::uint16_t raw);

// present speed register to rad/s of the servo shaft (CW negative)
double speed_rad_s_from_raw(std::uint16_t raw);
// shaft speed in rad/s to the present-speed encoding, magnitude clamped to 1023
std::uint16_t raw_from_speed_rad_s(double rad_s);
// moving-speed register value for a speed cap in rad/s: 1..1023, never 0 (0 means "no limit")
std::uint16_t moving_speed_from_rad_s(double rad_s);
// moving-speed register to a speed cap in rad/s; 0 ("no limit") gives +infinity
double rad_s_from_moving_speed(std::uint16_t units);

// present load register to a signed fraction of the maximum torque (-1..1, CW negative)
double load_fraction_from_raw(std::uint16_t raw);
// signed fraction of the maximum torque to the present-load encoding (clamped)
std::uint16_t raw_from_load_fraction(double fraction);

// voltage register (10 × volts) and back
double volts_from_raw(std::uint8_t raw);
std::uint8_t raw_from_volts(double volts);

}  // namespace bipedlab::ax12
