#include "sim/closed_loop.hpp"

#include "firmware/runtime/pose_wire.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "hal/util/json_writer.hpp"
#include "sim/online_metrics.hpp"
#include "sim/wheel_encoders.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>

namespace wmr::sim {

namespace wire {

control::Measurement quantise_measurement(const control::RobotGeometry& g, const control::Measurement& m) {
  return runtime::wire_measurement(g, m);
}

Vec2 quantise_command(const Vec2& u_V) { return runtime::wire_command(u_V); }

}  // namespace wire

namespace {

class VectorSink final : public RowSink {
 public:
  explicit VectorSink(std::vector<LogRow>& rows) : rows_(rows) {}
  void row(const LogRow& r) override { rows_.push_back(r); }

 private:
  std::vector<LogRow>& rows_;
};

// The loss process of LoopPerturbation (two-state, geometric bursts).
class PoseLoss {
 public:
  explicit PoseLoss(const LoopPerturbation& p) : rng_(p.loss_seed), rate_(p.pose_loss_rate) {
    const double burst = std::max(1.0, p.pose_loss_burst_cycles);
    end_ = 1.0 / burst;
    start_ = rate_ < 1.0 ? std::min(1.0, rate_ / (burst * (1.0 - rate_))) : 1.0;
  }
  bool lost() {
    if (!(rate_ > 0.0)) return false;
    const double u = rng_.uniform();
    in_burst_ = in_burst_ ? !(u < end_) : (u < start_);
    return in_burst_;
  }

 private:
  Rng rng_;
  double rate_;
  double start_ = 0.0;
  double end_ = 1.0;
  bool in_burst_ = false;
};

}  // namespace

std::size_t run_closed_loop_streaming(Plant& plant, control::TrackingController& controller,
                                      const ClosedLoopOptions& options, MetricsAccumulator& acc, RowSink* sink) {
  std::size_t failed_steps = 0;
  const double dt = options.control_dt_s;
  const auto n = static_cast<std::size_t>(std::llround(options.tf_s / dt));
  const LoopPerturbation& pert = options.perturbation;
  const bool perturbed = pert.active();
  // Perturbed loop state: delay ring, held sample and its age, whether the last period drove.
  std::vector<control::Measurement> ring(perturbed ? pert.delay_cycles + 1 : 0);
  PoseLoss loss(pert);
  control::Measurement held{};
  bool have_pose = false;
  std::size_t age = 0;
  bool drove_last = true;
  const bool odometry = options.odometry.enabled;
  localisation::WheelOdometry odo(options.odometry.params);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    LogRow row;
    row.t_s = t;
    row.q = plant.state().q;
    row.v = plant.state().v;
    row.y_true_m = plant.output();

    control::Measurement meas = plant.measure();
    if (odometry) {
      // The drivers' counters at t_k -> the firmware's odometry -> y = h(q) (Eq. 49).
      const double cpr = options.odometry.params.counts_per_wheel_rev;
      const std::array<double, 2>& wheel = plant.state().wheel_rad;
      odo.update(encoder_counts(wheel[0], cpr), encoder_counts(wheel[1], cpr));
      const localisation::OdometryPose& o = odo.pose();
      meas = runtime::measurement_from_pose(controller.config().geometry, runtime::WirePose{o.x0_m, o.y0_m, o.phi_rad});
    } else if (options.wire_quantisation) {
      meas = wire::quantise_measurement(controller.config().geometry, meas);
    }
    bool step_now = true;
    if (perturbed) {
      ring[k % ring.size()] = meas;
      const bool arrived = k >= pert.delay_cycles;
      const bool lost = loss.lost();
      if (arrived && !lost) {
        held = ring[(k - pert.delay_cycles) % ring.size()];
        have_pose = true;
        age = 0;
      } else if (have_pose) {
        ++age;
      }
      meas = held;
      step_now = have_pose && age < pert.pose_stale_cycles;
      if (step_now && !drove_last) controller.reset(pert.controller_reset);
      drove_last = step_now;
    }
    row.y_meas_m = meas.y_m;
    row.phi_meas_rad = meas.phi_rad;

    control::ControlOutput out;
    Vec2 cmd = Vec2::Zero();
    if (step_now) {
      const control::StepStatus st = controller.step(t, dt, meas, out);
      row.status = static_cast<std::uint8_t>(st);
      if (st == control::StepStatus::kOk) {
        cmd = out.u_V;
        row.u_a_V = out.u_V;
        row.yd_m = out.yd_m;
        row.theta_hat = out.theta_hat;
        row.rho_hat = out.rho_hat;
        row.yhat_m = out.yhat_m;
        row.yhat_dot_mps = out.yhat_dot_mps;
      } else {
        ++failed_steps;
        row.yd_m = controller.config().trajectory.sample(t).position_m;
      }
    } else {
      row.yd_m = controller.config().trajectory.sample(t).position_m;
    }
    row.e_m = row.y_true_m - row.yd_m;
    if (perturbed && pert.command_step_V > 0.0) {
      for (int j = 0; j < 2; ++j) cmd(j) = pert.command_step_V * std::round(cmd(j) / pert.command_step_V);
    }
    if (options.wire_quantisation) cmd = wire::quantise_command(cmd);
    row.u_as_V = plant.advance(dt, cmd);
    acc.add(row);
    if (sink != nullptr) sink->row(row);
  }
  return failed_steps;
}

