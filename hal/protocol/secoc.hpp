// Authenticated motor commands (the native protocol's optional [security] auth = cmac), in the style of
// AUTOSAR SecOC: a truncated MAC over the data id, the payload and a freshness value.
//   MAC = the first 4 bytes (most significant first, SecOC truncation) of
//         CMAC-AES128(key, FV (8 bytes, big-endian) | id R (2 bytes, low first) | MotorCommandR payload |
//                          id L (2 bytes) | MotorCommandL payload)
//   FV  = the firmware's cycle index k (64 bits); on the wire its truncation, CommandCounter = k mod 256,
//         which the command frames already carry. The receiver rebuilds FV from its last verified FV and
//         the 8-bit step (1..255) and accepts only a MAC that verifies with it: an old frame (another FV)
//         and a frame of a node without the key never verify.
// One CommandMac frame (0x203, hal/protocol/wmr.dbc) per cycle after the two MotorCommands carries it;
// the command frames themselves are unchanged. CMAC-AES128 from Debian's libnettle (nettle/cmac.h, RFC
// 4493; no heap: the keyed context is a plain struct), no hand-written crypto.
// Key: 16 bytes per robot from a file readable only by the service (read_key_file: a regular file, no
// group/other permission bits, exactly 32 hex digits and an optional newline).
#pragma once

#include <nettle/cmac.h>

#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/can/can_frame.hpp"

namespace wmr::hal::protocol::secoc {

inline constexpr std::size_t kKeyBytes = 16;  // AES-128
inline constexpr std::size_t kMacBytes = 4;   // truncated MAC on the wire

using Key = std::array<std::uint8_t, kKeyBytes>;

class CommandAuthenticator {
 public:
  CommandAuthenticator() = default;
  void set_key(const Key& key);
  [[nodiscard]] bool keyed() const { return keyed_; }
  // The truncated MAC of the command pair of freshness value fv.
  [[nodiscard]] std::uint32_t mac(std::uint64_t fv, const CanFrame& right, const CanFrame& left) const;

 private:
  struct cmac_aes128_ctx keyed_ctx_ {};  // after set_key: copied for every MAC (the copy is updated)
  bool keyed_ = false;
};

// The receiver's freshness: the FV a frame with 8-bit counter c claims, given the last verified FV
// (none yet: FV = c, a firmware that started at k = 0).
[[nodiscard]] std::uint64_t rebuild_fv(bool have_last, std::uint64_t last_fv, std::uint8_t counter);

enum class KeyFileError : std::uint8_t {
  kOk = 0,
  kCannotOpen,
  kNotRegular,
  kReadableByOthers,  // group or other permission bits set
  kBadContent,        // not exactly 32 hex digits (+ optional newline)
};
[[nodiscard]] const char* to_string(KeyFileError e);
// Reads the key (start-up only). On an error key is untouched; mode_out holds the file's permission bits.
[[nodiscard]] KeyFileError read_key_file(const char* path, Key& key, unsigned& mode_out);

}  // namespace wmr::hal::protocol::secoc
