// Unit tests of the replay engine (tools/replay/replay_core) on virtual time with a capturing bus.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "tools/replay/replay_core.hpp"

namespace canlog = wmr::tools::canlog;
namespace replay = wmr::tools::replay;
using wmr::hal::CanFrame;

namespace {

// Virtual clock: sleep_until jumps to the deadline; a few microseconds pass per send.
class FakeScheduler final : public replay::Scheduler {
 public:
  std::int64_t t_ns = 1'000'000'000;
  std::int64_t now_ns() override { return t_ns; }
  void sleep_until(std::int64_t deadline_ns) override {
    if (deadline_ns > t_ns) t_ns = deadline_ns;
  }
  void back_off() override { t_ns += 100'000; }
};

// Records (virtual time, frame) of every send; can refuse the first N sends with kWouldBlock.
class CaptureBus final : public wmr::hal::CanBus {
 public:
  explicit CaptureBus(FakeScheduler& s) : sched_(s) {}
  struct Sent {
    std::int64_t t_ns;
    CanFrame frame;
  };
  std::vector<Sent> sent;
  int would_block_next = 0;
  wmr::hal::SendResult send(const CanFrame& f) override {
    if (would_block_next > 0) {
      --would_block_next;
      return wmr::hal::SendResult::kWouldBlock;
    }
    sent.push_back({sched_.t_ns, f});
    return wmr::hal::SendResult::kOk;
  }
  wmr::hal::ReceiveResult receive(CanFrame&, std::int64_t) override { return wmr::hal::ReceiveResult::kTimeout; }
  wmr::hal::BusState state() const override { return wmr::hal::BusState::kActive; }
  const wmr::hal::BusCounters& counters() const override { return counters_; }
  void note_dropped() override { ++counters_.tx_dropped; }

 private:
  FakeScheduler& sched_;
  wmr::hal::BusCounters counters_{};
};

// Log with frames at the given times (seconds, relative to 1000 s) on iface, ids 0x100 + index.
std::string make_log(const std::vector<double>& t_s, const char* iface = "can0") {
  std::string text;
  for (std::size_t i = 0; i < t_s.size(); ++i) {
    CanFrame f{};
    f.id = 0x100 + static_cast<std::uint32_t>(i);
    f.dlc = 1;
    f.data[0] = static_cast<std::uint8_t>(i);
    char buf[canlog::kMaxLineChars];
    const auto ns = static_cast<std::int64_t>((1000.0 + t_s[i]) * 1e9 + 0.5);
    text.append(buf, canlog::format_candump_line(buf, ns, iface, f));
  }
  return text;
}

struct Fixture {
  std::string text;  // the reader views it: owned here
  FakeScheduler sched;
  CaptureBus bus{sched};
  std::vector<replay::ReplayOutput> outputs;
  std::atomic<bool> stop{false};
  canlog::LogReader reader;
  explicit Fixture(std::string log_text, bool actuating = false) : text(std::move(log_text)) {
    reader.open_buffer(text);
    outputs.push_back({actuating ? "socketcan:can0" : "udp:239.74.163.2", &bus, actuating});
  }
  replay::ReplayStats run(const replay::ReplayOptions& o, const std::vector<replay::Route>& routes = {},
                          int default_out = 0) {
    return replay::run_replay(reader, o, outputs, routes, default_out, sched, stop);
  }
  // Send times relative to the first send, ms.
  std::vector<double> rel_ms() const {
    std::vector<double> v;
    for (const auto& s : bus.sent) v.push_back(static_cast<double>(s.t_ns - bus.sent.front().t_ns) / 1e6);
    return v;
  }
};

}  // namespace

// Frames go out at their log offsets (absolute deadlines), in order.
TEST(ReplayCore, HonoursTimestamps) {
  Fixture fx(make_log({0.0, 0.010, 0.015, 0.100}));
  replay::ReplayOptions o;
  const replay::ReplayStats st = fx.run(o);
  EXPECT_EQ(st.sent, 4U);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 10.0, 15.0, 100.0}));
  for (std::size_t i = 0; i < fx.bus.sent.size(); ++i) EXPECT_EQ(fx.bus.sent[i].frame.id, 0x100 + i);
}

// Deadlines come from the log, not from the previous send: a late send does not shift later frames.
TEST(ReplayCore, NoDriftAfterLateSend) {
  Fixture fx(make_log({0.0, 0.010, 0.020, 0.030}));
  fx.bus.would_block_next = 30;  // the first frame needs 30 back-offs of 0.1 ms = 3 ms late
  replay::ReplayOptions o;
  (void)fx.run(o);
  const std::vector<double> t = fx.rel_ms();
  ASSERT_EQ(t.size(), 4U);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 7.0);  // 10 ms after the first deadline, not after the late send
  EXPECT_DOUBLE_EQ(t[2] - t[1], 10.0);
}

