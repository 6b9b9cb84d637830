#include "firmware/runtime/cycle_log.hpp"

namespace wmr::runtime {

namespace {
constexpr char kHeader[] =
    "k,t_s,pose_fresh,pose_age,stepped,y1_m,y2_m,phi_meas_rad,yd1_m,yd2_m,e1_m,e2_m,u_a1_V,u_a2_V,u_cmd1_V,"
    "u_cmd2_V,mode,theta_hat1,theta_hat2,theta_hat3,theta_hat4,rho_hat,yhat1_m,yhat2_m,yhat_dot1_mps,"
    "yhat_dot2_mps,status,sup_state,reason,active,fault_r,fault_l,exec_us,latency_us,config_crc32\n";
}  // namespace

bool CycleCsvLog::open(const char* path) {
  close();
  file_ = std::fopen(path, "w");
  if (file_ == nullptr) return false;
  std::setvbuf(file_, buffer_, _IOFBF, sizeof buffer_);  // before any I/O (C11 7.21.5.6)
  have_last_ = false;
  flushes_ = 0;
  write_errors_ = 0;
  pending_bytes_ = 0;
  const int rc = std::fputs(kHeader, file_);
  if (rc < 0) {
    ++write_errors_;
  } else {
    pending_bytes_ = sizeof kHeader - 1U;
  }
  return true;
}

void CycleCsvLog::write(const CycleRecord& r, const CycleTiming& timing) {
  if (file_ == nullptr) return;
  const control::ControlOutput& c = r.ctrl;
  const int rc = std::fprintf(
      file_,
      "%llu,%.17g,%d,%u,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u,"
      "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u,%u,%u,%u,%u,%u,%.3f,%.3f,%lu\n",
      static_cast<unsigned long long>(r.k), r.t_s, r.pose_fresh ? 1 : 0, r.pose_age_cycles, r.stepped ? 1 : 0,
      r.meas.y_m(0), r.meas.y_m(1), r.meas.phi_rad, c.yd_m(0), c.yd_m(1), c.e_m(0), c.e_m(1), c.u_V(0), c.u_V(1),
      r.u_cmd_V(0), r.u_cmd_V(1), static_cast<unsigned>(r.mode), c.theta_hat(0), c.theta_hat(1), c.theta_hat(2),
      c.theta_hat(3), c.rho_hat, c.yhat_m(0), c.yhat_m(1), c.yhat_dot_mps(0), c.yhat_dot_mps(1),
      static_cast<unsigned>(r.step), static_cast<unsigned>(r.decision.state), static_cast<unsigned>(r.decision.reason),
      static_cast<unsigned>(r.decision.active), static_cast<unsigned>(r.driver_fault_bits[0]),
      static_cast<unsigned>(r.driver_fault_bits[1]), static_cast<double>(timing.exec_ns) * 1e-3,
      static_cast<double>(timing.wake_latency_ns) * 1e-3, static_cast<unsigned long>(config_crc_));
  if (rc < 0) {
    ++write_errors_;
  } else {
    pending_bytes_ += static_cast<std::size_t>(rc);
  }
  const bool transition = have_last_ && (r.decision.state != last_state_ || r.decision.reason != last_reason_);
  if (!have_last_) last_flush_t_s_ = r.t_s;
  const bool full = pending_bytes_ + kMaxLineBytes > kBufferBytes;  // the next line might not fit
  if (transition || full || r.t_s - last_flush_t_s_ >= kFlushEvery_s) {
    if (std::fflush(file_) != 0) ++write_errors_;
    ++flushes_;
    last_flush_t_s_ = r.t_s;
    pending_bytes_ = 0;
  }
  have_last_ = true;
  last_state_ = r.decision.state;
  last_reason_ = r.decision.reason;
}

bool CycleCsvLog::close() {
  if (file_ == nullptr) return write_errors_ == 0;
  if (std::fclose(file_) != 0) ++write_errors_;
  file_ = nullptr;
  return write_errors_ == 0;
}

void CycleCsvLog::observe(void* ctx, const CycleRecord& r, const FirmwareCycle& /*cycle*/, const CycleTiming& timing) {
  static_cast<CycleCsvLog*>(ctx)->write(r, timing);
}

}  // namespace wmr::runtime
