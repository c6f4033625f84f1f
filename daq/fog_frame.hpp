// The FOG unit frames (architecture.md, "FOG unit frame"; docs/protocols/imu.md).
//
// Space unit: 44 bytes, big-endian, 200 Hz:
//
//  0  4  sync FE 81 FF 5A          26  8  4 × temperature int16, LSB 1/256 °C
//  4  2  sample counter u16        34  4  4 × gyro status u8
//  6  4  time tag µs u32           38  2  unit status u16
// 10 16  4 × rate int32, LSB 2⁻²¹ °/s   40  4  CRC-32/MPEG-2 over bytes 0..39
//
// Launch-vehicle unit: 42 bytes, big-endian, 800 Hz:
//  0  4  sync FE 81 FF 5B          34  2  temperature int16 (one, the sensor block), LSB 1/256 °C
//  4  2  sample counter u16        36  1  sensor status u8: b0..b2 gyro 1..3 valid,
//  6  4  time tag µs u32                  b3..b5 accel 1..3 valid, b6 temperature out of range,
// 10 12  3 × gyro rate int32,             b7 start-up
//        LSB 2⁻²¹ °/s              37  1  unit status u8: b7 all valid, b6 boot, b5 config mode,
// 22 12  3 × acceleration int32,          b0 command-link error
//        LSB 2⁻²⁰ m/s²             38  4  CRC-32/MPEG-2 over bytes 0..37
//
// Both decode into one FogFrame (the `unit` field tells which); see the field comments.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::daq {

// The unit types a line may carry (daq/unit_driver.hpp has one driver entry per type).
enum class UnitType : std::uint8_t { space = 0, launch_vehicle = 1 };

inline constexpr std::size_t kFogFrameSize = 44;
inline constexpr std::array<std::uint8_t, 4> kFogSync{0xFE, 0x81, 0xFF, 0x5A};
inline constexpr int kFogGyros = 4;
inline constexpr double kRateLsbDps = 1.0 / 2097152.0;  // 2⁻²¹ °/s
inline constexpr double kTempLsbC = 1.0 / 256.0;

inline constexpr std::size_t kLvFrameSize = 42;
inline constexpr std::array<std::uint8_t, 4> kLvSync{0xFE, 0x81, 0xFF, 0x5B};
inline constexpr int kLvGyros = 3;
inline constexpr int kLvAccels = 3;
inline constexpr double kAccelLsbMps2 = 1.0 / 1048576.0;  // 2⁻²⁰ m/s² (±2048 m/s² full range)
// Largest frame of any unit type (decoder look-ahead).
inline constexpr std::size_t kMaxFrameSize = 44;
// Channels a FogFrame can carry (the space unit's 4 gyros, or the LV unit's 3 gyros + 3 accels).
inline constexpr int kMaxFrameChannels = 6;

// Gyro status bits.
inline constexpr std::uint8_t kGyroValid = 0x80;
inline constexpr std::uint8_t kGyroAdcSaturation = 0x01;
inline constexpr std::uint8_t kGyroOverRange = 0x02;
inline constexpr std::uint8_t kGyroLowOpticalPower = 0x04;
inline constexpr std::uint8_t kGyroTempOutOfRange = 0x08;
inline constexpr std::uint8_t kGyroStartUp = 0x40;
// Unit status bits.
inline constexpr std::uint16_t kUnitAllValid = 0x8000;
inline constexpr std::uint16_t kUnitBoot = 0x4000;
inline constexpr std::uint16_t kUnitConfigMode = 0x2000;
inline constexpr std::uint16_t kUnitCommandLinkError = 0x0001;
// Launch-vehicle sensor status byte (offset 36) and unit status byte (offset 37).
inline constexpr std::uint8_t kLvGyroValid0 = 0x01;   // gyro g (0..2): kLvGyroValid0 << g
inline constexpr std::uint8_t kLvAccelValid0 = 0x08;  // accel a (0..2): kLvAccelValid0 << a
inline constexpr std::uint8_t kLvTempOutOfRange = 0x40;
inline constexpr std::uint8_t kLvStartUp = 0x80;
inline constexpr std::uint8_t kLvSensorsAllValid = 0x3F;
inline constexpr std::uint8_t kLvUnitAllValid = 0x80;
inline constexpr std::uint8_t kLvUnitBoot = 0x40;
inline constexpr std::uint8_t kLvUnitConfigMode = 0x20;
inline constexpr std::uint8_t kLvUnitCommandLinkError = 0x01;