ClosedLoopResult run_closed_loop(Plant& plant, control::TrackingController& controller,
                                 const ClosedLoopOptions& options) {
  ClosedLoopResult res;
  res.rows.reserve(static_cast<std::size_t>(std::llround(options.tf_s / options.control_dt_s)));
  VectorSink sink(res.rows);
  MetricsAccumulator acc(options.control_dt_s, plant.params().u_max_V);
  res.failed_steps = run_closed_loop_streaming(plant, controller, options, acc, &sink);
  res.metrics = acc.finish();
  return res;
}

Metrics compute_metrics(const std::vector<LogRow>& rows, double dt_s, double u_max_V, double final_window_s) {
  MetricsAccumulator acc(dt_s, u_max_V, final_window_s);
  for (const LogRow& r : rows) acc.add(r);
  return acc.finish();
}

namespace {

// One number as printf's %.17g writes it (std::to_chars with a precision is specified as printf with the
// matching conversion, "C" locale: the same bytes, nan/inf included), without printf's format parsing and
// locale machinery. 17 significant digits round-trip every double: logs compare bit for bit.
constexpr int kLogDigits = 17;
constexpr std::size_t kMaxNumberChars = 32;  // -d.dddddddddddddddde-308

char* put_number(char* p, double x) {
  return std::to_chars(p, p + kMaxNumberChars, x, std::chars_format::general, kLogDigits).ptr;
}

}  // namespace

const char* log_csv_header() {
  return "t_s,x0_m,y0_m,phi_rad,v1_mps,v2_radps,y1_m,y2_m,phi_meas_rad,yd1_m,yd2_m,e1_m,e2_m,"
         "u_a1_V,u_a2_V,u_as1_V,u_as2_V,theta_hat1,theta_hat2,theta_hat3,theta_hat4,rho_hat,"
         "yhat1_m,yhat2_m,yhat_dot1_mps,yhat_dot2_mps,status\n";
}

void append_log_csv_row(std::string& s, const LogRow& r) {
  const double vals[] = {r.t_s,
                         r.q(0),
                         r.q(1),
                         r.q(2),
                         r.v(0),
                         r.v(1),
                         r.y_meas_m(0),
                         r.y_meas_m(1),
                         r.phi_meas_rad,
                         r.yd_m(0),
                         r.yd_m(1),
                         r.e_m(0),
                         r.e_m(1),
                         r.u_a_V(0),
                         r.u_a_V(1),
                         r.u_as_V(0),
                         r.u_as_V(1),
                         r.theta_hat(0),
                         r.theta_hat(1),
                         r.theta_hat(2),
                         r.theta_hat(3),
                         r.rho_hat,
                         r.yhat_m(0),
                         r.yhat_m(1),
                         r.yhat_dot_mps(0),
                         r.yhat_dot_mps(1)};
  constexpr std::size_t kValues = sizeof vals / sizeof vals[0];
  char line[kValues * (kMaxNumberChars + 1) + 8];
  char* p = line;
  for (const double v : vals) {
    p = put_number(p, v);
    *p++ = ',';
  }
  p = std::to_chars(p, line + sizeof line, static_cast<int>(r.status)).ptr;
  *p++ = '\n';
  s.append(line, static_cast<std::size_t>(p - line));
}

