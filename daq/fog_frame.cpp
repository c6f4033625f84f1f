#include "daq/fog_frame.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "core/units.hpp"
#include "daq/crc32.hpp"

namespace fogrig::daq {

namespace {
void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}
std::uint16_t get16(const std::uint8_t* p) { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }
std::uint32_t frame_get32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
}  // namespace

bool FogFrame::healthy() const {
  if (unit == UnitType::launch_vehicle) {
    const auto sensors = static_cast<std::uint8_t>(unit_status & 0xFF);
    const auto u = static_cast<std::uint8_t>(unit_status >> 8);
    return sensors == kLvSensorsAllValid && (u & kLvUnitAllValid) != 0 &&
           (u & (kLvUnitBoot | kLvUnitCommandLinkError)) == 0;
  }
  for (int g = 0; g < kFogGyros; ++g) {
    const auto s = gyro_status[g];
    if ((s & kGyroValid) == 0 || (s & 0x4F) != 0) return false;
  }
  return (unit_status & kUnitAllValid) != 0 && (unit_status & (kUnitBoot | kUnitCommandLinkError)) == 0;
}

std::array<std::uint8_t, kFogFrameSize> encode_fog_frame(const FogFrame& f) {
  std::array<std::uint8_t, kFogFrameSize> b{};
  for (int i = 0; i < 4; ++i) b[i] = kFogSync[i];
  put16(&b[4], f.counter);
  put32(&b[6], f.time_us);
  for (int g = 0; g < kFogGyros; ++g) put32(&b[10 + 4 * g], static_cast<std::uint32_t>(f.rate[g]));
  for (int g = 0; g < kFogGyros; ++g) put16(&b[26 + 2 * g], static_cast<std::uint16_t>(f.temp[g]));
  for (int g = 0; g < kFogGyros; ++g) b[34 + g] = f.gyro_status[g];
  put16(&b[38], f.unit_status);
  put32(&b[40], crc32_mpeg2(std::span<const std::uint8_t>(b.data(), 40)));
  return b;
}

FogFrame parse_fog_frame(std::span<const std::uint8_t, kFogFrameSize> b) {
  FogFrame f;
  f.counter = get16(&b[4]);
  f.time_us = frame_get32(&b[6]);
  for (int g = 0; g < kFogGyros; ++g) f.rate[g] = static_cast<std::int32_t>(frame_get32(&b[10 + 4 * g]));
  for (int g = 0; g < kFogGyros; ++g) f.temp[g] = static_cast<std::int16_t>(get16(&b[26 + 2 * g]));
  for (int g = 0; g < kFogGyros; ++g) f.gyro_status[g] = b[34 + g];
  f.unit_status = get16(&b[38]);
  return f;
}

std::array<std::uint8_t, kMaxFrameChannels> lv_channel_status(std::uint8_t sensors) {
  std::array<std::uint8_t, kMaxFrameChannels> st{};
  for (int c = 0; c < kLvGyros + kLvAccels; ++c) {
    std::uint8_t v = (sensors >> c) & 1u ? kGyroValid : 0;
    if (sensors & kLvTempOutOfRange) v |= kGyroTempOutOfRange;
    if (sensors & kLvStartUp) v |= kGyroStartUp;
    st[static_cast<std::size_t>(c)] = v;
  }
  return st;
}

std::array<std::uint8_t, kLvFrameSize> encode_lv_frame(const FogFrame& f) {
  std::array<std::uint8_t, kLvFrameSize> b{};
  for (int i = 0; i < 4; ++i) b[i] = kLvSync[i];
  put16(&b[4], f.counter);
  put32(&b[6], f.time_us);
  for (int c = 0; c < kLvGyros + kLvAccels; ++c) put32(&b[10 + 4 * c], static_cast<std::uint32_t>(f.rate[c]));
  put16(&b[34], static_cast<std::uint16_t>(f.temp[0]));
  b[36] = static_cast<std::uint8_t>(f.unit_status & 0xFF);
  b[37] = static_cast<std::uint8_t>(f.unit_status >> 8);
  put32(&b[38], crc32_mpeg2(std::span<const std::uint8_t>(b.data(), kLvFrameSize - 4)));
  return b;
}