// Raw counts of one frame, exactly as on the wire (lossless).
//  space:           rate[0..3] gyros (LSB kRateLsbDps), temp[0..3], gyro_status[0..3] as on the
//                   wire, unit_status the u16 word; the other slots stay zero.
//  launch_vehicle:  rate[0..2] gyros (kRateLsbDps), rate[3..5] accelerometers (kAccelLsbMps2),
//                   temp[0] the one temperature, unit_status = unit byte << 8 | sensor byte
//                   (both wire bytes, so the frame re-encodes exactly); gyro_status[0..5] is
//                   derived per channel in the space unit's bit meanings: b7 valid (its sensor
//                   bit), b3 temperature out of range, b6 start-up.
struct FogFrame {
  UnitType unit = UnitType::space;
  std::uint16_t counter = 0;
  std::uint32_t time_us = 0;
  std::array<std::int32_t, kMaxFrameChannels> rate{};
  std::array<std::int16_t, kFogGyros> temp{};  // LSB kTempLsbC
  std::array<std::uint8_t, kMaxFrameChannels> gyro_status{};
  std::uint16_t unit_status = 0;

  bool operator==(const FogFrame&) const = default;

  // Space: every gyro has its valid bit and no fault bit, and the unit reports all valid (no
  // boot, no command-link error). Launch vehicle: every sensor valid, no temperature or
  // start-up bit, unit all valid, no boot, no command-link error.
  bool healthy() const;
  // Number of rate/acceleration channels in use (4 or 6) and temperatures (4 or 1).
  int channels() const { return unit == UnitType::space ? kFogGyros : kLvGyros + kLvAccels; }
  int temps() const { return unit == UnitType::space ? kFogGyros : 1; }
};

// Serialises a frame, computing the CRC.
std::array<std::uint8_t, kFogFrameSize> encode_fog_frame(const FogFrame& f);

// Parses 44 bytes that start with the sync; does not check the CRC (the decoder does).
FogFrame parse_fog_frame(std::span<const std::uint8_t, kFogFrameSize> bytes);

// The launch-vehicle frame (f.unit must be launch_vehicle; gyro_status is not on the wire).
std::array<std::uint8_t, kLvFrameSize> encode_lv_frame(const FogFrame& f);
FogFrame parse_lv_frame(std::span<const std::uint8_t, kLvFrameSize> bytes);
// The BIT reply frame (docs/protocols/imu.md): the unit's answer to `?BIT`, interleaved in the
// sample stream between two frames. 28 bytes: sync FE 81 FF 5C, unit type u8, result u8 (0 pass,
// 1 fail), failed sensors u16 (bit i = sensor i; b15 unit-level), 4 × temperature int16 (1/256 °C),
// firmware id u32 (major << 24 | minor << 16 | patch), BIT counter u16, reserved u16, CRC over 0..23.
inline constexpr std::size_t kBitFrameSize = 28;
inline constexpr std::array<std::uint8_t, 4> kBitSync{0xFE, 0x81, 0xFF, 0x5C};
inline constexpr std::uint16_t kBitUnitFailure = 0x8000;

struct BitReply {
  UnitType unit = UnitType::space;
  std::uint16_t failed = 0;  // bit i: sensor i (space: gyros 1..4; LV: gyros 1..3, accels 1..3)
  std::array<std::int16_t, 4> temp{};
  std::uint32_t firmware = 0;
  std::uint16_t counter = 0;

