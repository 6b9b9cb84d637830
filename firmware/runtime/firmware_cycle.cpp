#include "firmware/runtime/firmware_cycle.hpp"

#include <cmath>
#include <numbers>

#include "firmware/runtime/pose_wire.hpp"

namespace wmr::runtime {

namespace proto = hal::protocol;

// The supervisor's reasons go on the wire by value (ControllerStatus.FaultReason in wmr.dbc).
template <supervisor::FaultReason R, proto::FaultReasonWire W>
constexpr bool same_value = static_cast<std::uint8_t>(R) == static_cast<std::uint8_t>(W);
static_assert(same_value<supervisor::FaultReason::kNone, proto::FaultReasonWire::kNone>);
static_assert(same_value<supervisor::FaultReason::kPoseStale, proto::FaultReasonWire::kPoseStale>);
static_assert(same_value<supervisor::FaultReason::kDriverStatusStale, proto::FaultReasonWire::kDriverStatusMissing>);
static_assert(same_value<supervisor::FaultReason::kDriverHeartbeatStale, proto::FaultReasonWire::kHeartbeatMissing>);
static_assert(same_value<supervisor::FaultReason::kDriverFault, proto::FaultReasonWire::kDriverFault>);
static_assert(same_value<supervisor::FaultReason::kNonFinite, proto::FaultReasonWire::kNonFinite>);
static_assert(same_value<supervisor::FaultReason::kEStop, proto::FaultReasonWire::kEStop>);
static_assert(same_value<supervisor::FaultReason::kBusOff, proto::FaultReasonWire::kBusOff>);
static_assert(same_value<supervisor::FaultReason::kPoseQuality, proto::FaultReasonWire::kPoseQuality>);
static_assert(same_value<supervisor::FaultReason::kControllerError, proto::FaultReasonWire::kControllerError>);
static_assert(
    same_value<supervisor::FaultReason::kDriverNotOperational, proto::FaultReasonWire::kDriverNotOperational>);
static_assert(same_value<supervisor::FaultReason::kPoseImplausible, proto::FaultReasonWire::kPoseImplausible>);
static_assert(same_value<supervisor::FaultReason::kPlantLost, proto::FaultReasonWire::kPlantLost>);
static_assert(
    same_value<supervisor::FaultReason::kAppliedVoltageMismatch, proto::FaultReasonWire::kAppliedVoltageMismatch>);
static_assert(same_value<supervisor::FaultReason::kE2EFailure, proto::FaultReasonWire::kE2EFailure>);
static_assert(same_value<supervisor::FaultReason::kOdometryPolarity, proto::FaultReasonWire::kOdometryPolarity>);

namespace {

constexpr double kDriverLimit_V = 24.0;          // driver saturation |u_as| <= 24 V (Section 4.2)
constexpr std::uint64_t kMissedWireMax = 65535;  // ControllerStatus.MissedCycles is u16, saturating
constexpr double kNsPerS = 1e9;

[[nodiscard]] std::uint8_t counter8(std::uint64_t k) { return static_cast<std::uint8_t>(k & 0xFFU); }

// SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014): one
// well-mixed 64-bit value per (seed, epoch); the EStop challenge nonce is its low 32 bits.
[[nodiscard]] std::uint32_t challenge_nonce(std::uint64_t seed, std::uint64_t epoch) {
  std::uint64_t z = seed + (epoch + 1U) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return static_cast<std::uint32_t>((z ^ (z >> 31U)) & 0xFFFFFFFFULL);
}

[[nodiscard]] double wrap_pi(double a_rad) { return std::remainder(a_rad, 2.0 * std::numbers::pi); }

[[nodiscard]] proto::SupervisorStateWire to_wire(supervisor::SupervisorState s) {
  return static_cast<proto::SupervisorStateWire>(static_cast<std::uint8_t>(s));
}

}  // namespace

static_assert(drivers::kNeverSeen == supervisor::SupervisorInputs::kNeverSeen);

namespace {
// The supervisor's status stale limit: the driver profile's own when it has one (vesc), else the configured.
[[nodiscard]] supervisor::SupervisorConfig with_driver_limits(supervisor::SupervisorConfig s,
                                                              const drivers::DriverSet& d) {
  s.status_stale_cycles = d.status_stale_cycles(s.status_stale_cycles);
  return s;
}
}  // namespace

FirmwareCycle::FirmwareCycle(const CycleConfig& config)
    : config_(config),
      period_ns_(static_cast<std::int64_t>(std::llround(config.period_s * kNsPerS))),
      controller_(config.controller),
      supervisor_(with_driver_limits(config.supervisor, drivers::DriverSet(config.drivers))),
      drivers_(config.drivers),
      odometry_(config.odometry) {
  rx_ctx_.period_ns = period_ns_;
  rx_ctx_.counters_track_k = config.counters_track_k;
  // The polarity check's thresholds in time (wheel_odometry.hpp): the same meaning at every rate.
  const double limit_V =
      config.controller.kind == control::ControllerKind::kSofbc ? config.controller.sofbc.command_limit_V : 0.0;
  counters_.odometry_polarity.params = localisation::polarity_check_params(config.period_s, limit_V);
  nonce_ = challenge_nonce(config_.reset_nonce_seed, nonce_epoch_);
}

bool FirmwareCycle::reset_challenge(proto::ResetChallenge& out) const {
  if (!supervisor_.estop_latched()) return false;
  out.nonce = nonce_;
  out.counter = counter8(record_.k);
  return true;
}

void FirmwareCycle::take_pose(std::uint64_t k) {
  // A complete sample (XY + heading with the same counter): its data cycle is the older of the two.
  const std::int64_t sample_k = xy_k_ < heading_k_ ? xy_k_ : heading_k_;
  const WirePose p{xy_.x_m, xy_.y_m, heading_.phi_rad};
  if (pose_counter_valid_ && counter8(pose_counter_ + 1U) != xy_.counter) ++counters_.pose_counter_gaps;
  pose_counter_ = xy_.counter;
  pose_counter_valid_ = true;
  if (pose_seen_ && sample_k < pose_k_) {
    ++counters_.pose_out_of_order;  // never replace a newer sample by an older one
    return;
  }
  if (pose_seen_) {
    // Plausibility against the last accepted pose, over the data's time difference. Ages are whole cycles
    // (floor), so two samples one period apart may share a cycle index: one cycle more is allowed.
    const double dt_s = static_cast<double>(sample_k - pose_k_ + 1) * config_.period_s;
    const double dist_m = std::hypot(p.x0_m - pose_wire_.x0_m, p.y0_m - pose_wire_.y0_m);
    const double dphi_rad = std::fabs(wrap_pi(p.phi_rad - pose_wire_.phi_rad));
    if (!supervisor::pose_move_plausible(config_.supervisor, dist_m, dphi_rad, dt_s)) {
      ++counters_.pose_implausible;
      if (implausible_run_ < supervisor::SupervisorInputs::kNeverSeen) ++implausible_run_;
      return;
    }
  }
  implausible_run_ = 0;
  // y = h(q) (Eq. 49) from the decoded P_0 and heading.
  pose_wire_ = p;
  pose_meas_ = measurement_from_pose(config_.controller.geometry, p);
  pose_no_fix_ = heading_.quality_pct == 0U;
  pose_seen_ = true;
  pose_k_ = sample_k;
  if (age(true, sample_k, k) >= config_.supervisor.pose_stale_cycles) ++counters_.pose_stale_on_arrival;
  record_.pose_fresh = true;
  ++counters_.pose_pairs;
}

void FirmwareCycle::take_odometry(std::uint64_t k) {
  std::array<std::int32_t, drivers::kWheels> counts{0, 0};
  std::int64_t sample_k = 0;
  for (std::size_t i = 0; i < drivers::kWheels; ++i) {
    if (!drivers_.position_counts(i, k, counts[i])) return;  // a wheel never reported a position
    const std::uint32_t a = drivers_.health(i, k).status_age_cycles;
    if (a == drivers::kNeverSeen) return;
    const std::int64_t wheel_k = static_cast<std::int64_t>(k) - static_cast<std::int64_t>(a);
    sample_k = i == 0 || wheel_k < sample_k ? wheel_k : sample_k;
  }
  if (pose_seen_ && sample_k <= pose_k_) return;  // nothing newer than the pose held
  const bool had_reference = odometry_.valid();
  odometry_.update(counts[0], counts[1]);
  // Start-up polarity check (wheel_odometry.hpp): the previous cycle's command against this interval's motion.
  if (had_reference && sample_k == pose_k_ + 1) {
    counters_.odometry_polarity.add(last_u_cmd_V_, odometry_.last_increment_rad());
    for (std::size_t i = 0; i < drivers::kWheels; ++i) {
      if (counters_.odometry_polarity_fault[i] || !counters_.odometry_polarity.suspect(i)) continue;
      if (!counters_.odometry_polarity_fault[0] && !counters_.odometry_polarity_fault[1]) {
        counters_.odometry_polarity_fault_k = k;
      }
      counters_.odometry_polarity_fault[i] = true;  // latched: the pose of this wheel cannot be trusted
    }
  }
  const localisation::OdometryPose& o = odometry_.pose();
  const WirePose p{o.x0_m, o.y0_m, o.phi_rad};
  pose_wire_ = p;
  pose_meas_ = measurement_from_pose(config_.controller.geometry, p);  // y = h(q), Eq. 49
  pose_no_fix_ = false;
  pose_seen_ = true;
  pose_k_ = sample_k;
  if (age(true, sample_k, k) >= config_.supervisor.pose_stale_cycles) ++counters_.pose_stale_on_arrival;
  record_.pose_fresh = true;
  ++counters_.odometry_samples;
}

void FirmwareCycle::take(const hal::CanFrame& f, std::uint64_t k, bool& estop, bool& reset) {
  ++counters_.frames_in;
  switch (proto::classify(f)) {
    case proto::MessageKind::kEStop: {
      // E2E: a valid CRC always stops (the safe side); the sequence is only counted.
      proto::EStop m;
      const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
      if (st == proto::CodecStatus::kOk) {
        (void)rx_estop_.on_frame(m.counter, k);
        estop = true;
        ++counters_.estops;
      } else if (st == proto::CodecStatus::kBadCrc) {
        (void)rx_estop_.on_crc_error(k);
      }
      counters_.e2e_estop = rx_estop_.counters();
      break;
    }
    case proto::MessageKind::kEStopReset: {
      // E2E: a valid CRC and a counter other than the last accepted reset's; and the nonce of the challenge
      // published while this EStop is latched. The counter alone stops only a frame repeated right after
      // the reset it copies; the nonce makes every recorded reset worthless (a new latch, a new nonce).
      proto::EStopReset m;
      const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
      if (st == proto::CodecStatus::kOk) {
        (void)rx_reset_.on_frame(m.counter, k);
        if (reset_seen_ && m.counter == last_reset_counter_) {
          ++counters_.resets_rejected;
        } else if (!supervisor_.estop_latched() || m.nonce != nonce_) {
          ++counters_.resets_wrong_nonce;
        } else {
          reset_seen_ = true;
          last_reset_counter_ = m.counter;
          reset = true;
          ++counters_.resets;
        }
      } else if (st == proto::CodecStatus::kBadCrc) {
        (void)rx_reset_.on_crc_error(k);
      }
      counters_.e2e_reset = rx_reset_.counters();
      break;
    }
    case proto::MessageKind::kHeartbeat: {
      // The localisation's and the firmware's heartbeats stay native in every profile (decoded, unused);
      // the drivers' (0x701/0x702) are the profile's.
      if (f.id == proto::kIdHeartbeatBase + 3 || f.id == proto::kIdHeartbeatBase + 4) {
        proto::Heartbeat m;
        (void)proto::decode(f, m, counters_.decode);
      } else if (!drivers_.take(f, rx_ctx_, counters_.decode)) {
        ++counters_.frames_unknown;
      }
      break;
    }
    case proto::MessageKind::kPoseXY:
    case proto::MessageKind::kPoseHeading: {
      if (config_.pose_source == localisation::PoseSource::kOdometry) {
        ++counters_.pose_frames_ignored;
        break;
      }
      bool completed = false;
      // E2E: only frames with a valid CRC and an advancing counter are used (e2e.hpp).
      auto e2e_ok = [k](proto::CodecStatus st, proto::e2e::Receiver& rx, std::uint8_t counter) {
        if (st == proto::CodecStatus::kBadCrc) (void)rx.on_crc_error(k);
        return st == proto::CodecStatus::kOk && proto::e2e::usable(rx.on_frame(counter, k));
      };
      if (f.id == proto::kIdPoseXY) {
        proto::PoseXY m;
        const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
        if (e2e_ok(st, rx_pose_xy_, m.counter)) {
          xy_ = m;
          xy_k_ = data_k(f, true, m.counter);
          xy_valid_ = true;
          completed = heading_valid_ && heading_.counter == m.counter;
        }
        counters_.e2e_pose_xy = rx_pose_xy_.counters();
      } else {
        proto::PoseHeading m;
        const proto::CodecStatus st = proto::decode(f, m, counters_.decode);
        if (e2e_ok(st, rx_pose_heading_, m.counter)) {
          heading_ = m;
          heading_k_ = data_k(f, true, m.counter);
          heading_valid_ = true;
          completed = xy_valid_ && xy_.counter == m.counter;
        }
        counters_.e2e_pose_heading = rx_pose_heading_.counters();
      }
      if (completed) {
        take_pose(k);
        // Each frame pairs once.
        xy_valid_ = false;
        heading_valid_ = false;
      }
      break;
    }
    default:
      // The drivers' frames go to the profile; Sync, our own commands/telemetry, foreign ids: not for us.
      if (!drivers_.take(f, rx_ctx_, counters_.decode)) ++counters_.frames_unknown;
      break;
  }
}

std::size_t FirmwareCycle::process(std::uint64_t k, std::span<const hal::CanFrame> frames_in,
                                   std::span<hal::CanFrame> frames_out, std::int64_t rx_now_ns) {
  ++counters_.cycles;
  rx_ctx_.k = k;
  rx_ctx_.rx_now_ns = rx_now_ns;
  record_ = CycleRecord{};
  record_.k = k;
  record_.t_s = static_cast<double>(k) * config_.period_s;

  bool estop = false;
  bool reset = false;
  for (const hal::CanFrame& f : frames_in) take(f, k, estop, reset);
  if (config_.pose_source == localisation::PoseSource::kOdometry) take_odometry(k);

  // Freshness, in cycles.
  supervisor::SupervisorInputs in;
  in.pose_age_cycles = age(pose_seen_, pose_k_, k);
  in.pose_no_fix = pose_seen_ && pose_no_fix_;
  // Driver health from the profile; before its start-up is done (ready) the drivers count as not operational.
  const bool drivers_ready = drivers_.ready();
  bool applied_mismatch = false;
  for (std::size_t i = 0; i < 2; ++i) {
    const drivers::WheelHealth h = drivers_.health(i, k);
    in.status_age_cycles[i] = h.status_age_cycles;
    in.heartbeat_age_cycles[i] = h.heartbeat_age_cycles;
    in.driver_operational[i] = h.operational && drivers_ready;
    in.driver_fault_bits[i] = h.fault_bits;
    record_.driver_fault_bits[i] = h.fault_bits;
    record_.applied_voltage_V[i] = h.applied_V;
    applied_mismatch = applied_mismatch || h.applied_mismatch;
  }
  in.bus_off = loop_.bus_off;
  in.plant_lost = loop_.plant_lost;
  if (loop_.plant_lost) ++counters_.plant_lost_cycles;
  in.pose_implausible_run = implausible_run_;
  record_.pose_implausible_run = implausible_run_;
  in.applied_voltage_mismatch = applied_mismatch;
  // Each stream's failing state at time k (e2e.hpp: it recovers after good frames or a quiet second).
  const bool e2e_failing[4] = {rx_pose_xy_.failing(k), rx_pose_heading_.failing(k), rx_estop_.failing(k),
                               rx_reset_.failing(k)};
  in.e2e_failure = e2e_failing[0] || e2e_failing[1] || e2e_failing[2] || e2e_failing[3];
  in.odometry_polarity = counters_.odometry_polarity_fault[0] || counters_.odometry_polarity_fault[1];
  counters_.e2e_pose_xy = rx_pose_xy_.counters();
  counters_.e2e_pose_heading = rx_pose_heading_.counters();
  counters_.e2e_estop = rx_estop_.counters();
  counters_.e2e_reset = rx_reset_.counters();
  in.estop_seen = estop;
  in.reset_seen = reset;
  record_.pose_age_cycles = in.pose_age_cycles;

  // Controller: after any cycle that did not drive, the configured reset (full / observer: a fresh observer,
  // Section 3.1 initial conditions; none: continue).
  if (!prev_enabled_ && controller_.initialised() && config_.controller_reset != control::ControllerReset::kNone) {
    controller_.reset(config_.controller_reset);
    ++counters_.controller_resets;
  }
  const bool usable = pose_seen_ && in.pose_age_cycles < config_.supervisor.pose_stale_cycles && !pose_no_fix_;
  record_.meas = pose_meas_;
  if (usable) {
    record_.step = controller_.step(record_.t_s, config_.period_s, pose_meas_, record_.ctrl);
    record_.stepped = true;
    ++counters_.controller_steps;
    if (record_.step != control::StepStatus::kOk) {
      ++counters_.controller_errors;
      if (record_.step == control::StepStatus::kBadDt) {
        in.controller_error = true;
      } else {
        in.non_finite = true;
      }
    } else if (!record_.ctrl.u_V.allFinite()) {
      in.non_finite = true;
    }
  }
  if (!pose_meas_.finite() && pose_seen_) in.non_finite = true;

  record_.decision = supervisor_.update(in);
  // A new latch or an accepted reset: a fresh challenge nonce (the old one never resets again).
  const bool latched = supervisor_.estop_latched();
  if (latched != was_latched_) {
    ++nonce_epoch_;
    nonce_ = challenge_nonce(config_.reset_nonce_seed, nonce_epoch_);
  }
  was_latched_ = latched;
  const bool drive = record_.decision.drive_enabled && record_.stepped && record_.step == control::StepStatus::kOk;
  prev_enabled_ = drive;
  if (drive) {
    record_.u_cmd_V = wire_command(record_.ctrl.u_V);
    record_.mode = proto::MotorMode::kVoltage;
    ++counters_.commands_enabled;
  } else {
    record_.u_cmd_V = control::Vec2::Zero();
    record_.mode = proto::MotorMode::kOff;
  }
  last_u_cmd_V_ = {record_.u_cmd_V(0), record_.u_cmd_V(1)};

  // Outgoing frames.
  std::size_t n = 0;
  auto emit = [&](const auto& msg) {
    if (n >= frames_out.size()) {
      ++counters_.encode_errors;
      return;
    }
    if (proto::encode(msg, frames_out[n]) != proto::CodecStatus::kOk) {
      ++counters_.encode_errors;
      return;
    }
    ++n;
  };
  const std::uint8_t c = counter8(k);
  // The drivers' frames: the profile encodes {u_a right/left, enable} (native: the two MotorCommands).
  {
    const drivers::DriverCommand cmd{{record_.u_cmd_V(0), record_.u_cmd_V(1)}, drive};
    const std::uint64_t truncated_before = drivers_.counters().frames_truncated;
    n = drivers_.emit(k, cmd, frames_out);
    counters_.encode_errors += drivers_.counters().frames_truncated - truncated_before;
    const drivers::DriverCounters& dc = drivers_.counters();
    counters_.applied_checks = dc.applied_checks;
    counters_.applied_mismatches = dc.applied_mismatches;
    counters_.drivers = dc;
  }

  if (config_.telemetry) {
    proto::ControllerStatus st;
    st.state = to_wire(record_.decision.state);
    st.reason = static_cast<proto::FaultReasonWire>(static_cast<std::uint8_t>(record_.decision.reason));
    st.counter = c;
    st.missed_cycles =
        static_cast<std::uint16_t>(loop_.missed_cycles > kMissedWireMax ? kMissedWireMax : loop_.missed_cycles);
    st.exec_time_max_s =
        proto::saturate(proto::spec::kControllerStatus[4], static_cast<double>(loop_.exec_time_max_ns) * 1e-9);
    st.period_jitter_max_s =
        proto::saturate(proto::spec::kControllerStatus[5], static_cast<double>(loop_.period_jitter_max_ns) * 1e-9);
    emit(st);

    proto::ControllerErrors er;
    er.counter = c;
    if (record_.stepped && record_.step == control::StepStatus::kOk) {
      // e = y - y_d (measured), and the heading against the reference's direction of travel.
      const control::ReferenceSample ref = config_.controller.trajectory.sample(record_.t_s);
      er.error_x_m = proto::saturate(proto::spec::kControllerErrors[0], record_.ctrl.e_m(0));
      er.error_y_m = proto::saturate(proto::spec::kControllerErrors[1], record_.ctrl.e_m(1));
      er.error_phi_rad =
          proto::saturate(proto::spec::kControllerErrors[2],
                          wrap_pi(pose_meas_.phi_rad - std::atan2(ref.velocity_mps(1), ref.velocity_mps(0))));
      std::uint8_t flags = 0;
      if (std::fabs(record_.ctrl.u_V(0)) > kDriverLimit_V) flags |= proto::kSaturatedRight;
      if (std::fabs(record_.ctrl.u_V(1)) > kDriverLimit_V) flags |= proto::kSaturatedLeft;
      er.saturation_flags = flags;
    }
    emit(er);
  }
  return n;
}

}  // namespace wmr::runtime
