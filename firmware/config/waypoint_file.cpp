#include "firmware/config/waypoint_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "hal/util/regular_file.hpp"
#include "hal/util/strict_number.hpp"

namespace wmr::config {

namespace {

constexpr double kMaxTime_s = 1e7;
// The shortest step between two timed waypoints: 1 ms, half the period at the highest rate (500 Hz). The
// spline's terms go as 1/h^2 and 1/h^3 in the step h: a step of 1e-100 s makes them inf and the reference NaN.
constexpr double kMinStep_s = 1e-3;
constexpr double kMinSegment_m = 1e-3;                 // the shortest segment of an untimed (cruise) file: 1 mm
constexpr unsigned char kBom[3] = {0xEF, 0xBB, 0xBF};  // UTF-8 byte order mark
constexpr double kMaxCoord_m = 1e6;
constexpr const char* kTimedHeader = "t_s,x_m,y_m";
constexpr const char* kUntimedHeader = "x_m,y_m";

control::WaypointSpline g_program_spline;  // program_waypoint_spline(): static storage, 32 KB

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Trim in place: returns the first non-space character, writes '\0' after the last.
char* trim(char* b, char* e) {
  while (b < e && is_space(*b)) ++b;
  while (e > b && is_space(e[-1])) --e;
  *e = '\0';
  return b;
}

class Parser {
 public:
  Parser(WaypointTiming timing, const CruiseTiming& cruise, control::WaypointSpline& out)
      : timing_(timing), cruise_(cruise), out_(out) {
    out_.clear();
  }

  // Feed bytes; false once an error is recorded (result()).
  bool feed(const char* data, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      const char c = data[i];
      if (bytes_ < sizeof kBom) {  // the first bytes of the file: a BOM is named, not echoed invisibly
        bom_match_ = bom_match_ && static_cast<unsigned char>(c) == kBom[bytes_];
        ++bytes_;
        if (bom_match_ && bytes_ == sizeof kBom) {
          fail(WaypointFileStatus::kBadField, 1,
               "starts with a UTF-8 byte order mark (bytes EF BB BF): save it "
               "without BOM");
          return false;
        }
      }
      if (c == '\0') {
        fail(WaypointFileStatus::kBadField, line_ + 1, "a NUL byte at column %zu: not a text file", len_ + 1);
        return false;
      }
      if (c == '\n') {
        if (!end_line()) return false;
        continue;
      }
      if (len_ == kMaxLineBytes) {
        fail(WaypointFileStatus::kLineTooLong, line_ + 1, "line longer than %zu characters", kMaxLineBytes);
        return false;
      }
      line_buf_[len_++] = c;
    }
    return true;
  }

  WaypointFileResult finish() {
    if (failed_) return result_;
    if (len_ > 0 && !end_line()) return result_;  // a last line without '\n'
    const int last = line_ == 0 ? 1 : line_;
    if (!header_seen_) {
      fail(WaypointFileStatus::kEmpty, last, "empty waypoint file (expected the header '%s' and at least 2 points)",
           timing_ == WaypointTiming::kTimed ? kTimedHeader : kUntimedHeader);
      return result_;
    }
    if (out_.size() < 2) {
      fail(WaypointFileStatus::kTooFew, last, "%zu waypoint%s: at least 2 are needed", out_.size(),
           out_.size() == 1 ? "" : "s");
      return result_;
    }
    if (timing_ == WaypointTiming::kCruise) retime();
    if (out_.build() != control::WaypointSpline::BuildResult::kOk) {
      fail(WaypointFileStatus::kTooFew, last, "no waypoints");
      return result_;
    }
    result_.points = out_.size();
    return result_;
  }

 private:
  // A printf format, checked by the compiler against its arguments (argument 1 is `this`).
  // NOLINTNEXTLINE(cert-dcl50-cpp): a C variadic so that the compiler checks the format (attribute)
  __attribute__((format(printf, 4, 5))) void fail(WaypointFileStatus s, int line, const char* fmt, ...) {
    result_.status = s;
    result_.line = line;
    std::va_list args;
    va_start(args, fmt);
    std::vsnprintf(result_.message, sizeof result_.message, fmt, args);
    va_end(args);
    failed_ = true;
    out_.clear();
  }

