// Tests of the python-can udp_multicast wire format (hal/can/udp_wire): byte-identical to python-can 4.1's
// pack_message, python-can's defaults on decode, and robustness against any malformed datagram.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "hal/can/udp_wire.hpp"

using namespace wmr::hal;
namespace w = wmr::hal::udp_wire;

namespace {

std::vector<std::uint8_t> from_hex(const std::string& hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

// python-can 4.1: pack_message(can.Message(timestamp=1.5, arbitration_id=0x201, is_extended_id=False,
//                                          data=[0x39, 0x30, 0x42, 0x01]))
const std::string kPyDataFrame =
    "8ba974696d657374616d70cb3ff8000000000000ae6172626974726174696f6e5f6964cd0201ae69735f657874656e6465645f6964"
    "c2af69735f72656d6f74655f6672616d65c2ae69735f6572726f725f6672616d65c2a76368616e6e656cc0a3646c6304a4646174"
    "61c40439304201a569735f6664c2ae626974726174655f737769746368c2b56572726f725f73746174655f696e64696361746f72"
    "c2";
// pack_message(can.Message(timestamp=0.0, arbitration_id=0x1ABCDEF0, is_extended_id=True,
//                          is_remote_frame=True, dlc=3))
const std::string kPyRemoteExtended =
    "8ba974696d657374616d70cb0000000000000000ae6172626974726174696f6e5f6964ce1abcdef0ae69735f657874656e646564"
    "5f6964c3af69735f72656d6f74655f6672616d65c3ae69735f6572726f725f6672616d65c2a76368616e6e656cc0a3646c6303a4"
    "64617461c400a569735f6664c2ae626974726174655f737769746368c2b56572726f725f73746174655f696e64696361746f72c2";

CanFrame frame_201() {
  CanFrame f;
  f.id = 0x201;
  f.dlc = 4;
  f.data = {0x39, 0x30, 0x42, 0x01, 0, 0, 0, 0};
  return f;
}

// Minimal msgpack builder for hand-made test datagrams.
struct Mp {
  std::vector<std::uint8_t> b;
  Mp& raw(std::initializer_list<int> bytes) {
    for (int x : bytes) b.push_back(static_cast<std::uint8_t>(x));
    return *this;
  }
  Mp& str(const std::string& s) {
    b.push_back(static_cast<std::uint8_t>(0xA0 | s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Mp& map(int n) { return raw({0x80 | n}); }
  Mp& t() { return raw({0xC3}); }
  Mp& f() { return raw({0xC2}); }
  Mp& u(int v) { return raw({v}); }  // positive fixint
};

w::WireStatus decode(const std::vector<std::uint8_t>& d, CanFrame& out) { return w::decode(d.data(), d.size(), out); }

}  // namespace

// Our encoder writes exactly python-can's bytes (same keys, order and msgpack types).
TEST(UdpWire, EncodeIsByteIdenticalToPythonCan) {
  std::uint8_t buf[w::kMaxEncoded];
  const std::size_t n = w::encode(frame_201(), 1.5, buf, sizeof buf);
  EXPECT_EQ(std::vector<std::uint8_t>(buf, buf + n), from_hex(kPyDataFrame));
  CanFrame rtr;
  rtr.id = 0x1ABCDEF0;
  rtr.extended = true;
  rtr.rtr = true;
  rtr.dlc = 3;
  rtr.data[0] = 0x77;  // not sent: remote frames carry no data
  const std::size_t m = w::encode(rtr, 0.0, buf, sizeof buf);
  EXPECT_EQ(std::vector<std::uint8_t>(buf, buf + m), from_hex(kPyRemoteExtended));
}

// python-can's datagrams decode to the frames they describe.
TEST(UdpWire, DecodesPythonCanDatagrams) {
  CanFrame f;
  ASSERT_EQ(decode(from_hex(kPyDataFrame), f), w::WireStatus::kOk);
  EXPECT_TRUE(same_content(f, frame_201()));
  ASSERT_EQ(decode(from_hex(kPyRemoteExtended), f), w::WireStatus::kOk);
  EXPECT_EQ(f.id, 0x1ABCDEF0U);
  EXPECT_TRUE(f.extended);
  EXPECT_TRUE(f.rtr);
  EXPECT_EQ(f.dlc, 3);
}

// Encode then decode gives the same content for random valid frames of every kind.
TEST(UdpWire, RoundTripRandomFrames) {
  std::mt19937 rng(7);
  std::uint8_t buf[w::kMaxEncoded];
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    f.extended = (rng() & 1U) != 0;
    f.id = static_cast<std::uint32_t>(rng()) & (f.extended ? CanFrame::kExtIdMask : CanFrame::kStdIdMask);
    f.rtr = (rng() % 8U) == 0;
    f.error = !f.rtr && (rng() % 16U) == 0;
    f.dlc = static_cast<std::uint8_t>(rng() % 9U);
    if (!f.rtr) {
      for (std::uint8_t b = 0; b < f.dlc; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    }
    const std::size_t n = w::encode(f, 1e9 + i, buf, sizeof buf);
    ASSERT_GT(n, 0U);
    CanFrame g;
    ASSERT_EQ(w::decode(buf, n, g), w::WireStatus::kOk) << i;
    ASSERT_TRUE(same_content(f, g)) << i;
  }
}

// Invalid frames are not encoded, and a too-small buffer gives 0 instead of overflowing.
TEST(UdpWire, EncodeRefusesInvalidFramesAndSmallBuffers) {
  std::uint8_t buf[w::kMaxEncoded];
  CanFrame bad = frame_201();
  bad.dlc = 9;
  EXPECT_EQ(w::encode(bad, 0.0, buf, sizeof buf), 0U);
  bad = frame_201();
  bad.id = 0x800;
  EXPECT_EQ(w::encode(bad, 0.0, buf, sizeof buf), 0U);
  EXPECT_EQ(w::encode(frame_201(), 0.0, buf, 100), 0U);
}

// Missing keys take python-can's defaults (is_extended_id True, dlc = len(data)); unknown keys are skipped;
// data may be an array of ints; ints are accepted for bools.
TEST(UdpWire, DefaultsUnknownKeysAndArrayData) {
  CanFrame f;
  Mp m;
  m.map(3).str("arbitration_id").u(0x10).str("data").raw({0x92, 0x01, 0xCC, 0xFF}).str("is_rx").t();
  ASSERT_EQ(decode(m.b, f), w::WireStatus::kOk);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x10U);
  EXPECT_EQ(f.dlc, 2);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(f.data[1], 0xFF);
  Mp n;
  n.map(4)
      .str("arbitration_id")
      .raw({0xCD, 0x07, 0xFF})
      .str("is_extended_id")
      .u(0)
      .str("channel")
      .str("vcan0")
      .str("x")
      .raw({0x81, 0x91, 0x90, 0xC0});  // unknown nested {[[]]: nil}
  ASSERT_EQ(decode(n.b, f), w::WireStatus::kOk);
  EXPECT_FALSE(f.extended);
  EXPECT_EQ(f.id, 0x7FFU);
  EXPECT_EQ(f.dlc, 0);
}

// What can.Message(check=True) refuses, we refuse too; CAN FD is unsupported here.
TEST(UdpWire, RejectsInconsistentAndFdMessages) {
  CanFrame f;
  const auto base = [] { return Mp{}.str("arbitration_id"); };
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").raw({0xCD, 0x08, 0x00}).str("is_extended_id").f().b, f),
            w::WireStatus::kInvalid);  // 0x800 is not an 11-bit id
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").raw({0xCE, 0x20, 0, 0, 0}).str("is_extended_id").t().b, f),
            w::WireStatus::kInvalid);  // 2^29
  EXPECT_EQ(decode(Mp{}.map(3).str("arbitration_id").u(1).str("dlc").u(3).str("data").raw({0xC4, 2, 1, 2}).b, f),
            w::WireStatus::kInvalid);  // dlc != len(data)
  EXPECT_EQ(decode(Mp{}.map(3)
                       .str("arbitration_id")
                       .u(1)
                       .str("dlc")
                       .u(9)
                       .str("data")
                       .raw({0xC4, 9, 1, 2, 3, 4, 5, 6, 7, 8, 9})
                       .b,
                   f),
            w::WireStatus::kInvalid);  // > 8 bytes
  EXPECT_EQ(
      decode(Mp{}.map(3).str("arbitration_id").u(1).str("is_remote_frame").t().str("data").raw({0xC4, 1, 1}).b, f),
      w::WireStatus::kInvalid);  // remote frame with data
  EXPECT_EQ(decode(Mp{}.map(3).str("arbitration_id").u(1).str("is_remote_frame").t().str("is_error_frame").t().b, f),
            w::WireStatus::kInvalid);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("is_fd").t().b, f), w::WireStatus::kUnsupported);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("bitrate_switch").t().b, f), w::WireStatus::kUnsupported);
  (void)base;
}

