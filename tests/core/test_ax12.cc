// AX-12+ unit conversions: round trips, boundaries, the direction bit, never a 0 moving speed.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/ax12.h"
#include "core/robot.h"

using namespace bipedlab;

TEST(Ax12Position, CenterAndEnds) {
  EXPECT_EQ(ax12::position_from_deg(0.0), 512);
  EXPECT_DOUBLE_EQ(ax12::deg_from_position(512), 0.0);
  EXPECT_NEAR(ax12::deg_from_position(1023), 511 * 300.0 / 1023.0, 1e-12);
  EXPECT_NEAR(ax12::deg_from_position(0), -512 * 300.0 / 1023.0, 1e-12);
  EXPECT_EQ(ax12::position_from_deg(ax12::deg_from_position(0)), 0);
  EXPECT_EQ(ax12::position_from_deg(ax12::deg_from_position(1023)), 1023);
}

TEST(Ax12Position, AnglesBeyondTheRangeAreClamped) {
  EXPECT_EQ(ax12::position_from_deg(150.0), 1023);  // +150° lies past the top
  EXPECT_EQ(ax12::position_from_deg(400.0), 1023);
  EXPECT_EQ(ax12::position_from_deg(-151.0), 0);
  EXPECT_EQ(ax12::position_from_deg(-1e9), 0);
  EXPECT_EQ(ax12::position_from_deg(std::nan("")), 512);
  EXPECT_DOUBLE_EQ(ax12::deg_from_position(2000), ax12::deg_from_position(1023));
  EXPECT_DOUBLE_EQ(ax12::deg_from_position(-5), ax12::deg_from_position(0));
}

TEST(Ax12Position, RoundTripEveryUnit) {
  for (int p = 0; p <= 1023; ++p) EXPECT_EQ(ax12::position_from_deg(ax12::deg_from_position(p)), p);
}

TEST(Ax12Position, RoundTripAngleWithinHalfAUnit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> deg(-149.9, 149.7);
  for (int k = 0; k < 10000; ++k) {
    double a = deg(rng);
    EXPECT_LE(std::fabs(ax12::deg_from_position(ax12::position_from_deg(a)) - a),
              0.5 * ax12::kDegPerPositionUnit + 1e-12);
  }
}

TEST(Ax12Directional, BitTenIsTheDirection) {
  EXPECT_EQ(ax12::encode_directional(100), 100);
  EXPECT_EQ(ax12::encode_directional(-100), 1024 + 100);
  EXPECT_EQ(ax12::decode_directional(1024 + 100), -100);
  EXPECT_EQ(ax12::decode_directional(100), 100);
  EXPECT_EQ(ax12::encode_directional(5000), 1023);
  EXPECT_EQ(ax12::encode_directional(-5000), 2047);
  for (int u = -1023; u <= 1023; ++u)
    EXPECT_EQ(ax12::decode_directional(ax12::encode_directional(u)), u);
}

TEST(Ax12Speed, PresentSpeedRoundTripAndSign) {
  const double unit = 0.111 * 2 * M_PI / 60.0;
  EXPECT_NEAR(ax12::speed_rad_s_from_raw(100), 100 * unit, 1e-12);
  EXPECT_NEAR(ax12::speed_rad_s_from_raw(1024 + 100), -100 * unit, 1e-12);
  EXPECT_EQ(ax12::raw_from_speed_rad_s(-100 * unit), 1024 + 100);
  EXPECT_EQ(ax12::raw_from_speed_rad_s(1e9), 1023);
  EXPECT_EQ(ax12::raw_from_speed_rad_s(-1e9), 2047);
  EXPECT_EQ(ax12::raw_from_speed_rad_s(std::nan("")), 0);
}

TEST(Ax12Speed, MovingSpeedNeverZero) {
  // 0 in the moving-speed register means "no limit": a conversion must never produce it
  for (double w : {0.0, 1e-9, 0.005, -0.0, -3.0, std::nan(""), 1e12, -1e12})
    EXPECT_GE(ax12::moving_speed_from_rad_s(w), 1) << w;
  EXPECT_EQ(ax12::moving_speed_from_rad_s(1e12), 1023);
  const double unit = 0.111 * 2 * M_PI / 60.0;
  EXPECT_EQ(ax12::moving_speed_from_rad_s(300 * unit), 300);
  EXPECT_TRUE(std::isinf(ax12::rad_s_from_moving_speed(0)));
  EXPECT_NEAR(ax12::rad_s_from_moving_speed(300), 300 * unit, 1e-12);
  // 1023 units ≈ 114 rpm
  EXPECT_NEAR(ax12::rad_s_from_moving_speed(1023) * 60 / (2 * M_PI), 113.6, 0.1);
}

TEST(Ax12Load, FractionRoundTripAndDirection) {
  EXPECT_EQ(ax12::raw_from_load_fraction(0.5), 512);
  EXPECT_EQ(ax12::raw_from_load_fraction(-0.5), 1024 + 512);
  EXPECT_NEAR(ax12::load_fraction_from_raw(1024 + 512), -0.5, 1e-3);
  EXPECT_EQ(ax12::raw_from_load_fraction(3.0), 1023);
  EXPECT_EQ(ax12::raw_from_load_fraction(std::nan("")), 0);
}

TEST(Ax12Voltage, TenTimesVolts) {
  EXPECT_EQ(ax12::raw_from_volts(12.0), 120);
  EXPECT_DOUBLE_EQ(ax12::volts_from_raw(115), 11.5);
  EXPECT_EQ(ax12::raw_from_volts(-3), 0);
  EXPECT_EQ(ax12::raw_from_volts(100), 255);
}

TEST(JointUnits, DirectionAndZeroOffset) {
  Joint j;
  j.direction = -1;
  j.zero_offset = 10;
  j.min_rad = -1;
  j.max_rad = 1;
  // the joint's zero sits 10 units above the centre; a positive angle lowers the position
  EXPECT_EQ(j.position_from_angle(0.0), 522);
  EXPECT_LT(j.position_from_angle(0.3), 522);
  for (int p = 100; p < 900; ++p) EXPECT_EQ(j.position_from_angle(j.angle_from_position(p)), p);
  EXPECT_DOUBLE_EQ(j.joint_velocity(2.0), -2.0);
  EXPECT_DOUBLE_EQ(j.clamp(3.0), 1.0);
}
