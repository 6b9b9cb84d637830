// Zero heap use in the running loop: with the counting allocator (alloc_counter.cpp) linked in, the
// control core runs 10,000 cycles after start-up and no allocation may happen. Runs on the host and,
// in the cross build, on aarch64 under qemu-user.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "firmware/control/tracking_controller.hpp"
#include "tests/cross/kinematic_loop.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {

using wmr::control::ControllerConfig;
using wmr::control::ControllerKind;
using wmr::control::ControlOutput;
using wmr::control::StepStatus;
using wmr::control::TrackingController;
using wmr::control::Trajectory;
using wmr::control::Vec2;
using wmr::control::Vec3;
using wmr::test_support::alloc_counts;

constexpr int kCycles = 10000;
constexpr double kPeriod_s = 0.02;  // 50 Hz

// Keeps the compiler from eliding an allocation whose result is otherwise unused.
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

// The shim must see every kind of heap use, or a zero count proves nothing.
TEST(AllocCounter, SeesNewMallocVectorAndEigen) {
  const auto before = alloc_counts();
  auto boxed = std::make_unique<double>(1.0);
  escape(boxed.get());
  void* raw = std::malloc(24);
  escape(raw);
  std::free(raw);
  std::vector<double> v(100, 1.0);
  escape(v.data());
  Eigen::MatrixXd dyn = Eigen::MatrixXd::Identity(8, 8);
  escape(dyn.data());
  const auto after = alloc_counts();
  EXPECT_GE(after.allocations - before.allocations, 4u);
  EXPECT_GE(after.bytes - before.bytes, sizeof(double) + 24 + 100 * sizeof(double) + 64 * sizeof(double));
  EXPECT_GE(after.frees - before.frees, 1u);
  EXPECT_LT(wmr::test_support::alloc_arena_used(), wmr::test_support::alloc_arena_capacity());
}

// The measurement the loop tests use, applied to a loop that allocates once per cycle: it must count
// every one of them (a loop test that cannot see an allocation would pass vacuously).
TEST(AllocCounter, CountsOneAllocationPerCycleOfAnAllocatingLoop) {
  const auto before = alloc_counts();
  for (int k = 0; k < kCycles; ++k) {
    std::vector<double> scratch(4, static_cast<double>(k));
    escape(scratch.data());
  }
  const auto after = alloc_counts();
  EXPECT_EQ(after.allocations - before.allocations, static_cast<std::uint64_t>(kCycles));
  EXPECT_EQ(after.frees - before.frees, static_cast<std::uint64_t>(kCycles));
}

struct LoopCase {
  const char* name;
  ControllerKind kind;
  Trajectory trajectory;
  Vec3 q0;  // initial pose [x0_m, y0_m, phi_rad]
};
void PrintTo(const LoopCase& c, std::ostream* os) { *os << c.name; }

Trajectory waypoint_trajectory() {
  static wmr::control::WaypointSpline s;  // Trajectory keeps a pointer: static, built once
  s.clear();
  const double pts[][3] = {{0.0, 0.0, 0.0}, {40.0, 4.0, 1.0}, {80.0, 6.0, 5.0}, {120.0, 0.0, 8.0}, {200.0, -3.0, 2.0}};
  for (const auto& p : pts) {
    if (s.add(p[0], Vec2{p[1], p[2]}) != wmr::control::WaypointSpline::AddResult::kOk) std::abort();
  }
  if (s.build() != wmr::control::WaypointSpline::BuildResult::kOk) std::abort();
  return Trajectory::waypoints(s);
}

std::vector<LoopCase> loop_cases() {
  return {
      {"SofbcPaper", ControllerKind::kSofbc, Trajectory::paper(), Vec3{3.0, 4.0, -0.5}},
      {"OfbcPaper", ControllerKind::kOfbc, Trajectory::paper(), Vec3{3.0, 4.0, -0.5}},
      {"SofbcCircle", ControllerKind::kSofbc, Trajectory::circle({}), Vec3{1.0, 0.5, 1.0}},
      {"SofbcFigureEight", ControllerKind::kSofbc, Trajectory::figure_eight({}), Vec3{0.5, -0.5, 0.0}},
      {"OfbcLine", ControllerKind::kOfbc, Trajectory::line({}), Vec3{0.0, 1.0, 0.3}},
      {"SofbcWaypoints", ControllerKind::kSofbc, waypoint_trajectory(), Vec3{0.5, 0.5, 0.0}},
  };
}

class ZeroHeapLoop : public ::testing::TestWithParam<LoopCase> {};

// 10,000 closed-loop cycles of TrackingController::step after the first (start-up) step: no allocation,
// every step ok, a finite result.
TEST_P(ZeroHeapLoop, TenThousandCyclesWithoutAllocation) {
  const LoopCase& c = GetParam();
  ControllerConfig cfg;
  cfg.kind = c.kind;
  cfg.trajectory = c.trajectory;
  TrackingController controller(cfg);
  wmr::cross::KinematicPlant plant({}, c.q0);

  // Start-up: the first step initialises the observer (Section 3.1).
  ControlOutput out;
  ASSERT_EQ(controller.step(0.0, kPeriod_s, plant.measure(), out), StepStatus::kOk);
  plant.advance(kPeriod_s, out.u_V);

  const auto before = alloc_counts();
  int failed = 0;
  double sum_abs_u_V = 0.0;
  for (int k = 1; k <= kCycles; ++k) {
    const StepStatus st = controller.step(k * kPeriod_s, kPeriod_s, plant.measure(), out);
    if (st != StepStatus::kOk) ++failed;
    sum_abs_u_V += std::abs(out.u_V(0)) + std::abs(out.u_V(1));
    plant.advance(kPeriod_s, out.u_V);
  }
  const auto after = alloc_counts();

  EXPECT_EQ(after.allocations - before.allocations, 0u) << (after.bytes - before.bytes) << " bytes allocated";
  EXPECT_EQ(after.frees - before.frees, 0u);
  EXPECT_EQ(failed, 0);
  EXPECT_TRUE(std::isfinite(sum_abs_u_V));
  EXPECT_GT(sum_abs_u_V, 0.0);  // the loop really ran the controller
  EXPECT_TRUE(plant.pose().allFinite());
}

INSTANTIATE_TEST_SUITE_P(Controllers, ZeroHeapLoop, ::testing::ValuesIn(loop_cases()),
                         [](const ::testing::TestParamInfo<LoopCase>& i) { return std::string(i.param.name); });

}  // namespace