// --speed 2 halves every interval; --speed 0.5 doubles it.
TEST(ReplayCore, Speed) {
  for (const double speed : {2.0, 0.5}) {
    Fixture fx(make_log({0.0, 0.010, 0.030}));
    replay::ReplayOptions o;
    o.speed = speed;
    (void)fx.run(o);
    EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 10.0 / speed, 30.0 / speed})) << speed;
  }
}

// --skip-gaps 0.5 shortens a 10 s gap to 0.5 s and leaves short gaps alone.
TEST(ReplayCore, SkipGaps) {
  Fixture fx(make_log({0.0, 0.1, 10.1, 10.2}));
  replay::ReplayOptions o;
  o.skip_gaps_s = 0.5;
  (void)fx.run(o);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 100.0, 600.0, 700.0}));
}

// canplayer -s 1: a gap longer than 1 s is skipped (the next frame goes out at once), short gaps stay.
TEST(ReplayCore, CanplayerSkipGap) {
  Fixture fx(make_log({0.0, 0.1, 10.1, 10.2}));
  replay::ReplayOptions o;
  o.skip_gaps_s = 1.0;
  o.skip_gap_to_s = 0.0;
  (void)fx.run(o);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 100.0, 100.0, 200.0}));
}

// canplayer -g 10: frames go out on the first 10 ms wake-up at or after their time (canplayer.c sends what
// is due, then nanosleep()s the gap).
TEST(ReplayCore, CanplayerGapGrid) {
  Fixture fx(make_log({0.0, 0.003, 0.010, 0.011, 0.025}));
  replay::ReplayOptions o;
  o.granularity_ns = 10'000'000;
  (void)fx.run(o);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 10.0, 10.0, 20.0, 30.0}));
}

// --ignore-timestamps sends everything at once.
TEST(ReplayCore, IgnoreTimestamps) {
  Fixture fx(make_log({0.0, 5.0, 10.0}));
  replay::ReplayOptions o;
  o.ignore_timestamps = true;
  (void)fx.run(o);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 0.0, 0.0}));
}

// --loop 3 plays the log three times back to back, each pass right after the previous last frame.
TEST(ReplayCore, Loop) {
  Fixture fx(make_log({0.0, 0.010}));
  replay::ReplayOptions o;
  o.loops = 3;
  const replay::ReplayStats st = fx.run(o);
  EXPECT_EQ(st.sent, 6U);
  EXPECT_EQ(fx.rel_ms(), (std::vector<double>{0.0, 10.0, 10.0, 20.0, 20.0, 30.0}));
}

// Filters: --filter keeps only matches, --exclude removes matches; masks work.
TEST(ReplayCore, IdFilters) {
  Fixture fx(make_log({0, 0, 0, 0, 0, 0}));  // ids 0x100..0x105
  replay::ReplayOptions o;
  replay::IdFilter f;
  ASSERT_TRUE(replay::parse_filter("100:7FC", f));  // 0x100..0x103
  o.filters.push_back(f);
  ASSERT_TRUE(replay::parse_filter("102", f));
  o.excludes.push_back(f);
  const replay::ReplayStats st = fx.run(o);
  std::vector<std::uint32_t> ids;
  for (const auto& s : fx.bus.sent) ids.push_back(s.frame.id);
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x100, 0x101, 0x103}));
  EXPECT_EQ(st.filtered, 3U);
  EXPECT_FALSE(replay::parse_filter("xyz", f));
  EXPECT_FALSE(replay::parse_filter("100:", f));
  EXPECT_FALSE(replay::parse_filter("100#", f));
}

// Interface mapping: frames from the mapped interface go to its output; unmapped ones are not sent.
TEST(ReplayCore, InterfaceMapping) {
  std::string text = make_log({0.0, 0.001}, "can0") + make_log({0.002}, "can1");
  Fixture fx(text);
  FakeScheduler& s = fx.sched;
  CaptureBus second(s);
  fx.outputs.push_back({"udp:239.0.0.9", &second, false});
  replay::ReplayOptions o;
  const replay::ReplayStats st = fx.run(o, {{"can1", 1}}, -1);
  EXPECT_EQ(fx.bus.sent.size(), 0U);
  ASSERT_EQ(second.sent.size(), 1U);
  EXPECT_EQ(second.sent[0].frame.id, 0x100U);
  EXPECT_EQ(st.unrouted, 2U);
}