  bool end_line() {
    ++line_;
    char* b = line_buf_;
    char* e = line_buf_ + len_;
    len_ = 0;
    for (char* p = b; p < e; ++p) {
      if (*p == '#') {
        e = p;
        break;
      }
    }
    b = trim(b, e);
    if (*b == '\0') return true;  // blank or comment only
    if (!header_seen_) return header(b);
    return record(b);
  }

  bool header(const char* text) {
    // Compare without spaces: "t_s, x_m, y_m" is the same header.
    char squeezed[kMaxLineBytes + 1];
    std::size_t n = 0;
    for (const char* p = text; *p != '\0'; ++p) {
      if (!is_space(*p)) squeezed[n++] = *p;
    }
    squeezed[n] = '\0';
    const bool timed = std::strcmp(squeezed, kTimedHeader) == 0;
    const bool untimed = std::strcmp(squeezed, kUntimedHeader) == 0;
    if (timing_ == WaypointTiming::kTimed && timed) return header_seen_ = true;
    if (timing_ == WaypointTiming::kCruise && untimed) return header_seen_ = true;
    if (timed || untimed) {
      fail(WaypointFileStatus::kBadHeader, line_,
           timed ? "a timed file (header '%s') but timing = cruise (expected the header '%s')"
                 : "an untimed file (header '%s') but timing = timed (expected the header '%s')",
           squeezed, timed ? kUntimedHeader : kTimedHeader);
    } else {
      fail(WaypointFileStatus::kBadHeader, line_, "expected the header '%s', got '%.60s'",
           timing_ == WaypointTiming::kTimed ? kTimedHeader : kUntimedHeader, squeezed);
    }
    return false;
  }

  bool number(char* token, const char* name, double lo, double hi, double& v) {
    const util::NumberError e = util::parse_double(token, lo, hi, v);
    if (e == util::NumberError::kOk) return true;
    const WaypointFileStatus s = e == util::NumberError::kNonFinite    ? WaypointFileStatus::kNonFinite
                                 : e == util::NumberError::kOutOfRange ? WaypointFileStatus::kOutOfRange
                                                                       : WaypointFileStatus::kBadField;
    fail(s, line_, "%s: '%.40s' %s (expected a number in [%.10g, %.10g])", name, token, util::to_string(e), lo, hi);
    return false;
  }