  bool passed() const { return failed == 0; }
  bool operator==(const BitReply&) const = default;
  // "1.2.3"
  std::string firmware_string() const;
  // e.g. "BIT pass (space unit, firmware 1.2.3, BIT #1, 25.0 °C)" or "BIT FAIL: g2 a1 unit (…)".
  std::string describe() const;
};

std::array<std::uint8_t, kBitFrameSize> encode_bit_reply(const BitReply& b);
// Parses 28 bytes that start with the BIT sync (the CRC is checked by the decoder).
BitReply parse_bit_reply(std::span<const std::uint8_t, kBitFrameSize> bytes);

// The identity reply frame (docs/protocols/imu.md): the unit's answer to `?ID`, interleaved in
// the sample stream like the BIT reply. 44 bytes: sync FE 81 FF 5D, unit type u8, reserved u8,
// serial number 12 × ASCII, part number 12 × ASCII, hardware revision 4 × ASCII, firmware id u32
// (as the BIT reply's), reserved u16, CRC-32/MPEG-2 over 0..39. Each text field is printable
// ASCII (0x20..0x7E) left-aligned and NUL-padded: the first NUL ends it and every byte after it
// must be NUL too. A frame whose text fields break that rule is not an identity reply
// (parse_identity_reply gives nullopt; the decoder counts it in identity_rejected). An empty
// serial number is a unit that does not know its own (no identity).
inline constexpr std::size_t kIdFrameSize = 44;
inline constexpr std::array<std::uint8_t, 4> kIdSync{0xFE, 0x81, 0xFF, 0x5D};
inline constexpr std::size_t kIdSerialLength = 12;
inline constexpr std::size_t kIdPartNumberLength = 12;
inline constexpr std::size_t kIdHardwareRevisionLength = 4;

struct IdentityReply {
  UnitType unit = UnitType::space;
  std::string serial;             // ≤ kIdSerialLength printable ASCII; empty: unknown
  std::string part_number;        // ≤ kIdPartNumberLength
  std::string hardware_revision;  // ≤ kIdHardwareRevisionLength
  std::uint32_t firmware = 0;     // major << 24 | minor << 16 | patch (as BitReply::firmware)

  bool operator==(const IdentityReply&) const = default;
  std::string firmware_string() const;
  // e.g. "unit FOG-0001 (part FOG-S4-200 rev A, space unit, firmware 1.2.3)".
  std::string describe() const;
};

// Throws std::invalid_argument naming the field when a text field is too long or not printable.
std::array<std::uint8_t, kIdFrameSize> encode_identity_reply(const IdentityReply& r);
// Parses 44 bytes that start with the identity sync (the CRC is checked by the decoder);
// nullopt when a text field is not printable NUL-padded ASCII (see above).
std::optional<IdentityReply> parse_identity_reply(std::span<const std::uint8_t, kIdFrameSize> bytes);
// True when `s` fits a text field of `length` bytes: at most `length` printable ASCII characters.
bool valid_identity_text(std::string_view s, std::size_t length);

// The per-channel status bytes of an LV frame, derived from its sensor status byte.
std::array<std::uint8_t, kMaxFrameChannels> lv_channel_status(std::uint8_t sensor_status);

// Encodes a frame of either unit type (the wire bytes of f.unit's frame).
std::vector<std::uint8_t> encode_frame(const FogFrame& f);

// SI conversions of raw counts. Rates are rounded to the nearest LSB and saturate at int32.
double accel_counts_to_mps2(std::int32_t counts);
std::int32_t accel_mps2_to_counts(double mps2);
double rate_counts_to_rads(std::int32_t counts);
std::int32_t rate_rads_to_counts(double rads);
double temp_counts_to_c(std::int16_t counts);
std::int16_t temp_c_to_counts(double temp_c);

}  // namespace fogrig::daq