// Safety: MotorCommand and EStopReset are withheld from an actuating bus and listed; others pass.
TEST(ReplayCore, ActuationWithheldFromRealBus) {
  const std::string log =
      "(0000001000.000000) can0 201#E8030101\n"
      "(0000001000.001000) can0 202#E8030101\n"
      "(0000001000.002000) can0 002#A5\n"
      "(0000001000.003000) can0 300#0000000000000000\n"
      "(0000001000.004000) can0 00000201#00\n";  // extended id 0x201: VESC SET_CURRENT_BRAKE, controller 1
  {
    Fixture fx(log, /*actuating=*/true);
    replay::ReplayOptions o;
    o.guard = replay::GuardProfile::kNative;  // the native profile: the 29-bit frame is not its command
    const replay::ReplayStats st = fx.run(o);
    EXPECT_EQ(st.withheld, 3U);
    EXPECT_EQ(st.withheld_by_id.at(0x201), 1U);
    EXPECT_EQ(st.withheld_by_id.at(0x202), 1U);
    EXPECT_EQ(st.withheld_by_id.at(0x002), 1U);
    ASSERT_EQ(fx.bus.sent.size(), 2U);
    EXPECT_EQ(fx.bus.sent[0].frame.id, 0x300U);
    ASSERT_EQ(st.withheld_first.size(), 3U);
    EXPECT_EQ(st.withheld_first[0].line, 1U);
    EXPECT_EQ(st.withheld_first[0].text, "(0000001000.000000) can0 201#E8030101");
  }
  {
    Fixture fx(log, /*actuating=*/true);
    replay::ReplayOptions o;  // any profile (the default): the VESC command too
    const replay::ReplayStats st = fx.run(o);
    EXPECT_EQ(st.withheld, 4U);
    EXPECT_EQ(st.withheld_by_id.at(0x201U | replay::kExtendedKeyBit), 1U);
    ASSERT_EQ(fx.bus.sent.size(), 1U);
    EXPECT_EQ(fx.bus.sent[0].frame.id, 0x300U);
  }
  {
    Fixture fx(log, /*actuating=*/true);
    replay::ReplayOptions o;
    o.allow_actuation = true;
    const replay::ReplayStats st = fx.run(o);
    EXPECT_EQ(st.withheld, 0U);
    EXPECT_EQ(fx.bus.sent.size(), 5U);
  }
  {
    Fixture fx(log, /*actuating=*/false);  // UDP simulation bus: everything goes
    replay::ReplayOptions o;
    EXPECT_EQ(fx.run(o).withheld, 0U);
  }
}

// The guard per profile, frame by frame: what moves, re-arms or reconfigures a drive is named; telemetry,
// statuses, poses and EStop pass.
CanFrame frame(std::uint32_t id, bool extended = false, bool rtr = false) {
  CanFrame f{};
  f.id = id;
  f.extended = extended;
  f.rtr = rtr;
  return f;
}