// Structural garbage is malformed: wrong top type, non-string keys, wrong value types, missing id,
// trailing bytes, 0xC1, negative ids, and nesting beyond the depth limit.
TEST(UdpWire, RejectsMalformedStructure) {
  CanFrame f;
  EXPECT_EQ(decode({}, f), w::WireStatus::kMalformed);
  EXPECT_EQ(decode({0x90}, f), w::WireStatus::kMalformed);                         // array, not map
  EXPECT_EQ(decode({0x81, 0x01, 0x01}, f), w::WireStatus::kMalformed);             // int key
  EXPECT_EQ(decode(Mp{}.map(1).str("dlc").u(1).b, f), w::WireStatus::kMalformed);  // no arbitration_id
  EXPECT_EQ(decode(Mp{}.map(1).str("arbitration_id").raw({0xFF}).b, f), w::WireStatus::kMalformed);  // -1
  EXPECT_EQ(decode(Mp{}.map(1).str("arbitration_id").str("1").b, f), w::WireStatus::kMalformed);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("is_fd").u(2).b, f), w::WireStatus::kMalformed);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("data").u(5).b, f), w::WireStatus::kMalformed);
  EXPECT_EQ(decode(Mp{}.map(1).str("arbitration_id").u(1).raw({0x00}).b, f), w::WireStatus::kMalformed);  // extra
  EXPECT_EQ(decode(Mp{}.map(1).str("arbitration_id").raw({0xC1}).b, f), w::WireStatus::kMalformed);
  Mp deep;
  deep.map(2).str("arbitration_id").u(1).str("x");
  for (int i = 0; i < 20; ++i) deep.raw({0x91});
  deep.raw({0xC0});
  EXPECT_EQ(decode(deep.b, f), w::WireStatus::kMalformed);
  // Lengths that claim more than the datagram holds.
  EXPECT_EQ(decode({0xDF, 0xFF, 0xFF, 0xFF, 0xFF}, f), w::WireStatus::kMalformed);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("data").raw({0xC6, 0xFF, 0xFF, 0xFF, 0xF0}).b, f),
            w::WireStatus::kMalformed);
  EXPECT_EQ(decode(Mp{}.map(2).str("arbitration_id").u(1).str("data").raw({0xDD, 0x7F, 0xFF, 0xFF, 0xFF}).b, f),
            w::WireStatus::kMalformed);
}