  bool record(char* text) {
    const bool timed = timing_ == WaypointTiming::kTimed;
    const std::size_t want = timed ? 3 : 2;
    char* field[3] = {nullptr, nullptr, nullptr};
    std::size_t n = 0;
    char* start = text;
    for (char* p = text;; ++p) {
      if (*p == ',' || *p == '\0') {
        const bool end = *p == '\0';
        if (n < 3) field[n] = trim(start, p);
        ++n;
        if (end) break;
        start = p + 1;
      }
    }
    if (n != want) {
      fail(WaypointFileStatus::kBadField, line_, "%zu fields, expected %zu (%s)", n, want,
           timed ? kTimedHeader : kUntimedHeader);
      return false;
    }
    double t = 0.0, x = 0.0, y = 0.0;
    std::size_t k = 0;
    if (timed && !number(field[k++], "t_s", 0.0, kMaxTime_s, t)) return false;
    if (!number(field[k++], "x_m", -kMaxCoord_m, kMaxCoord_m, x)) return false;
    if (!number(field[k++], "y_m", -kMaxCoord_m, kMaxCoord_m, y)) return false;
    if (out_.size() == control::WaypointSpline::kCapacity) {
      fail(WaypointFileStatus::kTooMany, line_, "more than %zu waypoints (the static capacity)",
           control::WaypointSpline::kCapacity);
      return false;
    }
    const control::Vec2 p{x, y};
    if (timed) {
      if (out_.size() > 0 && !(t > out_.end_time_s())) {
        fail(WaypointFileStatus::kNotIncreasing, line_, "t_s = %.10g is not after the previous waypoint's %.10g", t,
             out_.end_time_s());
        return false;
      }
      if (out_.size() > 0 && !(t - out_.end_time_s() >= kMinStep_s)) {
        fail(WaypointFileStatus::kNotIncreasing, line_,
             "t_s = %.10g is %.3g s after the previous waypoint's %.10g (the shortest step is %.3g s)", t,
             t - out_.end_time_s(), out_.end_time_s(), kMinStep_s);
        return false;
      }
    } else {
      if (out_.size() > 0) {
        const double seg_m = (p - out_.point_m(out_.size() - 1)).norm();
        if (!(seg_m > 0.0)) {
          fail(WaypointFileStatus::kRepeatedPoint, line_,
               "the same point as the previous waypoint (zero-length segment)");
          return false;
        }
        if (!(seg_m >= kMinSegment_m)) {  // its cruise time step would be as short (the spline's 1/h^3)
          fail(WaypointFileStatus::kRepeatedPoint, line_,
               "%.3g m from the previous waypoint (the shortest segment is %.3g m)", seg_m, kMinSegment_m);
          return false;
        }
        total_m_ += seg_m;
      }
      t = static_cast<double>(out_.size());  // a placeholder: retime() sets the cruise times
    }
    if (out_.add(t, p) != control::WaypointSpline::AddResult::kOk) {
      fail(WaypointFileStatus::kBadField, line_, "waypoint refused");
      return false;
    }
    return true;
  }

  // Cruise timing: re-add the points in order with their profile times (reading point i before it is
  // overwritten at the same index).
  void retime() {
    const std::size_t n = out_.size();
    out_.clear();
    double s_m = 0.0;
    control::Vec2 prev = out_.point_m(0);
    for (std::size_t i = 0; i < n; ++i) {
      const control::Vec2 p = out_.point_m(i);
      if (i > 0) s_m += (p - prev).norm();
      prev = p;
      const double t = i + 1 == n ? cruise_time_s(total_m_, total_m_, cruise_) : cruise_time_s(s_m, total_m_, cruise_);
      (void)out_.add(cruise_.start_time_s + t, p);
    }
  }

  WaypointTiming timing_;
  CruiseTiming cruise_;
  control::WaypointSpline& out_;
  char line_buf_[kMaxLineBytes + 1] = {};
  std::size_t len_ = 0;
  std::size_t bytes_ = 0;  // bytes seen, counted up to the BOM's length
  bool bom_match_ = true;  // the bytes seen so far are a BOM's
  int line_ = 0;
  bool header_seen_ = false;
  bool failed_ = false;
  double total_m_ = 0.0;
  WaypointFileResult result_{};
};

bool cruise_ok(WaypointTiming timing, const CruiseTiming& c, WaypointFileResult& r) {
  if (timing != WaypointTiming::kCruise) return true;
  if (std::isfinite(c.cruise_speed_mps) && c.cruise_speed_mps > 0.0 && std::isfinite(c.max_accel_mps2) &&
      c.max_accel_mps2 > 0.0 && std::isfinite(c.start_time_s) && c.start_time_s >= 0.0) {
    return true;
  }
  r.status = WaypointFileStatus::kBadTiming;
  std::snprintf(r.message, sizeof r.message,
                "timing = cruise needs cruise_speed_mps > 0 and max_accel_mps2 > 0 (got %.10g, %.10g)",
                c.cruise_speed_mps, c.max_accel_mps2);
  return false;
}

}  // namespace

