// The [localisation] keys of a RobotConfig as the wheel odometry takes them (firmware/localisation/).
#pragma once

#include "firmware/config/robot_config.hpp"
#include "firmware/localisation/wheel_odometry.hpp"

namespace wmr::config {

[[nodiscard]] inline localisation::PoseSource pose_source(const RobotConfig& cfg) {
  return cfg.pose_source == PoseSourceSetting::kOdometry ? localisation::PoseSource::kOdometry
                                                         : localisation::PoseSource::kExternal;
}

[[nodiscard]] inline localisation::CounterScaling counter_scaling(const RobotConfig& cfg) {
  localisation::CounterScaling s;
  s.encoder_counts_per_rev = static_cast<double>(cfg.encoder_counts_per_rev);
  s.gear_ratio = cfg.odometry_gear_ratio;
  s.vesc_pole_pairs = static_cast<double>(cfg.vesc_pole_pairs);
  s.cia402_increments_per_rev = static_cast<double>(cfg.cia402_increments_per_rev);
  s.cia402_gear_ratio = cfg.cia402_gear_ratio;
  return s;
}

[[nodiscard]] inline drivers::ProfileKind profile_kind(const RobotConfig& cfg) {
  return static_cast<drivers::ProfileKind>(static_cast<std::uint8_t>(cfg.driver_profile));
}

// Wheel odometry of the configured robot: the controller's r and b ([robot]), the configured profile's
// counter scaling, the polarities and the initial pose.
[[nodiscard]] inline localisation::OdometryParams odometry_params(const RobotConfig& cfg) {
  localisation::OdometryParams p;
  p.wheel_radius_m = cfg.geometry.wheel_radius_m;
  p.half_track_m = cfg.geometry.half_track_m;
  p.counts_per_wheel_rev = localisation::counts_per_wheel_rev(profile_kind(cfg), counter_scaling(cfg));
  auto pol = [](WheelPolaritySetting w) {
    return w == WheelPolaritySetting::kInverted ? localisation::WheelPolarity::kInverted
                                                : localisation::WheelPolarity::kNormal;
  };
  p.polarity = {pol(cfg.right_polarity), pol(cfg.left_polarity)};
  p.initial_x0_m = cfg.odometry_initial_x_m;
  p.initial_y0_m = cfg.odometry_initial_y_m;
  p.initial_phi_rad = cfg.odometry_initial_phi_rad;
  return p;
}

}  // namespace wmr::config
