#include "sim/node/emulator_node.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <span>

#include "firmware/runtime/pose_wire.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/spin_wait.hpp"

namespace wmr::sim::node {

namespace proto = hal::protocol;

namespace {

constexpr double kTimeEps_s = 1e-9;           // comparisons of emulator times that are sums of periods
constexpr std::uint64_t kHeartbeatEvery = 5;  // periods (100 ms at 50 Hz)
constexpr std::uint64_t kMaxDrainPerTick =
    100000;  // real time: frames read per 1 ms tick at most (a bound, not a queue)
// Real time: a ConfigFingerprint frame within this many periods of its slot is the firmware's (both sides
// count periods from the first Sync; the margin covers scheduling delays of a loaded host).
constexpr std::uint64_t kFingerprintSlotTolerancePeriods = 5;
constexpr double kDriverLimit_V = 24.0;  // DBC range of AppliedVoltage
// A command conflict holds the driver at 0 V for this many periods after the last conflicting frame (the
// command watchdog's 100 ms at 50 Hz), and a valid command up to this many counters behind the reference
// is one (the E2E window: e2e::Config::max_delta).
constexpr std::uint64_t kConflictHoldPeriods = 5;
constexpr std::uint8_t kConflictBehindCounters = 5;

hal::CanFrame encode_or_empty(const auto& msg, EmulatorCounters& c) {
  hal::CanFrame f;
  if (proto::encode(msg, f) != proto::CodecStatus::kOk) {
    ++c.send_failures;
    f = hal::CanFrame{};
    f.dlc = 0xFF;  // marker: not sent
  }
  return f;
}

}  // namespace

Emulator::Emulator(Plant& plant, const control::Trajectory& trajectory, const EmulatorOptions& options)
    : plant_(plant), trajectory_(trajectory), options_(options) {
  if (options.driver_profile == wmr::drivers::ProfileKind::kVesc) vesc_.emplace(options.vesc, plant.params());
  // Real time: synchronous RPDO data act at the next SYNC (CiA 301); lockstep: at once, so the command of
  // cycle k acts over [t_k, t_k+1) as the native drivers' does.
  if (options.driver_profile == wmr::drivers::ProfileKind::kCia402) {
    cia402_.emplace(options.cia402, options.mode == EmulatorMode::kRealtime);
  }
  fp_watch_ = FingerprintWatch(options.config_fingerprint, runtime::kConfigFingerprintEveryCycles,
                               options.mode == EmulatorMode::kLockstep ? 0 : kFingerprintSlotTolerancePeriods);
}

void Emulator::take_fingerprint(const hal::CanFrame& f, std::uint64_t c) {
  proto::ConfigFingerprint m;
  if (proto::decode(f, m, counters_.decode) != proto::CodecStatus::kOk) return;
  const std::uint64_t unexpected_before = fp_watch_.unexpected();
  note_fingerprint(fp_watch_.on_frame(m.crc, m.rate_hz, c));
  counters_.config_fingerprint_unexpected += fp_watch_.unexpected() - unexpected_before;
}

void Emulator::note_fingerprint(FingerprintWatch::Settled s) {
  if (s == FingerprintWatch::Settled::kNone) return;
  counters_.config_fingerprints = fp_watch_.frames();
  counters_.last_config_fingerprint = fp_watch_.last();
  if (!options_.check_config_fingerprint || s != FingerprintWatch::Settled::kMismatch) return;
  if (counters_.config_fingerprint_mismatches == 0) {
    std::fprintf(stderr,
                 "wmr-emulator: warning: the firmware runs configuration 0x%08x (%u Hz), this emulator 0x%08x: "
                 "not the same robot configuration\n",
                 fp_watch_.last(), static_cast<unsigned>(fp_watch_.last_rate_hz()), options_.config_fingerprint);
  }
  ++counters_.config_fingerprint_mismatches;
}

void Emulator::take_cia402(hal::CanBus& bus, const hal::CanFrame& f, double t_s, unsigned& rpdo_mask) {
  std::vector<hal::CanFrame> replies;
  rpdo_mask = cia402_->take(f, t_s, replies);
  if (rpdo_mask != 0U) ++counters_.commands;
  for (int i = 0; i < 2; ++i) {
    if ((rpdo_mask & (1U << i)) != 0U) {
      drivers_[i].last_cmd_t = t_s;
      drivers_[i].cmd_seen = true;
      drivers_[i].cmd_V = cia402_->target_wheel_torque_Nm(i) / plant_.params().ka1_Nm_per_V;
    }
  }
  if (!replies.empty()) send_all(bus, replies);
}

std::array<double, 2> Emulator::wheel_rates() const {
  // X1 v (Eq. 48): the wheel rates, right and left.
  const PlantParams& p = plant_.params();
  const Vec2 v = plant_.state().v;
  return {(v(0) + p.half_track_m * v(1)) / p.wheel_radius_m, (v(0) - p.half_track_m * v(1)) / p.wheel_radius_m};
}

unsigned Emulator::take_vesc(const hal::CanFrame& f) {
  const int w = vesc_->take(f);
  if (w < 0) return 0U;
  ++counters_.commands;
  return w == 2 ? 3U : 1U << static_cast<unsigned>(w);
}

bool Emulator::faulted(int i, double t) const {
  if (options_.fault_at_s < 0.0 || t < options_.fault_at_s - kTimeEps_s) return false;
  if (options_.fault_clear_s >= 0.0 && t >= options_.fault_clear_s - kTimeEps_s) return false;
  return (options_.fault_driver & (1 << i)) != 0;
}

bool Emulator::conflicted(int i, double t) const {
  const Driver& d = drivers_[i];
  if (!d.conflict) return false;
  const auto now_period = static_cast<std::uint64_t>(std::max(0.0, std::floor(t / options_.period_s + kTimeEps_s)));
  return now_period < d.conflict_period + kConflictHoldPeriods;
}

std::uint8_t Emulator::status_bits(int i, double t) const {
  if (cia402_) {
    return cia402_->drive(i).state() == hal::canopen::DriveState::kFault ? proto::kFaultInternal : std::uint8_t{0};
  }
  std::uint8_t b = faulted(i, t) ? options_.fault_bits : 0;
  if (conflicted(i, t)) b |= proto::kFaultCommandConflict;
  if (t - drivers_[i].last_cmd_t > options_.watchdog_s + kTimeEps_s) b |= proto::kStatusWatchdogTripped;
  return b;
}

Vec2 Emulator::applied(double t) const {
  Vec2 u = Vec2::Zero();
  if (cia402_) {
    // A torque source: the voltage equivalent tau / ka1 of what the drives apply (for logs; the plant gets
    // the torque itself, integrate()).
    for (int i = 0; i < 2; ++i) u(i) = cia402_->wheel_torque_Nm(i) / plant_.params().ka1_Nm_per_V;
    return u;
  }
  if (vesc_) {
    // A VESC knows nothing of the native EStop / fault injection: duty * V_in, or coasting when released.
    const std::array<double, 2> rate = wheel_rates();
    for (int i = 0; i < 2; ++i) u(i) = vesc_->applied_V(i, t, rate[static_cast<std::size_t>(i)]);
    return u;
  }
  for (int i = 0; i < 2; ++i) {
    const bool watchdog = t - drivers_[i].last_cmd_t > options_.watchdog_s + kTimeEps_s;
    if (!estop_latched_ && !faulted(i, t) && !conflicted(i, t) && !watchdog) u(i) = drivers_[i].cmd_V;
    if (options_.applied_offset_at_s >= 0.0 && t >= options_.applied_offset_at_s - kTimeEps_s &&
        (options_.applied_offset_driver & (1 << i)) != 0) {
      u(i) = std::clamp(u(i) + options_.applied_offset_V, -kDriverLimit_V, kDriverLimit_V);
    }
  }
  return u;
}

double Emulator::counter_angle_rad(int wheel) const {
  const double a = plant_.state().wheel_rad[static_cast<std::size_t>(wheel)];
  return options_.counter_inverted[static_cast<std::size_t>(wheel)] ? -a : a;
}

void Emulator::integrate(double dt, const Vec2& u) {
  if (cia402_) {
    // The drives' supply is the paper's driver limit (24 V): their current loop realises the torque exactly
    // while the back-EMF leaves headroom (no back-EMF term), and cannot beyond (a real drive's speed limit).
    plant_.advance_torque(dt, Vec2{cia402_->wheel_torque_Nm(0), cia402_->wheel_torque_Nm(1)}, plant_.params().u_max_V);
  } else {
    plant_.advance(dt, u);
  }
  // Encoders: the plant's wheel angles (X1 v of Eq. 48 over every sub-step), sim/wheel_encoders.hpp.
  if (vesc_) {
    for (int i = 0; i < 2; ++i) {
      vesc_->set_tachometer(i, encoder_counts(counter_angle_rad(i), options_.vesc_counts_per_wheel_rev));
    }
  }
}

void Emulator::build_answer(std::uint64_t k, double t, std::vector<hal::CanFrame>& out, EmulatorRow& row) {
  out.clear();
  row = EmulatorRow{};
  row.k = k;
  row.t_s = t;
  row.q = plant_.state().q;
  row.v = plant_.state().v;
  row.y_true_m = plant_.output();
  row.yd_m = trajectory_.sample(t).position_m;
  row.e_m = row.y_true_m - row.yd_m;
  const control::Measurement meas = plant_.measure();  // one draw per period, as the in-process loop

  if (cia402_ && options_.mode == EmulatorMode::kLockstep) {
    // The drives at SYNC(k): heartbeats, EMCY, injected faults first (TPDO1 after the pose, below).
    cia402_->set_wheel_angles(counter_angle_rad(0), counter_angle_rad(1));
    cia402_->tick(t, out);
  }
  if (k % kHeartbeatEvery == 0) {
    if (!vesc_ && !cia402_) {
      out.push_back(
          encode_or_empty(proto::Heartbeat{proto::NodeId::kDriverRight, proto::NodeState::kOperational}, counters_));
      out.push_back(
          encode_or_empty(proto::Heartbeat{proto::NodeId::kDriverLeft, proto::NodeState::kOperational}, counters_));
    }
    if (options_.localisation) {
      out.push_back(
          encode_or_empty(proto::Heartbeat{proto::NodeId::kLocalisation, proto::NodeState::kOperational}, counters_));
    }
  }
  if (options_.estop_at_s >= 0.0 && !estop_sent_ && t >= options_.estop_at_s - kTimeEps_s) {
    out.push_back(encode_or_empty(proto::EStop{proto::EStopReason::kTest, estop_counter_++}, counters_));
    estop_sent_ = true;
    estop_latched_ = true;  // the drivers see the EStop too
  }
  if (options_.reset_at_s >= 0.0 && !reset_sent_ && t >= options_.reset_at_s - kTimeEps_s) {
    // An operator's reset answers the firmware's current challenge (the nonce of its latched EStop).
    out.push_back(encode_or_empty(proto::EStopReset{reset_counter_++, challenge_nonce_}, counters_));
    reset_sent_ = true;
    estop_latched_ = false;
    have_challenge_ = false;
  }
  const bool silent = options_.pose_stop_s >= 0.0 && t >= options_.pose_stop_s - kTimeEps_s &&
                      !(options_.pose_resume_s >= 0.0 && t >= options_.pose_resume_s - kTimeEps_s);
  const std::uint8_t c =
      options_.mode == EmulatorMode::kLockstep ? static_cast<std::uint8_t>(k & 0xFFU) : pose_counter_++;
  if (!silent && options_.pose_out) {
    const runtime::WirePose p = runtime::pose_from_measurement(plant_.params().geometry(), meas);
    options_.pose_out(t, p.x0_m, p.y0_m, p.phi_rad);
  }
  if (!silent && options_.localisation) {
    const runtime::WirePose pose = runtime::pose_from_measurement(plant_.params().geometry(), meas);
    out.push_back(encode_or_empty(proto::PoseXY{pose.x0_m, pose.y0_m, c}, counters_));
    out.push_back(encode_or_empty(proto::PoseHeading{pose.phi_rad, c, 100}, counters_));
    row.pose_sent = true;
  }
  const Vec2 u_now = applied(t);
  row.status_bits_r = status_bits(0, t);
  row.status_bits_l = status_bits(1, t);
  // StatusCounter c: AppliedVoltage is the output under the command of cycle c-1. Lockstep: c = k (the
  // plant ran under command k-1 up to t_k). Real time: the counter of the last accepted command + 1.
  auto status_counter = [&](int i) {
    if (options_.mode == EmulatorMode::kLockstep) return c;
    return drivers_[i].cmd_seen ? static_cast<std::uint8_t>(drivers_[i].cmd_counter + 1U) : std::uint8_t{0};
  };
  if (cia402_) {
    // Lockstep: TPDO1 of both drives last (the firmware's answer_mask). Real time: on the SYNC itself.
    if (options_.mode == EmulatorMode::kLockstep) cia402_->on_sync(cia402_sync_, t, out);
    row.estop = estop_latched_;
    return;
  }
  if (vesc_) {
    // Lockstep: the VESC statuses answer every Sync (STATUS_5 of both wheels last). Real time: sent on
    // their own schedule (vesc.status_rate_hz) by run_realtime.
    if (options_.mode == EmulatorMode::kLockstep) vesc_->status_frames(t, wheel_rates(), out);
    row.estop = estop_latched_;
    return;
  }
  out.push_back(encode_or_empty(
      proto::MotorStatus{proto::Motor::kRight,
                         encoder_counts(counter_angle_rad(0), options_.native_counts_per_wheel_rev),
                         proto::saturate(proto::spec::kMotorStatus[1], u_now(0)), row.status_bits_r, status_counter(0)},
      counters_));
  out.push_back(encode_or_empty(
      proto::MotorStatus{proto::Motor::kLeft,
                         encoder_counts(counter_angle_rad(1), options_.native_counts_per_wheel_rev),
                         proto::saturate(proto::spec::kMotorStatus[1], u_now(1)), row.status_bits_l, status_counter(1)},
      counters_));
  row.estop = estop_latched_;
}

void Emulator::send_all(hal::CanBus& bus, const std::vector<hal::CanFrame>& frames) {
  // Each run of encodable frames goes out in one send_batch() (UDP: one sendmmsg); a frame meeting
  // back-pressure is retried up to 100 times, then counted as a failure and skipped.
  std::size_t i = 0;
  int retries = 0;
  while (i < frames.size()) {
    if (frames[i].dlc > hal::CanFrame::kMaxDlc) {
      ++i;
      continue;
    }
    std::size_t end = i;
    while (end < frames.size() && frames[end].dlc <= hal::CanFrame::kMaxDlc) ++end;
    std::size_t sent = 0;
    const hal::SendResult r = bus.send_batch(std::span<const hal::CanFrame>(frames.data() + i, end - i), sent);
    counters_.frames_sent += sent;
    i += sent;
    if (sent > 0) retries = 0;
    if (r == hal::SendResult::kOk) continue;
    if (r == hal::SendResult::kWouldBlock && retries < 100) {
      ++retries;
      continue;
    }
    ++counters_.send_failures;
    ++i;
    retries = 0;
  }
}

bool Emulator::take(const hal::CanFrame& f, std::uint64_t now_period, proto::MotorCommand& cmd_out, int& motor_out) {
  switch (proto::classify(f)) {
    case proto::MessageKind::kMotorCommand: {
      const int i = f.id == proto::kIdMotorCommandBase + 1 ? 0 : 1;
      Driver& d = drivers_[i];
      proto::MotorCommand m;
      const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
      proto::e2e::Status e = proto::e2e::Status::kWrongCrc;
      // A stop (mode off, 0 V) with a valid CRC is always obeyed, like an EStop: stopping is the safe side,
      // and the firmware's exit frames (sent after its last cycle, with no Sync of their own) must act.
      const bool stop = st == proto::CodecStatus::kOk && m.mode == proto::MotorMode::kOff && m.voltage_V == 0.0;
      if (st == proto::CodecStatus::kBadCrc) {
        e = d.rx.on_crc_error(now_period);
      } else if (st == proto::CodecStatus::kOk) {
        const bool had_ref = d.rx.has_reference();
        const auto behind = static_cast<std::uint8_t>(d.rx.reference() - m.counter);
        e = d.rx.on_frame(m.counter, now_period);
        if (proto::e2e::usable(e)) {
          d.last_used = f;
        } else if (!stop && had_ref) {
          // Two senders: the same counter with other bytes, or a valid command just behind the reference
          // (the live sender overtaken by one that runs ahead of it). Neither can be told from the other:
          // the driver stops.
          const bool same_counter_other_bytes =
              e == proto::e2e::Status::kRepeated &&
              (f.dlc != d.last_used.dlc ||
               !std::equal(f.data.begin(), f.data.begin() + f.dlc, d.last_used.data.begin()));
          const bool just_behind = behind >= 1U && behind <= kConflictBehindCounters;
          if (same_counter_other_bytes || just_behind) {
            d.conflict = true;
            d.conflict_period = now_period;
            ++counters_.command_conflicts;
          }
        }
      } else {
        return false;  // wrong DLC / format / range: counted by the codec
      }
      counters_.e2e[i] = d.rx.counters();
      if (!proto::e2e::usable(e) && !stop) {
        ++counters_.commands_rejected;
        return false;
      }
      if (options_.auth.keyed() && !stop) {
        // Authenticated mode: held until the cycle's CommandMac verifies (a stop acts at once).
        d.pending = f;
        d.pending_cmd = m;
        d.pending_valid = true;
        return false;
      }
      cmd_out = m;
      motor_out = i;
      return true;
    }
    case proto::MessageKind::kConfigFingerprint:
      take_fingerprint(f, now_period);  // real time (lockstep takes it before take(), by the firmware's cycle)
      return false;
    case proto::MessageKind::kEStop: {
      // A valid CRC always stops (the safe side); the sequence is only counted.
      proto::EStop m;
      const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
      if (st == proto::CodecStatus::kOk) {
        (void)estop_rx_.on_frame(m.counter, now_period);
        estop_latched_ = true;
      } else if (st == proto::CodecStatus::kBadCrc) {
        (void)estop_rx_.on_crc_error();
      }
      return false;
    }
    case proto::MessageKind::kCommandMac: {
      // Authenticated mode: both held commands of this counter, with the MAC over FV (rebuilt from the last
      // verified one and the 8-bit step), are released; anything else is dropped and counted.
      if (!options_.auth.keyed()) return false;
      proto::CommandMac m;
      if (proto::decode(f, m, counters_.decode) != proto::CodecStatus::kOk) return false;
      Driver& r = drivers_[0];
      Driver& l = drivers_[1];
      const bool pair = r.pending_valid && l.pending_valid && r.pending_cmd.counter == m.counter &&
                        l.pending_cmd.counter == m.counter;
      const std::uint64_t fv = proto::secoc::rebuild_fv(have_fv_, last_fv_, m.counter);
      if (!pair || options_.auth.mac(fv, r.pending, l.pending) != m.mac) {
        ++counters_.mac_rejected;
        return false;
      }
      have_fv_ = true;
      last_fv_ = fv;
      ++counters_.mac_verified;
      for (int i = 0; i < 2; ++i) {
        released_[i] = true;
        released_cmd_[i] = drivers_[i].pending_cmd;
        drivers_[i].pending_valid = false;
      }
      return false;
    }
    case proto::MessageKind::kResetChallenge: {
      // The firmware's challenge while its EStop is latched: the nonce a reset must carry.
      proto::ResetChallenge m;
      if (proto::decode(f, m, counters_.decode) != proto::CodecStatus::kOk) return false;
      challenge_nonce_ = m.nonce;
      have_challenge_ = true;
      return false;
    }
    case proto::MessageKind::kEStopReset: {
      // A valid CRC, a counter other than the last accepted reset's and the firmware's current challenge.
      proto::EStopReset m;
      const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
      if (st == proto::CodecStatus::kOk) {
        (void)reset_rx_.on_frame(m.counter, now_period);
        if (reset_seen_ && m.counter == last_reset_counter_) {
          ++counters_.resets_rejected;
        } else if (!have_challenge_ || m.nonce != challenge_nonce_) {
          ++counters_.resets_wrong_nonce;  // not the answer to the firmware's current challenge: a replay
        } else {
          reset_seen_ = true;
          last_reset_counter_ = m.counter;
          estop_latched_ = false;
          have_challenge_ = false;  // this challenge is answered: the same nonce never resets again
        }
      } else if (st == proto::CodecStatus::kBadCrc) {
        (void)reset_rx_.on_crc_error();
      }
      return false;
    }
    default:
      return false;
  }
}

int Emulator::run(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop) {
  const int rc =
      options_.mode == EmulatorMode::kLockstep ? run_lockstep(bus, clock, stop) : run_realtime(bus, clock, stop);
  note_fingerprint(fp_watch_.finish());  // the last slot
  return rc;
}

int Emulator::run_lockstep(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop) {
  const auto idle_ns = static_cast<std::int64_t>(options_.idle_timeout_s * 1e9);
  const auto cmd_ns = static_cast<std::int64_t>(options_.command_timeout_s * 1e9);
  constexpr std::int64_t kPoll_ns = 100'000'000;
  std::uint64_t k = 0;
  bool waiting_cmd = false;
  unsigned cmd_mask = 0;
  std::vector<hal::CanFrame> answer;
  answer.reserve(16);
  EmulatorRow row;
  std::int64_t idle_deadline = clock.now_ns() + idle_ns;
  std::int64_t cmd_deadline = 0;
  double cmd_V[2] = {0.0, 0.0};

  // The row of a finished step goes to the row sink (the log) only after the answer to the next Sync went
  // out (or when the loop waits for nothing / ends): formatting it is then off the lockstep's critical path
  // (the firmware is busy with that answer meanwhile). The rows, their order and the file are the same.
  bool row_pending = false;
  const auto emit_row = [&] {
    if (row_pending && row_sink_) row_sink_(rows_.back());
    row_pending = false;
  };
  struct EmitAtExit {
    const decltype(emit_row)& emit;
    ~EmitAtExit() { emit(); }
  } emit_at_exit{emit_row};

  auto finish_step = [&](bool timed_out) {
    emit_row();  // the previous step's row first (a step finished without an answer in between)
    const double t = static_cast<double>(k) * options_.period_s;
    for (int i = 0; i < 2; ++i) {
      if ((cmd_mask & (1U << i)) != 0U) {
        if (vesc_) {
          vesc_->commit(i, t);
          cmd_V[i] = vesc_->duty(i) * vesc_->input_V();  // the voltage the VESC was asked for
        }
        if (!cia402_) drivers_[i].cmd_V = cmd_V[i];
        drivers_[i].last_cmd_t = t;
      }
    }
    if (timed_out) ++counters_.command_timeouts;
    const Vec2 u = applied(t);
    if (vesc_) vesc_->step(t, options_.period_s, {u(0), u(1)}, wheel_rates());
    if (!cia402_ && (t - drivers_[0].last_cmd_t > options_.watchdog_s + kTimeEps_s ||
                     t - drivers_[1].last_cmd_t > options_.watchdog_s + kTimeEps_s)) {
      ++counters_.watchdog_trips;  // native drivers' watchdog (a CiA 402 drive watches the heartbeat instead)
    }
    row.u_cmd_V = Vec2{drivers_[0].cmd_V, drivers_[1].cmd_V};
    row.u_as_V = plant_.saturate(u);
    integrate(options_.period_s, u);
    rows_.push_back(row);
    row_pending = true;
    ++k;
    waiting_cmd = false;
    idle_deadline = clock.now_ns() + idle_ns;
  };
  // Sync(k) of the current step (native or CiA 301) at `now`: answered with the measurements of t_k, or,
  // already answered, the same answer again (the firmware asked again: no new measurement).
  auto answer_sync = [&](std::int64_t now) {
    if (waiting_cmd) {
      ++counters_.duplicate_syncs;
      send_all(bus, answer);
      return;
    }
    build_answer(k, static_cast<double>(k) * options_.period_s, answer, row);
    send_all(bus, answer);
    emit_row();  // the previous step's row, formatted after this answer is out (off the critical path)
    waiting_cmd = true;
    cmd_mask = 0;
    cmd_deadline = now + cmd_ns;
  };

  if (cia402_) {
    // Power on: the boot-ups (the master resets the drives' communication anyway, so a firmware that starts
    // later still sees a boot-up).
    std::vector<hal::CanFrame> boot;
    cia402_->power_on(0.0, boot);
    send_all(bus, boot);
  }
  while (stop == nullptr || *stop == 0) {
    if (options_.steps > 0 && k >= options_.steps) return 0;
    hal::CanFrame f;
    const hal::ReceiveResult r = hal::receive_spin_then_wait(bus, clock, f, kPoll_ns, options_.lockstep_spin_ns);
    const std::int64_t now = clock.now_ns();
    if (r == hal::ReceiveResult::kError) return 1;
    if (r == hal::ReceiveResult::kRejected) ++counters_.rx_rejected;
    if (r != hal::ReceiveResult::kOk) {
      if (r == hal::ReceiveResult::kTimeout) {
        emit_row();
        if (idle_hook_) idle_hook_();
      }
      if (waiting_cmd && now >= cmd_deadline) {
        finish_step(true);
      } else if (!waiting_cmd && now >= idle_deadline) {
        std::fprintf(stderr, "wmr-emulator: no Sync for %.1f s at step %llu, giving up\n", options_.idle_timeout_s,
                     static_cast<unsigned long long>(k));
        return 1;
      }
      continue;
    }
    const auto c = static_cast<std::uint8_t>(k & 0xFFU);
    if (cia402_ && sim::drivers::Cia402Node::is_sync(f)) {
      // CiA 301 SYNC, counter 1 + (k mod 240): this step's, the previous one's (a repeat), or the next one's
      // (step k had no RPDO from some drive: not started yet, or failed; the SYNC closes it).
      ++counters_.syncs;
      if (f.dlc != 1) {
        ++counters_.unexpected_syncs;
        continue;
      }
      const std::uint8_t sc = f.data[0];
      cia402_sync_ = f;  // the drives judge the SYNC itself (its length against their 0x1019)
      if (waiting_cmd && sc == hal::canopen::sync_counter(k + 1)) {
        finish_step(false);
        if (options_.steps > 0 && k >= options_.steps) return 0;
      }
      if (sc != hal::canopen::sync_counter(k)) {
        if (k > 0 && sc == hal::canopen::sync_counter(k - 1)) {
          ++counters_.duplicate_syncs;
        } else {
          ++counters_.unexpected_syncs;
        }
        continue;
      }
      answer_sync(now);
      continue;
    }
    // The firmware's cycle of a ConfigFingerprint: sent after its commands, which closed step k - 1.
    const std::uint64_t fw_cycle = waiting_cmd || k == 0 ? k : k - 1;
    if (!f.extended && f.id == proto::kIdConfigFingerprint) {
      take_fingerprint(f, fw_cycle);
      continue;
    }
    if (cia402_) {
      unsigned w = 0;
      take_cia402(bus, f, static_cast<double>(k) * options_.period_s, w);
      if (w != 0U) {
        if (!waiting_cmd) {
          ++counters_.stale_commands;  // e.g. the firmware's shut-down RPDOs after its last cycle: applied
          continue;
        }
        cmd_mask |= w;
        if (cmd_mask == 3U) finish_step(false);
      }
      continue;
    }
    const proto::MessageKind kind = proto::classify(f);
    if (kind == proto::MessageKind::kSync) {
      proto::Sync s;
      if (proto::decode(f, s, counters_.decode) != proto::CodecStatus::kOk) continue;
      ++counters_.syncs;
      if (s.counter != c) {
        if (s.counter == static_cast<std::uint8_t>(c - 1U)) {
          ++counters_.duplicate_syncs;
        } else {
          ++counters_.unexpected_syncs;
        }
        continue;
      }
      answer_sync(now);
      continue;
    }
    if (vesc_ && f.extended) {
      // A VESC command has no counter: one that arrives while the step waits belongs to it; one outside
      // (the firmware's final SET_CURRENT 0 after its last cycle, a late command) is applied at once.
      const unsigned w = take_vesc(f);
      if (w == 0U) continue;
      if (!waiting_cmd) {
        ++counters_.stale_commands;
        for (int i = 0; i < 2; ++i) {
          if ((w & (1U << i)) != 0U) vesc_->commit(i, static_cast<double>(k) * options_.period_s);
        }
        continue;
      }
      cmd_mask |= w;
      if (cmd_mask == 3U) finish_step(false);
      continue;
    }
    proto::MotorCommand m;
    int motor = 0;
    auto accept = [&](const proto::MotorCommand& cmd, int wheel) {
      ++counters_.commands;
      // Its age by its counter: a command belongs to the step whose Sync carried the same counter.
      if (!waiting_cmd || cmd.counter != c) {
        ++counters_.stale_commands;
        return;
      }
      drivers_[wheel].cmd_counter = cmd.counter;
      drivers_[wheel].cmd_seen = true;
      cmd_V[wheel] = cmd.mode == proto::MotorMode::kVoltage ? cmd.voltage_V : 0.0;
      cmd_mask |= 1U << static_cast<unsigned>(wheel);
      if (cmd_mask == 3U) finish_step(false);
    };
    if (take(f, k, m, motor)) accept(m, motor);
    for (int i = 0; i < 2; ++i) {
      if (released_[i]) {
        released_[i] = false;
        accept(released_cmd_[i], i);
      }
    }
  }
  return 0;
}

int Emulator::run_realtime(hal::CanBus& bus, hal::Clock& clock, const volatile std::sig_atomic_t* stop) {
  const auto step_ns = static_cast<std::int64_t>(std::llround(options_.realtime_step_s * 1e9));
  const auto per_period = static_cast<std::uint64_t>(std::llround(options_.period_s / options_.realtime_step_s));
  const auto phase = static_cast<std::uint64_t>(std::llround(options_.realtime_phase_s / options_.realtime_step_s));
  // VESC statuses: every vesc_status_every ticks (status_rate_hz), independent of the pose publication.
  const auto vesc_status_every = static_cast<std::uint64_t>(
      vesc_ ? std::max(1LL, std::llround(1.0 / (options_.vesc.status_rate_hz * options_.realtime_step_s))) : 0LL);
  std::vector<hal::CanFrame> answer;
  answer.reserve(16);
  hal::CanFrame f;
  if (options_.realtime_wait_sync) {
    // t = 0 is the arrival of the firmware's first Sync: both sides then sample the reference on the same
    // time base (up to the bus latency).
    const std::int64_t give_up = clock.now_ns() + static_cast<std::int64_t>(options_.idle_timeout_s * 1e9);
    bool synced = false;
    while (!synced) {
      if ((stop != nullptr && *stop != 0) || clock.now_ns() >= give_up) {
        std::fprintf(stderr, "wmr-emulator: no Sync from the firmware, giving up\n");
        return 1;
      }
      proto::Sync s;
      proto::DecodeCounters scratch;
      if (bus.receive(f, 100'000'000) == hal::ReceiveResult::kOk && proto::classify(f) == proto::MessageKind::kSync &&
          proto::decode(f, s, scratch) == proto::CodecStatus::kOk) {
        synced = true;
        ++counters_.syncs;
        (void)sync_rx_.on_frame(s.counter, 0);
        sync_time_s_[s.counter] = 0.0;
        sync_seen_[s.counter] = true;
      }
    }
  }
  std::vector<hal::CanFrame> drive_out;
  if (cia402_) {
    cia402_->power_on(0.0, drive_out);
    send_all(bus, drive_out);
  }
  std::int64_t next = clock.now_ns();
  const std::int64_t start_ns = next;  // emulator time 0
  std::uint64_t sub = 0;
  while (stop == nullptr || *stop == 0) {
    const double t = static_cast<double>(sub) * options_.realtime_step_s;
    if (options_.duration_s > 0.0 && t >= options_.duration_s - kTimeEps_s) return 0;
    clock.sleep_until(next);
    // Drain everything that arrived (a rejected datagram is counted and skipped, never ends the drain).
    for (std::uint64_t n = 0; n < kMaxDrainPerTick; ++n) {
      const hal::ReceiveResult r = bus.receive(f, 0);
      if (r == hal::ReceiveResult::kRejected) {
        ++counters_.rx_rejected;
        continue;
      }
      if (r != hal::ReceiveResult::kOk) break;
      // When the frame was taken off the bus, on the emulator's time base: the clock at reception, never
      // before this tick. After a stall the tick's time t lags the clock and the ticks catch up in a burst;
      // a stock drive judges a frame by when it arrived, so the CiA 402 drives take every frame but the
      // SYNC with t_rx_s (a heartbeat that was on time is not seen as old by the catch-up ticks). Their
      // timers (heartbeat consumer) run at the tick's time t, in the SYNC too: t never runs ahead of a
      // frame still queued behind the SYNC (with t_rx_s a SYNC drained after a stall would judge the
      // heartbeats queued behind it as missing).
      const double t_rx_s = std::max(t, static_cast<double>(clock.now_ns() - start_ns) * 1e-9);
      proto::MotorCommand m;
      int motor = 0;
      if (cia402_ && !f.extended && f.id == proto::kIdConfigFingerprint) {
        take_fingerprint(f, sub / per_period);
        continue;
      }
      if (cia402_) {
        // CiA 402 drives: SYNC -> RPDO data latched since the last SYNC act, TPDO1 out at once; SDO answers
        // at once; heartbeats / EMCY from tick() below.
        if (sim::drivers::Cia402Node::is_sync(f)) {
          ++counters_.syncs;
          drive_out.clear();
          cia402_->set_wheel_angles(counter_angle_rad(0), counter_angle_rad(1));
          cia402_->on_sync(f, t, drive_out);
          send_all(bus, drive_out);
        } else {
          unsigned w = 0;
          take_cia402(bus, f, t_rx_s, w);
        }
        continue;
      }
      if (vesc_ && f.extended) {
        const unsigned w = take_vesc(f);  // a VESC applies a command when it arrives
        for (int i = 0; i < 2; ++i) {
          if ((w & (1U << i)) != 0U) {
            vesc_->commit(i, t);
            drivers_[i].last_cmd_t = t;
            drivers_[i].cmd_V = vesc_->duty(i) * vesc_->input_V();
          }
        }
      } else if (proto::classify(f) == proto::MessageKind::kSync) {
        proto::Sync s;
        if (proto::decode(f, s, counters_.decode) == proto::CodecStatus::kOk) {
          ++counters_.syncs;
          // A Sync dates its counter only when it advances the Sync stream within the window its time
          // allows (e2e::Receiver): a spoofed Sync never re-dates a counter already dated nor jumps ahead.
          if (proto::e2e::usable(sync_rx_.on_frame(s.counter, sub / per_period))) {
            sync_time_s_[s.counter] = t;
            sync_seen_[s.counter] = true;
          } else {
            ++counters_.syncs_ignored;
          }
        }
      } else {
        auto accept = [&](const proto::MotorCommand& cmd, int wheel) {
          ++counters_.commands;
          // The command's time is its cycle's Sync (same counter), not now: an old command stays old.
          const double issued = sync_seen_[cmd.counter] ? sync_time_s_[cmd.counter] : -1e300;
          const bool dated = t - issued <= options_.watchdog_s + kTimeEps_s;
          const bool is_stop = cmd.mode == proto::MotorMode::kOff;  // 0 V: obeyed however old (the safe side)
          if (!dated && !is_stop) {
            ++counters_.undated_commands;
            return;
          }
          Driver& d = drivers_[wheel];
          d.cmd_V = cmd.mode == proto::MotorMode::kVoltage ? cmd.voltage_V : 0.0;
          d.last_cmd_t = dated ? issued : t;
          d.cmd_counter = cmd.counter;
          d.cmd_seen = true;
        };
        if (take(f, sub / per_period, m, motor)) accept(m, motor);
        for (int i = 0; i < 2; ++i) {
          if (released_[i]) {
            released_[i] = false;
            accept(released_cmd_[i], i);
          }
        }
      }
    }
    if (sub >= phase && (sub - phase) % per_period == 0) {
      EmulatorRow row;
      build_answer((sub - phase) / per_period, t, answer, row);
      send_all(bus, answer);
      row.u_cmd_V = Vec2{drivers_[0].cmd_V, drivers_[1].cmd_V};
      row.u_as_V = plant_.saturate(applied(t));
      if (row.status_bits_r & proto::kStatusWatchdogTripped || row.status_bits_l & proto::kStatusWatchdogTripped) {
        ++counters_.watchdog_trips;
      }
      rows_.push_back(row);
      if (row_sink_) row_sink_(row);
    }
    if (cia402_) {
      drive_out.clear();
      cia402_->tick(t, drive_out);
      if (!drive_out.empty()) send_all(bus, drive_out);
    }
    if (vesc_ && vesc_status_every > 0 && sub % vesc_status_every == 0) {
      answer.clear();
      vesc_->status_frames(t, wheel_rates(), answer);
      send_all(bus, answer);
    }
    const Vec2 u_t = applied(t);
    if (vesc_) vesc_->step(t, options_.realtime_step_s, {u_t(0), u_t(1)}, wheel_rates());
    integrate(options_.realtime_step_s, u_t);
    ++sub;
    next += step_ns;
    // Behind by more than a period (the process was not scheduled): keep integrating 1 ms steps without
    // sleeping until the plant has caught up with the wall clock.
  }
  return 0;
}

namespace {
constexpr const char* kPlantCsvHeader =
    "k,t_s,x0_m,y0_m,phi_rad,v1_mps,v2_radps,y1_true_m,y2_true_m,yd1_m,yd2_m,e1_m,e2_m,u_cmd1_V,u_cmd2_V,"
    "u_as1_V,u_as2_V,pose_sent,status_r,status_l,estop\n";

// The row's length in bytes, < 0 on a write error (fprintf's result).
int put_plant_csv_row(std::FILE* f, const EmulatorRow& r) {
  return std::fprintf(f,
                      "%llu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
                      "%.17g,%d,%u,%u,%d\n",
                      static_cast<unsigned long long>(r.k), r.t_s, r.q(0), r.q(1), r.q(2), r.v(0), r.v(1),
                      r.y_true_m(0), r.y_true_m(1), r.yd_m(0), r.yd_m(1), r.e_m(0), r.e_m(1), r.u_cmd_V(0),
                      r.u_cmd_V(1), r.u_as_V(0), r.u_as_V(1), r.pose_sent ? 1 : 0,
                      static_cast<unsigned>(r.status_bits_r), static_cast<unsigned>(r.status_bits_l), r.estop ? 1 : 0);
}
}  // namespace

bool write_plant_csv(const std::string& path, const std::vector<EmulatorRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  bool ok = std::fputs(kPlantCsvHeader, f) >= 0;
  for (const EmulatorRow& r : rows) ok = put_plant_csv_row(f, r) > 0 && ok;
  return std::fclose(f) == 0 && ok;
}

PlantCsvStream::~PlantCsvStream() { (void)close(); }

bool PlantCsvStream::open(const std::string& path) {
  (void)close();
  f_ = std::fopen(path.c_str(), "w");
  if (f_ == nullptr) return false;
  buffer_.assign(kBufferBytes, '\0');
  std::setvbuf(f_, buffer_.data(), _IOFBF, buffer_.size());  // before any I/O (C11 7.21.5.6)
  have_last_ = false;
  pending_bytes_ = 0;
  flushes_ = 0;
  // The header at once: a reader sees a valid (empty) CSV from the start.
  ok_ = std::fputs(kPlantCsvHeader, f_) >= 0 && std::fflush(f_) == 0;
  return ok_;
}

bool PlantCsvStream::write(const EmulatorRow& r) {
  if (f_ == nullptr) return false;
  const int n = put_plant_csv_row(f_, r);
  ok_ = n > 0 && ok_;
  pending_bytes_ += n > 0 ? static_cast<std::size_t>(n) : kMaxLineBytes;
  const bool transition = have_last_ && (r.status_bits_r != last_status_r_ || r.status_bits_l != last_status_l_ ||
                                         r.estop != last_estop_ || r.pose_sent != last_pose_sent_);
  if (!have_last_) last_flush_t_s_ = r.t_s;
  const bool full = pending_bytes_ + kMaxLineBytes > kBufferBytes;  // the next row might not fit
  have_last_ = true;
  last_status_r_ = r.status_bits_r;
  last_status_l_ = r.status_bits_l;
  last_estop_ = r.estop;
  last_pose_sent_ = r.pose_sent;
  if (transition || full || r.t_s - last_flush_t_s_ >= kFlushEvery_s) {
    last_flush_t_s_ = r.t_s;
    return flush();
  }
  return ok_;
}

bool PlantCsvStream::flush() {
  if (f_ == nullptr) return ok_;
  if (pending_bytes_ > 0) {
    ok_ = std::fflush(f_) == 0 && ok_;
    ++flushes_;
    pending_bytes_ = 0;
  }
  return ok_;
}

bool PlantCsvStream::close() {
  if (f_ == nullptr) return ok_;
  ok_ = std::fclose(f_) == 0 && ok_;
  f_ = nullptr;
  buffer_.clear();
  buffer_.shrink_to_fit();
  return ok_;
}

bool write_emulator_stats(const std::string& path, const EmulatorCounters& c, bool ok,
                          std::uint64_t rx_wrong_id_format) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  std::fprintf(
      f,
      "{\"ok\": %s, \"syncs\": %llu, \"commands\": %llu, \"stale_commands\": %llu, \"command_timeouts\": %llu, "
      "\"watchdog_trips\": %llu, \"frames_sent\": %llu, \"send_failures\": %llu, \"commands_rejected\": %llu, "
      "\"undated_commands\": %llu, \"rx_rejected\": %llu, \"resets_rejected\": %llu, \"command_conflicts\": %llu, \"mac_verified\": %llu, \"mac_rejected\": %llu, "
      "\"decode_rejected\": %llu, "
      "\"bad_crc\": %llu, \"rx_wrong_id_format\": %llu, \"config_fingerprints\": %llu, \"config_fingerprint_mismatches\": %llu, "
      "\"config_fingerprint_unexpected\": %llu, \"last_config_fingerprint\": \"0x%08x\", \"e2e\": [",
      ok ? "true" : "false", u(c.syncs), u(c.commands), u(c.stale_commands), u(c.command_timeouts), u(c.watchdog_trips),
      u(c.frames_sent), u(c.send_failures), u(c.commands_rejected), u(c.undated_commands), u(c.rx_rejected),
      u(c.resets_rejected), u(c.command_conflicts), u(c.mac_verified), u(c.mac_rejected), u(c.decode.rejected()),
      u(c.decode.bad_crc), u(rx_wrong_id_format), u(c.config_fingerprints), u(c.config_fingerprint_mismatches),
      u(c.config_fingerprint_unexpected), c.last_config_fingerprint);
  for (int i = 0; i < 2; ++i) {
    const hal::protocol::e2e::Counters& e = c.e2e[i];
    std::fprintf(f,
                 "%s{\"initial\": %llu, \"ok\": %llu, \"ok_some_lost\": %llu, \"wrong_crc\": %llu, \"repeated\": %llu, "
                 "\"wrong_sequence\": %llu, \"resync\": %llu, \"lost\": %llu}",
                 i == 0 ? "" : ", ", u(e.initial), u(e.ok), u(e.ok_some_lost), u(e.wrong_crc), u(e.repeated),
                 u(e.wrong_sequence), u(e.resync), u(e.lost));
  }
  std::fprintf(f, "]}\n");
  const bool write_ok = std::ferror(f) == 0;
  return std::fclose(f) == 0 && write_ok;
}

}  // namespace wmr::sim::node
