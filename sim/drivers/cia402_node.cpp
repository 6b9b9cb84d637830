#include "sim/drivers/cia402_node.hpp"

namespace wmr::sim::drivers {

namespace co = hal::canopen;

namespace {
Cia402DriveOptions with_sync(Cia402DriveOptions o, bool actuate_on_sync) {
  o.actuate_on_sync = actuate_on_sync;
  return o;
}
}  // namespace

Cia402Node::Cia402Node(const Cia402NodeOptions& options, bool actuate_on_sync)
    : drives_{Cia402Drive(with_sync(options.drive[0], actuate_on_sync)),
              Cia402Drive(with_sync(options.drive[1], actuate_on_sync))} {}

void Cia402Node::power_on(double t_s, std::vector<hal::CanFrame>& out) {
  for (Cia402Drive& d : drives_) d.power_on(t_s, out);
}

unsigned Cia402Node::take(const hal::CanFrame& f, double t_s, std::vector<hal::CanFrame>& out) {
  unsigned mask = 0;
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    const std::uint64_t before = drives_[i].counters().rpdos;
    drives_[i].on_frame(f, t_s, out);
    if (drives_[i].counters().rpdos != before) mask |= 1U << i;
  }
  return mask;
}

void Cia402Node::tick(double t_s, std::vector<hal::CanFrame>& out) {
  for (Cia402Drive& d : drives_) d.tick(t_s, out);
}

void Cia402Node::on_sync(const hal::CanFrame& sync, double t_s, std::vector<hal::CanFrame>& out) {
  for (Cia402Drive& d : drives_) d.on_sync(sync, t_s, out);
}

void Cia402Node::set_wheel_angles(double right_rad, double left_rad) {
  drives_[0].set_wheel_angle(right_rad);
  drives_[1].set_wheel_angle(left_rad);
}

double Cia402Node::target_wheel_torque_Nm(int wheel) const {
  const Cia402Drive& d = drives_[static_cast<std::size_t>(wheel)];
  const double permille = static_cast<double>(d.od().get(co::kObjTargetTorque, 0));
  return d.options().gear_ratio * permille / 1000.0 * static_cast<double>(d.od().get(co::kObjRatedTorque, 0)) / 1000.0;
}

bool parse_wheel(const std::string& s, int& wheel) {
  if (s == "R" || s == "r" || s == "1") {
    wheel = 0;
  } else if (s == "L" || s == "l" || s == "2") {
    wheel = 1;
  } else {
    return false;
  }
  return true;
}

}  // namespace wmr::sim::drivers
