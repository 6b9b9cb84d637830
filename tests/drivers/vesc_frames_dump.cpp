// Prints VESC frames produced by our code (the firmware's VescProfile and the emulator's VescNode) with the
// physical values we meant to send, one JSON object per line, for tests/drivers/vesc_dbc_check.py
// (canmatrix decodes them with hal/protocol/vesc.dbc and compares).
#include <cmath>
#include <cstdio>
#include <vector>

#include "firmware/drivers/vesc_profile.hpp"
#include "sim/drivers/vesc_node.hpp"

namespace {
using namespace wmr;
namespace v = drivers::vesc;

void print(const hal::CanFrame& f, const char* expect) {
  std::printf("{\"id\": %u, \"extended\": %s, \"data\": [", f.id, f.extended ? "true" : "false");
  for (int i = 0; i < f.dlc; ++i) std::printf("%s%u", i ? ", " : "", f.data[static_cast<std::size_t>(i)]);
  std::printf("], \"expect\": {%s}}\n", expect);
}
}  // namespace

int main() {
  drivers::VescProfile prof{drivers::VescParams{}};
  drivers::RxContext ctx;
  hal::protocol::DecodeCounters dc;
  std::array<hal::CanFrame, 2> out{};
  char buf[256];
  // Nominal 24 V: u = 12 V -> duty 0.5; u = -7.3 V -> -0.304166.. -> -0.30417 (1e-5 LSB).
  (void)prof.emit(0, {{12.0, -7.3}, true}, out);
  std::snprintf(buf, sizeof buf, "\"Duty\": %.17g", prof.last_duty(0));
  print(out[0], buf);
  std::snprintf(buf, sizeof buf, "\"Duty\": %.17g", prof.last_duty(1));
  print(out[1], buf);
  (void)prof.emit(1, {{0.0, 0.0}, false}, out);
  print(out[0], "\"Current\": 0");
  print(out[1], "\"Current\": 0");
  // The emulator's statuses: V_in 23.7 V, duty 0.5 / -0.25 applied, wheel rates 3 / -2 rad/s.
  sim::drivers::VescNodeOptions no;
  no.battery_V = 23.7;
  sim::drivers::VescNode node(no, sim::PlantParams{});
  for (const hal::CanFrame& f :
       {v::command_frame(v::kCmdSetDuty, 1, 50000), v::command_frame(v::kCmdSetDuty, 2, -25000)}) {
    (void)node.take(f);
  }
  node.commit(0, 0.0);
  node.commit(1, 0.0);
  std::vector<hal::CanFrame> st;
  node.status_frames(0.0, {3.0, -2.0}, st);
  for (const hal::CanFrame& f : st) {
    const std::uint32_t cmd = f.id >> 8U;
    const int w = static_cast<int>(f.id & 0xFFU) - 1;
    if (cmd == v::kCmdStatus) {
      const double erpm = std::trunc((w == 0 ? 3.0 : -2.0) * 60.0 / (2.0 * 3.14159265358979323846) *
                                     sim::drivers::VescNode::kErpmPerWheelRpm);
      std::snprintf(buf, sizeof buf, "\"ERPM\": %.17g, \"DutyNow\": %.17g", erpm, w == 0 ? 0.5 : -0.25);
    } else if (cmd == v::kCmdStatus4) {
      std::snprintf(buf, sizeof buf, "\"TempFet\": 25, \"TempMotor\": 25, \"PidPos\": 0");
    } else {
      std::snprintf(buf, sizeof buf, "\"InputVoltage\": 23.7, \"Tachometer\": 0, \"Reserved\": 0");
    }
    print(f, buf);
  }
  return 0;
}