// Every truncation and every single-byte corruption of a valid datagram is handled (never a crash, never
// a read outside the buffer: run under ASan/valgrind to see it), and out is only written on kOk.
TEST(UdpWire, TruncationsAndMutationsNeverCrash) {
  const std::vector<std::uint8_t> good = from_hex(kPyDataFrame);
  CanFrame f;
  for (std::size_t len = 0; len < good.size(); ++len) {
    std::vector<std::uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(len));
    CanFrame untouched;
    untouched.id = 0x5A5;
    f = untouched;
    ASSERT_NE(decode(cut, f), w::WireStatus::kOk) << len;
    ASSERT_TRUE(same_content(f, untouched));
  }
  std::mt19937 rng(99);
  int ok = 0;
  for (int i = 0; i < 200000; ++i) {
    std::vector<std::uint8_t> m = good;
    const int flips = 1 + static_cast<int>(rng() % 4U);
    for (int k = 0; k < flips; ++k) m[rng() % m.size()] = static_cast<std::uint8_t>(rng());
    if (decode(m, f) == w::WireStatus::kOk) {
      ++ok;
      ASSERT_TRUE(f.valid());
    }
  }
  for (int i = 0; i < 100000; ++i) {  // pure noise
    std::vector<std::uint8_t> m(1 + rng() % 64U);
    for (auto& b : m) b = static_cast<std::uint8_t>(rng());
    if (decode(m, f) == w::WireStatus::kOk) {
      ASSERT_TRUE(f.valid());
    }
  }
  EXPECT_GT(ok, 0);  // some mutations (e.g. of data bytes) are still valid messages
}