double cruise_time_s(double s_m, double total_m, const CruiseTiming& c) {
  const double v = c.cruise_speed_mps, a = c.max_accel_mps2;
  if (!(s_m > 0.0)) return 0.0;
  if (s_m > total_m) s_m = total_m;
  const double ramp_m = v * v / (2.0 * a);  // distance to reach v from rest
  if (total_m >= 2.0 * ramp_m) {            // trapezoid
    const double ramp_s = v / a;
    const double end_s = total_m / v + ramp_s;
    if (s_m <= ramp_m) return std::sqrt(2.0 * s_m / a);
    if (s_m <= total_m - ramp_m) return ramp_s + (s_m - ramp_m) / v;
    return end_s - std::sqrt(2.0 * (total_m - s_m) / a);
  }
  const double end_s = 2.0 * std::sqrt(total_m / a);  // triangle: peak speed sqrt(a total) < v
  if (s_m <= 0.5 * total_m) return std::sqrt(2.0 * s_m / a);
  return end_s - std::sqrt(2.0 * (total_m - s_m) / a);
}

WaypointFileResult parse_waypoint_text(const char* text, std::size_t size, WaypointTiming timing,
                                       const CruiseTiming& cruise, control::WaypointSpline& out) {
  out.clear();
  WaypointFileResult r;
  if (!cruise_ok(timing, cruise, r)) return r;
  Parser p(timing, cruise, out);
  (void)p.feed(text, size);
  return p.finish();
}

WaypointFileResult load_waypoint_file(const char* path, WaypointTiming timing, const CruiseTiming& cruise,
                                      control::WaypointSpline& out) {
  out.clear();
  WaypointFileResult r;
  if (!cruise_ok(timing, cruise, r)) return r;
  // Only a regular file (a FIFO would block the start-up: hal/util/regular_file.hpp).
  const util::InputFile in = util::open_regular_file(path);
  if (!in.ok()) {
    r.status = WaypointFileStatus::kUnreadable;
    if (in.error != 0) {
      std::snprintf(r.message, sizeof r.message, "cannot open the waypoint file: %s", std::strerror(in.error));
    } else {
      std::snprintf(r.message, sizeof r.message, "cannot open the waypoint file: %s, not a regular file", in.type);
    }
    return r;
  }
  const int fd = in.fd;
  Parser p(timing, cruise, out);
  char chunk[kReadChunkBytes];  // on the stack: start-up only
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      r.status = WaypointFileStatus::kUnreadable;
      std::snprintf(r.message, sizeof r.message, "cannot read the waypoint file: %s", std::strerror(errno));
      ::close(fd);
      out.clear();
      return r;
    }
    if (n == 0) break;
    if (!p.feed(chunk, static_cast<std::size_t>(n))) break;
  }
  ::close(fd);
  return p.finish();
}

void print_waypoint_error(std::FILE* f, const char* path, const WaypointFileResult& r) {
  if (r.line > 0) {
    std::fprintf(f, "%s:%d: %s\n", path, r.line, r.message);
  } else {
    std::fprintf(f, "%s: %s\n", path, r.message);
  }
}

control::WaypointSpline& program_waypoint_spline() { return g_program_spline; }

double steady_state_speed_mps(double u_V, double ka1, double ka2, double r_m, double viscous, double coulomb) {
  const double v = (2.0 * ka1 * u_V / r_m - coulomb) / (2.0 * ka2 / (r_m * r_m) + viscous);
  return v > 0.0 ? v : 0.0;
}

