// In-process closed loop: the control core (firmware/control TrackingController) at a fixed period
// driving the emulated plant, and the Table III metrics (Eqs. 57-58, e_M, e_f). Used by wmr-sim, the
// tests and (later) the HIL comparison: a lockstep run over a bus with the same options must give the
// same rows.
//
// One period k (t_k = k dt):  meas = plant.measure()            (y_k, phi_k at t_k)
//                             [wire quantisation of meas]
//                             controller.step(t_k, dt, meas) -> u_a,k (unsaturated)
//                             [wire quantisation of u_a,k]
//                             plant.advance(dt, u_a,k)          (driver clamps to u_as,k, ZOH)
// The row logged for k holds the state at t_k and the command of period k.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "firmware/control/tracking_controller.hpp"
#include "firmware/localisation/wheel_odometry.hpp"
#include "sim/plant.hpp"

namespace wmr::sim {

using control::Vec4;

// Quantisation the CAN frames impose, applied to both directions when ClosedLoopOptions::wire_quantisation
// is set. These delegate to firmware/runtime/pose_wire.hpp, the single definition of the wire round trip
// (hal/protocol/wmr.dbc): the localisation node sends P_0 = y - L [cos phi, sin phi] in 0.1 mm steps and
// phi in 1e-6 rad steps, the firmware rebuilds y (Eq. 49); commands go as 1 mV steps clamped to the DBC
// range +-24 V. So an in-process run with wire quantisation equals a lockstep run over a bus bit for bit.
namespace wire {
[[nodiscard]] control::Measurement quantise_measurement(const control::RobotGeometry& g, const control::Measurement& m);
[[nodiscard]] Vec2 quantise_command(const Vec2& u_V);
}  // namespace wire

// Perturbations of the loop between plant and controller (wmr-campaign). The defaults change nothing:
// with them the loop is exactly the one above (same rows, bit for bit). With them, period k becomes:
//   meas_k = plant.measure()                       (always drawn: the noise sequence does not change)
//   arriving = meas_{k - delay_cycles}             (transport delay the firmware cannot see; none yet for k < delay)
//   lost_k from a two-state (Gilbert) loss process: a good sample starts a loss burst with probability
//     s = rate / (burst (1 - rate)) (clipped to 1), a lost one ends it with probability 1 / burst, so the
//     long-run loss fraction is `pose_loss_rate` and bursts are geometric with mean `pose_loss_burst_cycles`;
//     one uniform draw per period from its own Rng (`loss_seed`), none when the rate is 0;
//   the firmware's policy (firmware/runtime/firmware_cycle.hpp, supervisor pose_stale): a received sample is
//   held; while its age (periods since it arrived) is < pose_stale_cycles the controller steps on the held
//   sample; from then on 0 V (FAULT pose_stale) and, when a sample arrives again, the controller is reset
//   as controller_reset says (full / observer: a fresh observer; none: no reset) before it steps. Before the first sample: 0 V (kInit). A period that does not step
//   logs u_a = 0 and status 0.
//   u_a is rounded to multiples of command_step_V (0: off) before the wire quantisation and the drivers
//   (the log keeps u_a as computed).
struct LoopPerturbation {
  unsigned delay_cycles = 0;
  double pose_loss_rate = 0.0;          // [0, 1)
  double pose_loss_burst_cycles = 1.0;  // >= 1
  unsigned pose_stale_cycles = 3;       // supervisor default (SupervisorConfig::pose_stale_cycles)
  double command_step_V = 0.0;
  std::uint64_t loss_seed = 0;
  // What resuming after a gap resets (the firmware's [supervisor] controller_reset; its default).
  control::ControllerReset controller_reset = control::ControllerReset::kObserver;
  [[nodiscard]] bool active() const { return delay_cycles != 0 || pose_loss_rate > 0.0 || command_step_V > 0.0; }
};

// Wheel odometry as the pose source ([localisation] source = odometry): the controller's measurement is
// the firmware's WheelOdometry (firmware/localisation/wheel_odometry.hpp) of the emulated drivers' position
// counters (sim/wheel_encoders.hpp: the plant's wheel angles, trapezoidal per sub-step, quantised to
// params.counts_per_wheel_rev and wrapped to 32 bits), y = h(q) by Eq. 49; the localisation's noisy
// measurement is still drawn every period (the same random sequence) and not used. With
// wire_quantisation this is the lockstep run over the bus bit for bit (native profile).
struct OdometryLoop {
  bool enabled = false;
  localisation::OdometryParams params{};
};

struct ClosedLoopOptions {
  double tf_s = 140.0;         // run length T_f; rows at t_k = k dt for k = 0 .. round(tf/dt) - 1
  double control_dt_s = 0.02;  // controller period (50 Hz)
  bool wire_quantisation = false;
  LoopPerturbation perturbation{};
  OdometryLoop odometry{};
};

struct LogRow {
  double t_s = 0.0;
  Vec3 q = Vec3::Zero();         // true pose at t_k
  Vec2 v = Vec2::Zero();         // true pseudo-velocities at t_k
  Vec2 y_meas_m = Vec2::Zero();  // what the controller got (noisy, maybe quantised)
  double phi_meas_rad = 0.0;
  Vec2 y_true_m = Vec2::Zero();   // h(q) at t_k
  Vec2 yd_m = Vec2::Zero();       // y_d(t_k)
  Vec2 e_m = Vec2::Zero();        // h(q) - y_d: the true tracking error (metrics use this)
  Vec2 u_a_V = Vec2::Zero();      // controller command u_a as computed (unsaturated, before the wire)
  Vec2 u_as_V = Vec2::Zero();     // applied by the drivers
  Vec4 theta_hat = Vec4::Zero();  // at t_k
  double rho_hat = 0.0;
  Vec2 yhat_m = Vec2::Zero();  // observer estimate at t_k
  Vec2 yhat_dot_mps = Vec2::Zero();
  std::uint8_t status = 0;  // control::StepStatus of the step (0 = ok; otherwise 0 V was sent)
};

// Table III indices; each Vec2 is [output/wheel 1, output/wheel 2]. Every field starts at 0: an empty
// run (no rows) has all metrics 0 and t_final 0 (sums and maxima over no samples; T_f = 0). A non-finite
// sample (a NaN error or command in the log) makes the metrics that use it NaN, never silently skipped;
// metrics.json then holds null for them (and a warning goes to stderr).
struct Metrics {
  Vec2 rms_e = Vec2::Zero();         // literal Eq. 57: sqrt(1/T_f sum e_k^2 dt)
  Vec2 rms_u = Vec2::Zero();         // literal Eq. 58 on u_a
  Vec2 rms_u_sat = Vec2::Zero();     // literal Eq. 58 on u_as
  Vec2 rms_e_table3 = Vec2::Zero();  // Table III convention: sqrt(sum e_k^2 / T_f)  (= sqrt(1/dt) * literal)
  Vec2 rms_u_table3 = Vec2::Zero();
  Vec2 rms_u_sat_table3 = Vec2::Zero();
  Vec2 e_max = Vec2::Zero();        // e_M = max |e|
  Vec2 e_final = Vec2::Zero();      // e_f = max |e| over the last final_window_s
  Vec2 u_peak = Vec2::Zero();       // max |u_a| (unsaturated)
  double saturated_fraction = 0.0;  // share of samples with any |u_a| > u_max or clipped at the command limit
  double t_final = 0.0;             // T_f = rows * dt
  // Bad gains (sim/online_metrics.hpp describes the rules and their parameters).
  bool diverged = false;                    // |e| grew past the bound after the settling time (or went non-finite)
  double error_at_settle_m = 0.0;           // max_j |e_j| at the first sample at or after the settling time
  double error_max_after_settle_m = 0.0;    // max over the samples after it
  double divergence_bound_m = 0.0;          // the bound the latter was compared with
  bool chatter_at_limit = false;            // sign changes of u_a near the limit faster than the threshold
  double chatter_sign_changes_per_s = 0.0;  // the larger of the two wheels'
  bool estimate_runaway = false;            // the adaptive estimates (theta_hat, rho_hat) ran away
  double estimate_at_settle = 0.0;          // max(|theta_hat|_inf, |rho_hat|) at the settling time
  double estimate_final = 0.0;              // ... at the last sample
  // Odometry drift (pose source odometry): |y_meas - y_true| (m), the controller's pose against the truth.
  bool has_odometry = false;
  double odometry_drift_max_m = 0.0;
  double odometry_drift_final_m = 0.0;  // at the last sample
};

struct ClosedLoopResult {
  std::vector<LogRow> rows;
  Metrics metrics{};
  std::size_t failed_steps = 0;  // controller steps that returned an error (0 V sent)
};

// Run the loop for options.tf_s. The controller is used as given (reset() it for a fresh run).
// Keeps every row (tests, small runs); metrics as compute_metrics(rows).
[[nodiscard]] ClosedLoopResult run_closed_loop(Plant& plant, control::TrackingController& controller,
                                               const ClosedLoopOptions& options);

// Where a streamed run puts its rows (one call per period, in order; nothing is kept).
class RowSink {
 public:
  virtual ~RowSink() = default;
  virtual void row(const LogRow& r) = 0;
};

class MetricsAccumulator;  // sim/online_metrics.hpp

// The same loop, streaming: every row goes to acc (online metrics, sim/online_metrics.hpp) and, when
// given, to sink; memory O(1) in T_f. Returns the number of failed controller steps.
std::size_t run_closed_loop_streaming(Plant& plant, control::TrackingController& controller,
                                      const ClosedLoopOptions& options, MetricsAccumulator& acc,
                                      RowSink* sink = nullptr);

[[nodiscard]] Metrics compute_metrics(const std::vector<LogRow>& rows, double dt_s, double u_max_V,
                                      double final_window_s = 5.0);

// CSV with a header line; one line per row. Byte-identical for identical rows.
[[nodiscard]] std::string format_log_csv(const std::vector<LogRow>& rows);
[[nodiscard]] const char* log_csv_header();                // the header line, with its '\n'
void append_log_csv_row(std::string& s, const LogRow& r);  // one line, with its '\n'

// log.csv written while the run goes: rows formatted as format_log_csv() (the same bytes) into a 1 MiB
// buffer and written to PATH.tmp with checked writes; close() flushes, checks and renames to PATH. A
// failed write or close leaves no PATH (the old one, if any, stays) and close() returns false.
class CsvLogWriter final : public RowSink {
 public:
  CsvLogWriter() = default;
  CsvLogWriter(const CsvLogWriter&) = delete;
  CsvLogWriter& operator=(const CsvLogWriter&) = delete;
  ~CsvLogWriter() override;
  [[nodiscard]] bool open(const std::string& path);  // writes the header
  void row(const LogRow& r) override;
  [[nodiscard]] bool close();
  [[nodiscard]] bool failed() const { return failed_; }

 private:
  void flush_buffer();
  std::string path_;
  std::string buf_;
  int fd_ = -1;
  bool failed_ = false;
};
// metrics.json: always valid JSON; a non-finite metric is written as null with a warning on stderr
// naming it. non_finite (optional) receives how many values were written as null.
[[nodiscard]] std::string format_metrics_json(const Metrics& m, unsigned* non_finite = nullptr);
// Write text to a file; returns false on failure.
[[nodiscard]] bool write_text_file(const std::string& path, const std::string& text);

}  // namespace wmr::sim