std::string format_log_csv(const std::vector<LogRow>& rows) {
  std::string s = log_csv_header();
  s.reserve(rows.size() * 300 + s.size());
  for (const LogRow& r : rows) append_log_csv_row(s, r);
  return s;
}

namespace {

constexpr std::size_t kLogBufferBytes = std::size_t{1} << 20;

// write(2) all of it (partial writes, EINTR); false on error.
bool write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

CsvLogWriter::~CsvLogWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    std::remove((path_ + ".tmp").c_str());
  }
}

bool CsvLogWriter::open(const std::string& path) {
  path_ = path;
  fd_ = ::open((path + ".tmp").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  failed_ = fd_ < 0;
  buf_.reserve(kLogBufferBytes + 1024);
  buf_ = log_csv_header();
  return !failed_;
}

void CsvLogWriter::flush_buffer() {
  if (!failed_ && fd_ >= 0 && !write_all(fd_, buf_.data(), buf_.size())) failed_ = true;
  buf_.clear();
}

void CsvLogWriter::row(const LogRow& r) {
  append_log_csv_row(buf_, r);
  if (buf_.size() >= kLogBufferBytes) flush_buffer();
}

bool CsvLogWriter::close() {
  if (fd_ < 0) return false;
  flush_buffer();
  if (::close(fd_) != 0) failed_ = true;
  fd_ = -1;
  const std::string tmp = path_ + ".tmp";
  if (failed_ || std::rename(tmp.c_str(), path_.c_str()) != 0) {
    std::remove(tmp.c_str());
    failed_ = true;
    return false;
  }
  return true;
}

std::string format_metrics_json(const Metrics& m, unsigned* non_finite) {
  std::string s;
  util::JsonWriter<std::string> w(s, "metrics.json");
  w.begin_object();
  w.number_pair("rms_e", m.rms_e(0), m.rms_e(1));
  w.number_pair("rms_u", m.rms_u(0), m.rms_u(1));
  w.number_pair("rms_u_sat", m.rms_u_sat(0), m.rms_u_sat(1));
  w.number_pair("rms_e_table3", m.rms_e_table3(0), m.rms_e_table3(1));
  w.number_pair("rms_u_table3", m.rms_u_table3(0), m.rms_u_table3(1));
  w.number_pair("rms_u_sat_table3", m.rms_u_sat_table3(0), m.rms_u_sat_table3(1));
  w.number_pair("e_max", m.e_max(0), m.e_max(1));
  w.number_pair("e_final", m.e_final(0), m.e_final(1));
  w.number_pair("u_peak", m.u_peak(0), m.u_peak(1));
  w.number("saturated_fraction", m.saturated_fraction);
  w.number("t_final", m.t_final);
  // Bad gains (sim/online_metrics.hpp): the flags and the numbers behind them.
  w.boolean("diverged", m.diverged);
  w.number("error_at_settle_m", m.error_at_settle_m);
  w.number("error_max_after_settle_m", m.error_max_after_settle_m);
  w.number("divergence_bound_m", m.divergence_bound_m);
  w.boolean("chatter_at_limit", m.chatter_at_limit);
  w.number("chatter_sign_changes_per_s", m.chatter_sign_changes_per_s);
  w.boolean("estimate_runaway", m.estimate_runaway);
  w.number("estimate_at_settle", m.estimate_at_settle);
  w.number("estimate_final", m.estimate_final);
  if (m.has_odometry) {
    w.number("odometry_drift_max_m", m.odometry_drift_max_m);
    w.number("odometry_drift_final_m", m.odometry_drift_final_m);
  }
  w.finish();
  if (non_finite != nullptr) *non_finite = w.non_finite();
  return s;
}

bool write_text_file(const std::string& path, const std::string& text) {
  // Temporary file + rename: a reader never sees a half-written file; a failure keeps the old one.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.flush();
    if (!f) {
      std::remove(tmp.c_str());
      return false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace wmr::sim
