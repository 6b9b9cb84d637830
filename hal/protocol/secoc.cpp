#include "hal/protocol/secoc.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace wmr::hal::protocol::secoc {

namespace {
constexpr std::size_t kFvBytes = 8;
constexpr std::size_t kIdBytes = 2;
constexpr std::size_t kHexChars = 2 * kKeyBytes;
constexpr unsigned kGroupOtherBits = 077;

void feed_frame(struct cmac_aes128_ctx* ctx, const CanFrame& f) {
  const std::uint8_t id[kIdBytes] = {static_cast<std::uint8_t>(f.id & 0xFFU),
                                     static_cast<std::uint8_t>((f.id >> 8U) & 0xFFU)};
  cmac_aes128_update(ctx, kIdBytes, id);
  cmac_aes128_update(ctx, f.dlc, f.data.data());
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

void CommandAuthenticator::set_key(const Key& key) {
  cmac_aes128_set_key(&keyed_ctx_, key.data());
  keyed_ = true;
}

std::uint32_t CommandAuthenticator::mac(std::uint64_t fv, const CanFrame& right, const CanFrame& left) const {
  struct cmac_aes128_ctx ctx = keyed_ctx_;
  std::uint8_t fv_bytes[kFvBytes];
  for (std::size_t i = 0; i < kFvBytes; ++i) fv_bytes[i] = static_cast<std::uint8_t>(fv >> (8U * (kFvBytes - 1U - i)));
  cmac_aes128_update(&ctx, kFvBytes, fv_bytes);
  feed_frame(&ctx, right);
  feed_frame(&ctx, left);
  std::uint8_t digest[kMacBytes];
  cmac_aes128_digest(&ctx, kMacBytes, digest);  // nettle truncates to the first kMacBytes bytes
  return (static_cast<std::uint32_t>(digest[0]) << 24U) | (static_cast<std::uint32_t>(digest[1]) << 16U) |
         (static_cast<std::uint32_t>(digest[2]) << 8U) | static_cast<std::uint32_t>(digest[3]);
}

std::uint64_t rebuild_fv(bool have_last, std::uint64_t last_fv, std::uint8_t counter) {
  if (!have_last) return counter;
  const auto step = static_cast<std::uint8_t>(counter - static_cast<std::uint8_t>(last_fv & 0xFFU));
  return last_fv + (step == 0U ? 256U : step);  // the same counter again: the next wrap (never the old FV)
}

const char* to_string(KeyFileError e) {
  switch (e) {
    case KeyFileError::kOk:
      return "ok";
    case KeyFileError::kCannotOpen:
      return "cannot open";
    case KeyFileError::kNotRegular:
      return "not a regular file";
    case KeyFileError::kReadableByOthers:
      return "readable or writable by group/others (chmod 600)";
    case KeyFileError::kBadContent:
      return "not 32 hex digits (a 128-bit key)";
  }
  return "unknown";
}

KeyFileError read_key_file(const char* path, Key& key, unsigned& mode_out) {
  mode_out = 0;
  const int fd = ::open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return KeyFileError::kCannotOpen;
  struct stat st {};
  KeyFileError err = KeyFileError::kOk;
  if (::fstat(fd, &st) != 0) {
    err = KeyFileError::kCannotOpen;
  } else {
    mode_out = static_cast<unsigned>(st.st_mode) & 07777U;
    if (!S_ISREG(st.st_mode)) {
      err = KeyFileError::kNotRegular;
    } else if ((static_cast<unsigned>(st.st_mode) & kGroupOtherBits) != 0U) {
      err = KeyFileError::kReadableByOthers;
    }
  }
  char buf[kHexChars + 3] = {};
  ssize_t n = 0;
  if (err == KeyFileError::kOk) {
    n = ::read(fd, buf, sizeof buf);
    const bool newline_ok =
        n == static_cast<ssize_t>(kHexChars) || (n == static_cast<ssize_t>(kHexChars + 1) && buf[kHexChars] == '\n');
    if (!newline_ok) err = KeyFileError::kBadContent;
  }
  ::close(fd);
  if (err != KeyFileError::kOk) return err;
  Key k{};
  for (std::size_t i = 0; i < kKeyBytes; ++i) {
    const int hi = hex_value(buf[2 * i]);
    const int lo = hex_value(buf[2 * i + 1]);
    if (hi < 0 || lo < 0) return KeyFileError::kBadContent;
    k[i] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  key = k;
  return KeyFileError::kOk;
}

}  // namespace wmr::hal::protocol::secoc
