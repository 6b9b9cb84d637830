// The firmware's CANopen master (firmware/drivers/cia402_profile.*) and two emulated CiA 402 drives
// (sim/drivers/cia402_drive.*) in one process, in lockstep over an ideal bus, at any loop rate: the harness of
// tests/cia402/cia402_profile_test.cpp and cia402_interop_test.cpp.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "firmware/drivers/cia402_profile.hpp"
#include "sim/drivers/cia402_drive.hpp"

namespace wmr::drivers::test {

namespace co = hal::canopen;
using sim::drivers::Cia402Drive;
using sim::drivers::Cia402DriveOptions;
using Frames = std::vector<hal::CanFrame>;

inline constexpr double kPeriod_s = 0.02;
inline constexpr std::uint8_t kRight = 5;  // the profile's default node ids
inline constexpr std::uint8_t kLeft = 6;
inline constexpr std::uint64_t kFirmwareHeartbeatEvery = kCia402MasterHeartbeatEveryCycles;  // as wmr-firmware
inline constexpr std::uint32_t kFirmwareHeartbeatId = 0x704;
inline constexpr std::uint32_t kPoseHeadingId = 0x301;

inline Cia402DriveOptions drive_opts(std::uint8_t node) {
  Cia402DriveOptions o;
  o.node_id = node;
  return o;
}

// The master's parameters at a loop rate (the firmware's heartbeat every kFirmwareHeartbeatEvery cycles).
inline Cia402Params params_at(double rate_hz) {
  Cia402Params p;
  p.period_s = 1.0 / rate_hz;
  p.master_heartbeat_period_s = p.period_s * static_cast<double>(kFirmwareHeartbeatEvery);
  return p;
}

// Lockstep over an ideal bus: SYNC(k) -> drives (timers, TPDOs) + the localisation's PoseHeading(k) (+ any
// injected frames) -> master take() -> emit(k) -> drives; the firmware's heartbeat every kFirmwareHeartbeatEvery
// cycles.
struct Cia402Loop {
  explicit Cia402Loop(Cia402DriveOptions r = drive_opts(kRight), Cia402DriveOptions l = drive_opts(kLeft),
                      Cia402Params p = {})
      : master(p), drives{Cia402Drive(r), Cia402Drive(l)}, period_s(p.period_s) {
    for (Cia402Drive& d : drives) d.power_on(0.0, bus);  // boot-ups before the master listens: lost
    bus.clear();
  }
  Cia402Profile master;
  std::array<Cia402Drive, 2> drives;
  double period_s;
  Frames bus;            // frames from the drives for the master's next cycle
  Frames sent;           // what the master sent in the last cycle
  Frames inject;         // frames of a third node, read by the master in the next cycle after the drives' frames
  Frames inject_drives;  // frames of a third node, read by the drives after the master's frames of the cycle
  std::uint64_t k = 0;
  bool drop_sdo_responses = false;
  bool firmware_heartbeat = true;
  DriverCommand cmd{{6.0, -3.0}, true};
  hal::protocol::DecodeCounters decode{};
  unsigned answer = 0;
  std::uint64_t emcys_seen = 0;         // EMCY frames of the two drives (any code)
  std::uint64_t emcys_sync_length = 0;  // of them 0x8240
  std::uint64_t emcys_after_ready = 0;

  [[nodiscard]] double t() const { return static_cast<double>(k) * period_s; }
  void to_drives(const hal::CanFrame& f) {
    for (Cia402Drive& d : drives) {
      Frames out;
      d.on_frame(f, t(), out);
      for (const hal::CanFrame& o : out) {
        if (drop_sdo_responses && o.id >= co::kCobSdoTxBase && o.id < co::kCobSdoTxBase + 0x80) continue;
        bus.push_back(o);
      }
    }
  }
  void cycle() {
    const hal::CanFrame sync = master.producer_sync(k);
    to_drives(sync);
    for (Cia402Drive& d : drives) d.on_sync(sync, t(), bus);
    hal::CanFrame pose = co::std_frame(kPoseHeadingId, 7);
    pose.data[4] = static_cast<std::uint8_t>(k & 0xFFU);
    bus.push_back(pose);
    // Every frame on the bus reaches every node: the drives see the pose too (their RPDO2 id for node 1).
    to_drives(pose);
    for (const hal::CanFrame& f : inject) bus.push_back(f);
    inject.clear();
    RxContext ctx;
    ctx.k = k;
    ctx.counters_track_k = true;
    answer = 0;
    for (const hal::CanFrame& f : bus) {
      for (const Cia402Drive& d : drives) {
        if (f.id == co::kCobEmcyBase + d.options().node_id && f.dlc == 8) {
          ++emcys_seen;
          if (co::le16(f, 0) == co::kEmcySyncLength) ++emcys_sync_length;
          if (master.ready()) ++emcys_after_ready;
        }
      }
      answer |= master.answer_bits(f, k);
      (void)master.take(f, ctx, decode);
    }
    bus.clear();
    std::array<hal::CanFrame, kMaxDriverFramesOut> out{};
    const std::size_t n = master.emit(k, cmd, out);
    sent.assign(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
    for (const hal::CanFrame& f : sent) to_drives(f);
    for (const hal::CanFrame& f : inject_drives) to_drives(f);
    inject_drives.clear();
    if (firmware_heartbeat && k % kFirmwareHeartbeatEvery == 0) {
      hal::CanFrame hb = co::std_frame(kFirmwareHeartbeatId, 1);
      hb.data[0] = static_cast<std::uint8_t>(co::NmtState::kOperational);
      to_drives(hb);
    }
    ++k;
  }
  // Runs until both drives are ready (or n cycles); returns the cycles taken.
  std::uint64_t until_ready(std::uint64_t n = 200) {
    const std::uint64_t k0 = k;
    while (!master.ready() && k - k0 < n) cycle();
    return k - k0;
  }
  [[nodiscard]] const hal::CanFrame* sent_to(std::uint32_t id) const {
    for (const hal::CanFrame& f : sent) {
      if (f.id == id) return &f;
    }
    return nullptr;
  }
  [[nodiscard]] bool any_applied_mismatch() const {
    return master.health(0, k).applied_mismatch || master.health(1, k).applied_mismatch;
  }
  [[nodiscard]] bool any_fault() const {
    return master.fault(0).kind != Cia402FaultKind::kNone || master.fault(1).kind != Cia402FaultKind::kNone;
  }
};

}  // namespace wmr::drivers::test
