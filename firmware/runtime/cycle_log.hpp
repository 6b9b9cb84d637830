// Host-side CSV log of the firmware's own view, one line per cycle (stdio, opened before the loop;
// a write is one fprintf after the timed part of the cycle). Doubles with 17 significant digits, so a
// log read back gives the exact values (the HIL comparison with wmr-sim relies on it).
// Columns: k,t_s,pose_fresh,pose_age,stepped,y1_m,y2_m,phi_meas_rad,yd1_m,yd2_m,e1_m,e2_m,u_a1_V,u_a2_V,
//   u_cmd1_V,u_cmd2_V,mode,theta_hat1..4,rho_hat,yhat1_m,yhat2_m,yhat_dot1_mps,yhat_dot2_mps,status,
//   sup_state,reason,active,fault_r,fault_l,exec_us,latency_us
#pragma once

#include <cstddef>
#include <cstdio>

#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"

namespace wmr::runtime {

class CycleCsvLog {
 public:
  CycleCsvLog() = default;
  CycleCsvLog(const CycleCsvLog&) = delete;
  CycleCsvLog& operator=(const CycleCsvLog&) = delete;
  ~CycleCsvLog() { close(); }

  [[nodiscard]] bool open(const char* path);
  void write(const CycleRecord& r, const CycleTiming& timing);
  void close();
  [[nodiscard]] bool is_open() const { return file_ != nullptr; }

  // CycleObserver adapter: ctx is a CycleCsvLog*.
  static void observe(void* ctx, const CycleRecord& r, const FirmwareCycle& cycle, const CycleTiming& timing);

 private:
  static constexpr std::size_t kBufferBytes = 1U << 16U;
  std::FILE* file_ = nullptr;
  char buffer_[kBufferBytes]{};  // stdio buffer given with setvbuf: no lazy malloc at the first write
};

}  // namespace wmr::runtime