FogFrame parse_lv_frame(std::span<const std::uint8_t, kLvFrameSize> b) {
  FogFrame f;
  f.unit = UnitType::launch_vehicle;
  f.counter = get16(&b[4]);
  f.time_us = frame_get32(&b[6]);
  for (int c = 0; c < kLvGyros + kLvAccels; ++c)
    f.rate[c] = static_cast<std::int32_t>(frame_get32(&b[10 + 4 * c]));
  f.temp[0] = static_cast<std::int16_t>(get16(&b[34]));
  f.unit_status = static_cast<std::uint16_t>((b[37] << 8) | b[36]);
  f.gyro_status = lv_channel_status(b[36]);
  return f;
}

std::vector<std::uint8_t> encode_frame(const FogFrame& f) {
  if (f.unit == UnitType::launch_vehicle) {
    const auto b = encode_lv_frame(f);
    return {b.begin(), b.end()};
  }
  const auto b = encode_fog_frame(f);
  return {b.begin(), b.end()};
}

std::array<std::uint8_t, kBitFrameSize> encode_bit_reply(const BitReply& r) {
  std::array<std::uint8_t, kBitFrameSize> b{};
  for (int i = 0; i < 4; ++i) b[i] = kBitSync[i];
  b[4] = static_cast<std::uint8_t>(r.unit);
  b[5] = r.failed == 0 ? 0 : 1;
  put16(&b[6], r.failed);
  for (int t = 0; t < 4; ++t) put16(&b[8 + 2 * t], static_cast<std::uint16_t>(r.temp[t]));
  put32(&b[16], r.firmware);
  put16(&b[20], r.counter);
  put32(&b[24], crc32_mpeg2(std::span<const std::uint8_t>(b.data(), kBitFrameSize - 4)));
  return b;
}

BitReply parse_bit_reply(std::span<const std::uint8_t, kBitFrameSize> b) {
  BitReply r;
  r.unit = b[4] == 1 ? UnitType::launch_vehicle : UnitType::space;
  r.failed = get16(&b[6]);
  if (b[5] != 0 && r.failed == 0) r.failed = kBitUnitFailure;  // "fail" with no sensor named
  for (int t = 0; t < 4; ++t) r.temp[t] = static_cast<std::int16_t>(get16(&b[8 + 2 * t]));
  r.firmware = frame_get32(&b[16]);
  r.counter = get16(&b[20]);
  return r;
}

std::string BitReply::firmware_string() const {
  return std::to_string(firmware >> 24) + "." + std::to_string((firmware >> 16) & 0xFF) + "." +
         std::to_string(firmware & 0xFFFF);
}

