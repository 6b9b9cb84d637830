// How a measurement crosses the wire (hal/protocol/wmr.dbc): the localisation node sends the robot's
// reference point P_0 (PoseXY: x0, y0 in 0.1 mm) and the heading (PoseHeading: 1e-6 rad); the firmware
// rebuilds the controller's output y = h(q) (Eq. 49) from them. The emulator's localisation produces a
// noisy y (sim/plant.hpp), so it sends x0 = y1 - L cos(phi), y0 = y2 - L sin(phi).
//
// These functions are the single definition of that round trip, used by the emulator (pose_from_measurement),
// the firmware cycle (measurement_from_pose) and any in-process model of the wire (wire_measurement,
// wire_command), so a lockstep run over a bus and an in-process run with the wire's quantisation can be
// identical bit for bit. Header-only, no heap.
#pragma once

#include "firmware/control/lookahead_output.hpp"
#include "firmware/control/measurement.hpp"
#include "hal/protocol/wmr_protocol.hpp"

namespace wmr::runtime {

struct WirePose {
  double x0_m = 0.0;  // P_0, the robot's reference point (Eq. 1 frame)
  double y0_m = 0.0;
  double phi_rad = 0.0;
};

// Localisation side: P_0 from the measured output y and heading (inverse of Eq. 49).
[[nodiscard]] inline WirePose pose_from_measurement(const control::RobotGeometry& g, const control::Measurement& m) {
  return WirePose{m.y_m(0) - g.lookahead_m * std::cos(m.phi_rad), m.y_m(1) - g.lookahead_m * std::sin(m.phi_rad),
                  m.phi_rad};
}

// Firmware side: y = h(q) (Eq. 49) from the decoded pose.
[[nodiscard]] inline control::Measurement measurement_from_pose(const control::RobotGeometry& g, const WirePose& p) {
  control::Measurement m;
  m.y_m = control::lookahead_point(g, p.x0_m, p.y0_m, p.phi_rad);
  m.phi_rad = p.phi_rad;
  return m;
}

// The pose the wire delivers (encode + decode of PoseXY / PoseHeading; saturating at the signal range).
[[nodiscard]] inline WirePose quantize_pose(const WirePose& p) {
  namespace s = hal::protocol::spec;
  return WirePose{hal::protocol::quantize(s::kPoseXY[0], p.x0_m), hal::protocol::quantize(s::kPoseXY[1], p.y0_m),
                  hal::protocol::quantize(s::kPoseHeading[0], p.phi_rad)};
}

// The whole measurement path emulator -> wire -> firmware, in process.
[[nodiscard]] inline control::Measurement wire_measurement(const control::RobotGeometry& g,
                                                           const control::Measurement& m) {
  return measurement_from_pose(g, quantize_pose(pose_from_measurement(g, m)));
}

// The voltage the firmware puts on the wire for a controller command: saturated to the driver's
// +-24 V (the DBC range) and rounded to 1 mV. NaN stays NaN (the firmware never sends it: the supervisor
// turns it into 0 V, mode off).
[[nodiscard]] inline double wire_voltage_V(double u_V) {
  return hal::protocol::quantize(hal::protocol::spec::kMotorCommand[0], u_V);
}
[[nodiscard]] inline control::Vec2 wire_command(const control::Vec2& u_V) {
  return control::Vec2{wire_voltage_V(u_V(0)), wire_voltage_V(u_V(1))};
}

}  // namespace wmr::runtime
