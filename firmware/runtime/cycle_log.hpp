// Host-side CSV log of the firmware's own view, one line per cycle (stdio, opened before the loop;
// a write is one fprintf after the timed part of the cycle, into a static 2 KiB buffer: no heap).
// Flushing: after the line of every cycle whose cycle time t_s is >= kFlushEvery_s past the last flush,
// after the line of every cycle whose supervisor state or reason differs from the previous cycle's
// (a fault transition), and whenever fewer than kMaxLineBytes are left in the buffer. So stdio never
// writes out a full buffer in the middle of a line: the file only ever ends at a line boundary (a SIGKILL
// loses at most the last second, never cuts a line), at any loop rate. One flush is a single write(2) of
// a few KB to the page cache, outside the timed part of the cycle (every 2-3 cycles: a line is ~500
// bytes). Write errors are counted; close() reports them. Doubles with 17 significant digits, so a
// log read back gives the exact values (the HIL comparison with wmr-sim relies on it).
// Columns: k,t_s,pose_fresh,pose_age,stepped,y1_m,y2_m,phi_meas_rad,yd1_m,yd2_m,e1_m,e2_m,u_a1_V,u_a2_V,
//   u_cmd1_V,u_cmd2_V,mode,theta_hat1..4,rho_hat,yhat1_m,yhat2_m,yhat_dot1_mps,yhat_dot2_mps,status,
//   sup_state,reason,active,fault_r,fault_l,exec_us,latency_us
#pragma once

#include <cstddef>
#include <cstdint>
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

  static constexpr double kFlushEvery_s = 1.0;  // cycle time between flushes at most

  [[nodiscard]] bool open(const char* path);
  // The robot configuration's fingerprint (firmware/config), written in the last column (config_crc32) of
  // every row. Set it before open().
  void set_config_fingerprint(std::uint32_t crc) { config_crc_ = crc; }
  void write(const CycleRecord& r, const CycleTiming& timing);
  // Flushes and closes; false if any write or flush failed since open().
  bool close();
  [[nodiscard]] std::uint64_t flushes() const { return flushes_; }
  [[nodiscard]] std::uint64_t write_errors() const { return write_errors_; }
  [[nodiscard]] bool is_open() const { return file_ != nullptr; }

  // CycleObserver adapter: ctx is a CycleCsvLog*.
  static void observe(void* ctx, const CycleRecord& r, const FirmwareCycle& cycle, const CycleTiming& timing);

 private:
  // 2 KiB (was 8 KiB; wmr-firmware's static RAM budget is 64 KiB, tools/size-report): two or three ~500-byte
  // lines between flushes (the `full` rule below), so one write(2) every 2-3 cycles instead of ~15.
  static constexpr std::size_t kBufferBytes = 2U * 1024U;
  // Longest possible line: 34 fields, none longer than 24 characters (%.17g of a double, %.3f of a
  // microsecond count below 1e15), plus separators: 34 * 25 = 850 bytes.
  static constexpr std::size_t kMaxLineBytes = 1024U;
  static_assert(kBufferBytes >= 2U * kMaxLineBytes);
  std::FILE* file_ = nullptr;
  bool have_last_ = false;
  double last_flush_t_s_ = 0.0;
  supervisor::SupervisorState last_state_ = supervisor::SupervisorState::kInit;
  supervisor::FaultReason last_reason_ = supervisor::FaultReason::kNone;
  std::uint64_t flushes_ = 0;
  std::uint64_t write_errors_ = 0;
  std::uint32_t config_crc_ = 0;
  std::size_t pending_bytes_ = 0;  // written into the buffer since the last flush
  char buffer_[kBufferBytes]{};    // stdio buffer given with setvbuf: no lazy malloc at the first write
};

}  // namespace wmr::runtime