std::string BitReply::describe() const {
  const bool lv = unit == UnitType::launch_vehicle;
  std::string s = passed() ? "BIT pass" : "BIT FAIL:";
  if (!passed()) {
    for (int i = 0; i < (lv ? 6 : 4); ++i) {
      if ((failed >> i) & 1u) {
        s += ' ';
        s += lv && i >= 3 ? 'a' : 'g';
        s += std::to_string(lv && i >= 3 ? i - 2 : i + 1);
      }
    }
    if (failed & kBitUnitFailure) s += " unit";
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", temp[0] * kTempLsbC);
  s += std::string(" (") + (lv ? "launch-vehicle" : "space") + " unit, firmware " + firmware_string() +
       ", BIT #" + std::to_string(counter) + ", " + buf + " °C)";
  return s;
}

namespace {
std::string firmware_text(std::uint32_t firmware) {
  return std::to_string(firmware >> 24) + "." + std::to_string((firmware >> 16) & 0xFF) + "." +
         std::to_string(firmware & 0xFFFF);
}
void put_text(std::uint8_t* p, std::string_view s, std::size_t length, const char* field) {
  if (!valid_identity_text(s, length))
    throw std::invalid_argument(std::string("identity reply: ") + field + ": \"" + std::string(s) +
                                "\" is not at most " + std::to_string(length) +
                                " printable ASCII characters");
  for (std::size_t i = 0; i < length; ++i) p[i] = i < s.size() ? static_cast<std::uint8_t>(s[i]) : 0;
}
// The text of a NUL-padded field, or nullopt when it is not printable ASCII + NUL padding.
std::optional<std::string> get_text(const std::uint8_t* p, std::size_t length) {
  std::size_t n = 0;
  while (n < length && p[n] != 0) {
    if (p[n] < 0x20 || p[n] > 0x7E) return std::nullopt;
    ++n;
  }
  for (std::size_t i = n; i < length; ++i)
    if (p[i] != 0) return std::nullopt;
  return std::string(reinterpret_cast<const char*>(p), n);
}
}  // namespace

bool valid_identity_text(std::string_view s, std::size_t length) {
  if (s.size() > length) return false;
  for (const char c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E) return false;
  return true;
}

std::array<std::uint8_t, kIdFrameSize> encode_identity_reply(const IdentityReply& r) {
  std::array<std::uint8_t, kIdFrameSize> b{};
  for (int i = 0; i < 4; ++i) b[i] = kIdSync[i];
  b[4] = static_cast<std::uint8_t>(r.unit);
  put_text(&b[6], r.serial, kIdSerialLength, "serial");
  put_text(&b[18], r.part_number, kIdPartNumberLength, "part_number");
  put_text(&b[30], r.hardware_revision, kIdHardwareRevisionLength, "hardware_revision");
  put32(&b[34], r.firmware);
  put32(&b[40], crc32_mpeg2(std::span<const std::uint8_t>(b.data(), kIdFrameSize - 4)));
  return b;
}

std::optional<IdentityReply> parse_identity_reply(std::span<const std::uint8_t, kIdFrameSize> b) {
  IdentityReply r;
  r.unit = b[4] == 1 ? UnitType::launch_vehicle : UnitType::space;
  auto serial = get_text(&b[6], kIdSerialLength);
  auto part = get_text(&b[18], kIdPartNumberLength);
  auto rev = get_text(&b[30], kIdHardwareRevisionLength);
  if (!serial || !part || !rev) return std::nullopt;
  r.serial = std::move(*serial);
  r.part_number = std::move(*part);
  r.hardware_revision = std::move(*rev);
  r.firmware = frame_get32(&b[34]);
  return r;
}

std::string IdentityReply::firmware_string() const { return firmware_text(firmware); }

std::string IdentityReply::describe() const {
  return "unit " + (serial.empty() ? std::string("with no serial number") : serial) + " (part " +
         (part_number.empty() ? std::string("?") : part_number) + " rev " +
         (hardware_revision.empty() ? std::string("?") : hardware_revision) + ", " +
         (unit == UnitType::launch_vehicle ? "launch-vehicle" : "space") + " unit, firmware " +
         firmware_string() + ")";
}

double accel_counts_to_mps2(std::int32_t counts) { return counts * kAccelLsbMps2; }

std::int32_t accel_mps2_to_counts(double mps2) {
  const double c = std::nearbyint(mps2 / kAccelLsbMps2);
  if (c >= static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    return std::numeric_limits<std::int32_t>::max();
  if (c <= static_cast<double>(std::numeric_limits<std::int32_t>::min()))
    return std::numeric_limits<std::int32_t>::min();
  return static_cast<std::int32_t>(c);
}

double rate_counts_to_rads(std::int32_t counts) { return units::dps_to_rads(counts * kRateLsbDps); }

std::int32_t rate_rads_to_counts(double rads) {
  const double c = std::nearbyint(units::rads_to_dps(rads) / kRateLsbDps);
  if (c >= static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    return std::numeric_limits<std::int32_t>::max();
  if (c <= static_cast<double>(std::numeric_limits<std::int32_t>::min()))
    return std::numeric_limits<std::int32_t>::min();
  return static_cast<std::int32_t>(c);
}

double temp_counts_to_c(std::int16_t counts) { return counts * kTempLsbC; }

std::int16_t temp_c_to_counts(double temp_c) {
  const double c = std::nearbyint(temp_c / kTempLsbC);
  if (c >= 32767.0) return 32767;
  if (c <= -32768.0) return -32768;
  return static_cast<std::int16_t>(c);
}

}  // namespace fogrig::daq