FeasibilityResult check_feasibility(const control::WaypointSpline& spline, const RobotLimits& limits, std::FILE* f,
                                    const char* prog) {
  FeasibilityResult res;
  const std::size_t n = spline.size();
  std::size_t printed = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double t0 = spline.time_s(i), t1 = spline.time_s(i + 1);
    double speed = 0.0, wheel = 0.0, accel = 0.0;
    for (int k = 0; k <= kFeasibilitySamples; ++k) {
      // The last sample just inside the segment (at t1 itself the next segment begins).
      const double u = k == kFeasibilitySamples ? 1.0 - 1e-9 : static_cast<double>(k) / kFeasibilitySamples;
      const control::ReferenceSample s = spline.sample(t0 + u * (t1 - t0));
      const double v = s.velocity_mps.norm();
      const double a = s.acceleration_mps2.norm();
      double w = 0.0;  // path turn rate, rad/s
      if (v > 1e-9) {
        w = (s.velocity_mps(0) * s.acceleration_mps2(1) - s.velocity_mps(1) * s.acceleration_mps2(0)) / (v * v);
      }
      const double bw = limits.half_track_m * std::fabs(w);
      speed = std::fmax(speed, v);
      wheel = std::fmax(wheel, v + bw);  // the outer wheel: max(|v + b w|, |v - b w|) for v >= 0
      accel = std::fmax(accel, a);
    }
    res.worst_speed_mps = std::fmax(res.worst_speed_mps, speed);
    res.worst_wheel_speed_mps = std::fmax(res.worst_wheel_speed_mps, wheel);
    res.worst_accel_mps2 = std::fmax(res.worst_accel_mps2, accel);
    const bool bad_speed = limits.max_wheel_speed_mps > 0.0 && speed > limits.max_wheel_speed_mps;
    const bool bad_wheel = limits.max_wheel_speed_mps > 0.0 && wheel > limits.max_wheel_speed_mps;
    const bool bad_accel = limits.max_accel_mps2 > 0.0 && accel > limits.max_accel_mps2;
    if (!bad_speed && !bad_wheel && !bad_accel) continue;
    ++res.violating_segments;
    if (f == nullptr || printed == kMaxFeasibilityWarnings) continue;
    ++printed;
    char what[200];
    int len = 0;
    if (bad_speed) {
      len += std::snprintf(what + len, sizeof what - static_cast<std::size_t>(len),
                           "needs %.2f m/s, limit %.2f m/s (speed)", speed, limits.max_wheel_speed_mps);
    } else if (bad_wheel) {
      len += std::snprintf(what + len, sizeof what - static_cast<std::size_t>(len),
                           "needs %.2f m/s, limit %.2f m/s (wheel speed v+b*omega in the turn)", wheel,
                           limits.max_wheel_speed_mps);
    }
    if (bad_accel) {
      std::snprintf(what + len, sizeof what - static_cast<std::size_t>(len),
                    "%sneeds %.2f m/s^2, limit %.2f m/s^2 (acceleration)", len > 0 ? "; " : "", accel,
                    limits.max_accel_mps2);
    }
    std::fprintf(f, "%s: warning: t=%.1f-%.1f s, segment %zu: %s\n", prog, t0, t1, i, what);
  }
  if (f != nullptr && res.violating_segments > printed) {
    std::fprintf(f, "%s: warning: %zu more infeasible segments not listed\n", prog, res.violating_segments - printed);
  }
  return res;
}

}  // namespace wmr::config

namespace wmr::config {

std::size_t report_trajectory_feasibility(const RobotConfig& cfg, std::FILE* f, const char* prog) {
  if (cfg.trajectory.kind != TrajectoryKind::kWaypoints) return 0;
  const control::WaypointSpline& sp = program_waypoint_spline();
  if (!sp.built()) return 0;
  const RobotLimits lim{cfg.wheel_speed_limit_mps, cfg.accel_limit_mps2, cfg.geometry.half_track_m};
  const FeasibilityResult r = check_feasibility(sp, lim, f, prog);
  if (f != nullptr) {
    std::fprintf(f,
                 "%s: waypoints: %zu points from %s, t=%.1f-%.1f s; peak speed %.3f m/s, wheel %.3f m/s (limit %.3g), "
                 "acceleration %.3f m/s^2 (limit %.3g); %zu infeasible segment%s\n",
                 prog, sp.size(), cfg.trajectory.waypoint_path, sp.start_time_s(), sp.end_time_s(), r.worst_speed_mps,
                 r.worst_wheel_speed_mps, lim.max_wheel_speed_mps, r.worst_accel_mps2, lim.max_accel_mps2,
                 r.violating_segments, r.violating_segments == 1 ? "" : "s");
  }
  return r.violating_segments;
}

}  // namespace wmr::config
