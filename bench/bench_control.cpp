// One SOFBC step and one OFBC step (Google Benchmark). Run with
//   build/release/bench/wmr_bench_control --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
// and read the median. The state is advanced each iteration (a real closed-loop-like sequence), so the
// compiler cannot hoist the work out of the loop.
#include <benchmark/benchmark.h>

#include "firmware/control/ofbc.hpp"
#include "firmware/control/sofbc.hpp"
#include "firmware/control/trajectory.hpp"

namespace {

using namespace wmr::control;
constexpr double kDt_s = 0.02;

void BM_SofbcStep(benchmark::State& st) {
  const SofbcConfig config{SofbcGains::paper_comparison(), RobotGeometry{}};
  Measurement m{Vec2{50.0, 20.0}, -3.0};
  SofbcState s = sofbc_initial_state(config.gains, m);
  const ReferenceSample ref = Trajectory::paper().sample(1.0);
  SofbcOutput out;
  for (auto _ : st) {
    m.y_m(0) -= 1e-4;  // a moving measurement
    benchmark::DoNotOptimize(sofbc_step(config, s, m, ref, kDt_s, out));
    benchmark::DoNotOptimize(out.u_V);
  }
}
BENCHMARK(BM_SofbcStep);

void BM_OfbcStep(benchmark::State& st) {
  const OfbcConfig config{};
  Measurement m{Vec2{50.0, 20.0}, -3.0};
  OfbcState s = ofbc_initial_state(config.gains, m);
  const ReferenceSample ref = Trajectory::paper().sample(1.0);
  OfbcOutput out;
  for (auto _ : st) {
    m.y_m(0) -= 1e-4;
    benchmark::DoNotOptimize(ofbc_step(config, s, m, ref, kDt_s, out));
    benchmark::DoNotOptimize(out.u_V);
  }
}
BENCHMARK(BM_OfbcStep);

void BM_PaperTrajectorySample(benchmark::State& st) {
  const Trajectory tr = Trajectory::paper();
  double t = 0.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(tr.sample(t));
    t += kDt_s;
  }
}
BENCHMARK(BM_PaperTrajectorySample);

}  // namespace

BENCHMARK_MAIN();