TEST(ReplayCore, GuardPerProfile) {
  using replay::GuardProfile;
  const auto kind = [](const CanFrame& f, GuardProfile p) {
    const char* k = replay::actuation_kind(f, p);
    return std::string(k != nullptr ? k : "");
  };
  // native (wmr.dbc)
  EXPECT_EQ(kind(frame(0x201), GuardProfile::kNative), "MotorCommandR");
  EXPECT_EQ(kind(frame(0x202), GuardProfile::kNative), "MotorCommandL");
  EXPECT_EQ(kind(frame(0x002), GuardProfile::kNative), "EStopReset");
  EXPECT_EQ(kind(frame(0x001), GuardProfile::kNative), "");  // EStop stops: it may go
  EXPECT_EQ(kind(frame(0x080), GuardProfile::kNative), "");
  EXPECT_EQ(kind(frame(0x00000001, true), GuardProfile::kNative), "");
  // vesc: packet << 8 | controller id; every packet to a VESC, none of its statuses
  EXPECT_EQ(kind(frame(0x0000000A, true), GuardProfile::kVesc), "VESC SET_DUTY");
  EXPECT_EQ(kind(frame(0x0000010B, true), GuardProfile::kVesc), "VESC SET_CURRENT");
  EXPECT_EQ(kind(frame(0x0000030A, true), GuardProfile::kVesc), "VESC SET_RPM");
  EXPECT_EQ(kind(frame(0x00000D0A, true), GuardProfile::kVesc), "VESC SET_CURRENT_HANDBRAKE_REL");
  EXPECT_EQ(kind(frame(0x0000150A, true), GuardProfile::kVesc), "VESC command");  // CONF_CURRENT_LIMITS
  EXPECT_EQ(kind(frame(0x00001F0A, true), GuardProfile::kVesc), "VESC command");  // SHUTDOWN
  for (const std::uint32_t status : {9U, 14U, 15U, 16U, 18U, 27U, 58U}) {
    EXPECT_EQ(kind(frame(status << 8U | 0x0AU, true), GuardProfile::kVesc), "") << status;
  }
  EXPECT_EQ(kind(frame(0x201), GuardProfile::kVesc), "");
  // cia402 (CiA 301 predefined connection set)
  EXPECT_EQ(kind(frame(0x000), GuardProfile::kCia402), "CANopen NMT");
  EXPECT_EQ(kind(frame(0x080), GuardProfile::kCia402), "CANopen SYNC");
  EXPECT_EQ(kind(frame(0x205), GuardProfile::kCia402), "CANopen RPDO1");
  EXPECT_EQ(kind(frame(0x301), GuardProfile::kCia402), "CANopen RPDO2");
  EXPECT_EQ(kind(frame(0x47F), GuardProfile::kCia402), "CANopen RPDO3");
  EXPECT_EQ(kind(frame(0x501), GuardProfile::kCia402), "CANopen RPDO4");
  EXPECT_EQ(kind(frame(0x601), GuardProfile::kCia402), "CANopen SDO request");
  EXPECT_EQ(kind(frame(0x704), GuardProfile::kCia402), "CANopen heartbeat");
  EXPECT_EQ(kind(frame(0x7E5), GuardProfile::kCia402), "CANopen LSS request");
  EXPECT_EQ(kind(frame(0x181, false, true), GuardProfile::kCia402), "");  // TPDO (RTR): the drive's own
  EXPECT_EQ(kind(frame(0x201, false, true), GuardProfile::kCia402), "CANopen RPDO1");
  for (const std::uint32_t id : {0x081U, 0x181U, 0x281U, 0x381U, 0x481U, 0x581U, 0x7E4U, 0x100U}) {
    EXPECT_EQ(kind(frame(id), GuardProfile::kCia402), "") << std::hex << id;  // EMCY, TPDOs, SDO answers, TIME
  }
  // any: the union
  EXPECT_EQ(kind(frame(0x002), GuardProfile::kAny), "EStopReset");
  EXPECT_EQ(kind(frame(0x0000000A, true), GuardProfile::kAny), "VESC SET_DUTY");
  EXPECT_EQ(kind(frame(0x601), GuardProfile::kAny), "CANopen SDO request");
  EXPECT_EQ(kind(frame(0x201), GuardProfile::kAny), "MotorCommandR");
  EXPECT_EQ(kind(frame(0x181), GuardProfile::kAny), "");
  EXPECT_EQ(kind(frame(0x001), GuardProfile::kAny), "");
  GuardProfile g{};
  EXPECT_TRUE(replay::parse_guard_profile("cia402", g));
  EXPECT_EQ(g, GuardProfile::kCia402);
  EXPECT_FALSE(replay::parse_guard_profile("CiA402", g));
}

// A bus that stays full: the frame is given up after the retries and counted as dropped.
TEST(ReplayCore, DropsAfterRetries) {
  Fixture fx(make_log({0.0, 0.001}));
  fx.bus.would_block_next = 1000;
  replay::ReplayOptions o;
  const replay::ReplayStats st = fx.run(o);
  EXPECT_GE(st.dropped, 1U);
  EXPECT_EQ(st.dropped + st.sent, 2U);
  EXPECT_EQ(fx.bus.counters().tx_dropped, st.dropped);
}

// A malformed line stops the replay with parse_failed; the frames before it were sent.
TEST(ReplayCore, ParseErrorStops) {
  Fixture fx(make_log({0.0}) + "(0000001000.001000) can0 1#\n" + make_log({0.002}));
  replay::ReplayOptions o;
  const replay::ReplayStats st = fx.run(o);
  EXPECT_TRUE(st.parse_failed);
  EXPECT_EQ(st.sent, 1U);
  EXPECT_EQ(fx.reader.error_line(), 2U);
}

// A 10-hour log: the last frame's deadline is exactly its log offset (no accumulated rounding), also at 3x.
TEST(ReplayCore, NoDriftOverLongLog) {
  std::vector<double> t;
  for (int i = 0; i <= 36000; ++i) t.push_back(i * 1.000001);  // one frame per ~second for 10 h
  for (const double speed : {1.0, 3.0}) {
    Fixture fx(make_log(t));
    replay::ReplayOptions o;
    o.speed = speed;
    (void)fx.run(o);
    ASSERT_EQ(fx.bus.sent.size(), t.size());
    const std::int64_t span_ns = fx.bus.sent.back().t_ns - fx.bus.sent.front().t_ns;
    const auto expected_ns = static_cast<std::int64_t>(std::llround(36000 * 1.000001e9 / speed));
    EXPECT_LE(std::llabs(span_ns - expected_ns), 1) << speed;
  }
}
