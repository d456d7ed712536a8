// protocol/bench/generated_messages.hpp — the C a DBC code generator emits for two messages, the
// baseline of the codec benchmarks: AngleData of dbc/angle_gateway.dbc (7 Intel signals) and
// RadarTrack, 11 Motorola signals filling 8 bytes. Written the way cantools' C generator writes
// them (its c_source.py templates): per-byte pack/unpack helpers, a struct of raw fields, one
// decode/encode function per scaled signal, *_is_in_range() checks. The encode functions round
// half away from zero (the generator truncates; a codec that rounds is compared with C that
// rounds). The message functions are compiled on their own (generated_messages.cpp), as the
// generator's .c file is; `inlined::` holds the same code for callers that see it (LTO).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace agw::protocol::generated {

// BO_ 400 AngleData: 8 AngleGateway (dbc/angle_gateway.dbc)
struct AngleData {
  std::uint8_t crc, alive_counter, status, security_disabled;
  std::uint16_t angle;
  std::int16_t turns;
  std::int32_t velocity;
};
// BO_ 1280 RadarTrack: 8 Radar — 11 Motorola signals filling the frame.
struct RadarTrack {
  std::uint8_t track_id, status;
  std::uint16_t range;
  std::int16_t angle, range_rate;
  std::uint8_t moving, width, quality;
  std::int8_t amplitude;
  std::uint8_t counter, crc4;
};

// ---- compiled on their own (generated_messages.cpp) -----------------------------------------
int angle_data_unpack(AngleData* dst, const std::uint8_t* src, std::size_t size);
int angle_data_pack(std::uint8_t* dst, const AngleData* src, std::size_t size);
double angle_data_angle_decode(std::uint16_t value);
double angle_data_velocity_decode(std::int32_t value);
std::uint16_t angle_data_angle_encode(double value);
std::int16_t angle_data_turns_encode(double value);
std::int32_t angle_data_velocity_encode(double value);
std::uint8_t angle_data_u8_encode(double value);
bool angle_data_alive_counter_is_in_range(std::uint8_t value);
bool angle_data_status_is_in_range(std::uint8_t value);
bool angle_data_security_disabled_is_in_range(std::uint8_t value);
bool angle_data_angle_is_in_range(std::uint16_t value);
bool angle_data_turns_is_in_range(std::int16_t value);
bool angle_data_velocity_is_in_range(std::int32_t value);
int radar_track_unpack(RadarTrack* dst, const std::uint8_t* src, std::size_t size);
int radar_track_pack(std::uint8_t* dst, const RadarTrack* src, std::size_t size);
double radar_track_range_decode(std::uint16_t value);
double radar_track_angle_decode(std::int16_t value);
double radar_track_range_rate_decode(std::int16_t value);
double radar_track_width_decode(std::uint8_t value);
double radar_track_amplitude_decode(std::int8_t value);
std::uint16_t radar_track_range_encode(double value);
std::int16_t radar_track_angle_encode(double value);
std::int16_t radar_track_range_rate_encode(double value);
std::uint8_t radar_track_width_encode(double value);
std::int8_t radar_track_amplitude_encode(double value);
std::uint8_t radar_track_u8_encode(double value);
/// The generator's per-signal checks of the 8-bit-or-less unsigned fields, by their maximum.
bool radar_track_u8_is_in_range(std::uint8_t value, std::uint8_t maximum);
bool radar_track_range_is_in_range(std::uint16_t value);
bool radar_track_angle_is_in_range(std::int16_t value);
bool radar_track_range_rate_is_in_range(std::int16_t value);
bool radar_track_amplitude_is_in_range(std::int8_t value);

// ---- the same code, visible to the caller ----------------------------------------------------
namespace inlined {
inline std::uint8_t unpack_right_shift_u8(std::uint8_t value, std::uint8_t shift,
                                          std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value & mask) >> shift);
}
inline std::uint16_t unpack_right_shift_u16(std::uint8_t value, std::uint8_t shift,
                                            std::uint8_t mask) {
  return static_cast<std::uint16_t>(static_cast<std::uint16_t>(value & mask) >> shift);
}
inline std::uint16_t unpack_left_shift_u16(std::uint8_t value, std::uint8_t shift,
                                           std::uint8_t mask) {
  return static_cast<std::uint16_t>(static_cast<std::uint16_t>(value & mask) << shift);
}
inline std::uint32_t unpack_right_shift_u32(std::uint8_t value, std::uint8_t shift,
                                            std::uint8_t mask) {
  return static_cast<std::uint32_t>(value & mask) >> shift;
}
inline std::uint32_t unpack_left_shift_u32(std::uint8_t value, std::uint8_t shift,
                                           std::uint8_t mask) {
  return static_cast<std::uint32_t>(value & mask) << shift;
}
inline std::uint8_t pack_left_shift_u8(std::uint8_t value, std::uint8_t shift, std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value << shift) & mask);
}
inline std::uint8_t pack_right_shift_u8(std::uint8_t value, std::uint8_t shift, std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value >> shift) & mask);
}
inline std::uint8_t pack_left_shift_u16(std::uint16_t value, std::uint8_t shift,
                                        std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value << shift) & mask);
}
inline std::uint8_t pack_right_shift_u16(std::uint16_t value, std::uint8_t shift,
                                         std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value >> shift) & mask);
}
inline std::uint8_t pack_left_shift_u32(std::uint32_t value, std::uint8_t shift,
                                        std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value << shift) & mask);
}
inline std::uint8_t pack_right_shift_u32(std::uint32_t value, std::uint8_t shift,
                                         std::uint8_t mask) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(value >> shift) & mask);
}
/// Rounding half away from zero, inline (what a generator that rounds would emit).
inline double round_away(double v) {
  return v >= 0.0 ? v + 0.5 : v - 0.5;  // then truncated by the cast to the raw type
}

inline int angle_data_unpack(AngleData* dst, const std::uint8_t* src, std::size_t size) {
  if (size < 8u) return -1;
  dst->crc = unpack_right_shift_u8(src[0], 0u, 0xffu);
  dst->alive_counter = unpack_right_shift_u8(src[1], 0u, 0x0fu);
  dst->status = unpack_right_shift_u8(src[1], 4u, 0x70u);
  dst->security_disabled = unpack_right_shift_u8(src[1], 7u, 0x80u);
  dst->angle = unpack_right_shift_u16(src[2], 0u, 0xffu);
  dst->angle = static_cast<std::uint16_t>(dst->angle | unpack_left_shift_u16(src[3], 8u, 0xffu));
  std::uint16_t turns = unpack_right_shift_u16(src[4], 0u, 0xffu);
  turns = static_cast<std::uint16_t>(turns | unpack_left_shift_u16(src[5], 8u, 0x3fu));
  if ((turns & (1u << 13)) != 0u) turns = static_cast<std::uint16_t>(turns | 0xc000u);
  dst->turns = static_cast<std::int16_t>(turns);
  std::uint32_t velocity = unpack_right_shift_u32(src[5], 6u, 0xc0u);
  velocity |= unpack_left_shift_u32(src[6], 2u, 0xffu);
  velocity |= unpack_left_shift_u32(src[7], 10u, 0xffu);
  if ((velocity & (1u << 17)) != 0u) velocity |= 0xfffc0000u;
  dst->velocity = static_cast<std::int32_t>(velocity);
  return 0;
}

inline int angle_data_pack(std::uint8_t* dst, const AngleData* src, std::size_t size) {
  if (size < 8u) return -1;
  std::memset(dst, 0, 8);
  dst[0] |= pack_left_shift_u8(src->crc, 0u, 0xffu);
  dst[1] |= pack_left_shift_u8(src->alive_counter, 0u, 0x0fu);
  dst[1] |= pack_left_shift_u8(src->status, 4u, 0x70u);
  dst[1] |= pack_left_shift_u8(src->security_disabled, 7u, 0x80u);
  dst[2] |= pack_left_shift_u16(src->angle, 0u, 0xffu);
  dst[3] |= pack_right_shift_u16(src->angle, 8u, 0xffu);
  const auto turns = static_cast<std::uint16_t>(src->turns);
  dst[4] |= pack_left_shift_u16(turns, 0u, 0xffu);
  dst[5] |= pack_right_shift_u16(turns, 8u, 0x3fu);
  const auto velocity = static_cast<std::uint32_t>(src->velocity);
  dst[5] |= pack_left_shift_u32(velocity, 6u, 0xc0u);
  dst[6] |= pack_right_shift_u32(velocity, 2u, 0xffu);
  dst[7] |= pack_right_shift_u32(velocity, 10u, 0xffu);
  return 8;
}

inline double angle_data_angle_decode(std::uint16_t value) {
  return static_cast<double>(value) * 0.01;
}
inline double angle_data_velocity_decode(std::int32_t value) {
  return static_cast<double>(value) * 0.5;
}
inline std::uint16_t angle_data_angle_encode(double value) {
  return static_cast<std::uint16_t>(round_away(value / 0.01));
}
inline std::int16_t angle_data_turns_encode(double value) {
  return static_cast<std::int16_t>(round_away(value));
}
inline std::int32_t angle_data_velocity_encode(double value) {
  return static_cast<std::int32_t>(round_away(value / 0.5));
}
inline std::uint8_t angle_data_u8_encode(double value) {
  return static_cast<std::uint8_t>(round_away(value));
}
inline bool angle_data_alive_counter_is_in_range(std::uint8_t value) {
  return value <= 14u;
}
inline bool angle_data_status_is_in_range(std::uint8_t value) {
  return value <= 4u;
}
inline bool angle_data_security_disabled_is_in_range(std::uint8_t value) {
  return value <= 1u;
}
inline bool angle_data_angle_is_in_range(std::uint16_t value) {
  return value <= 35999u;
}
inline bool angle_data_turns_is_in_range(std::int16_t value) {
  return value >= -8191 && value <= 8191;
}
inline bool angle_data_velocity_is_in_range(std::int32_t value) {
  return value >= -131070 && value <= 131070;
}

inline int radar_track_unpack(RadarTrack* dst, const std::uint8_t* src, std::size_t size) {
  if (size < 8u) return -1;
  dst->track_id = unpack_right_shift_u8(src[0], 2u, 0xfcu);
  dst->status = unpack_right_shift_u8(src[0], 0u, 0x03u);
  std::uint16_t range = unpack_left_shift_u16(src[1], 4u, 0xffu);
  range = static_cast<std::uint16_t>(range | unpack_right_shift_u16(src[2], 4u, 0xf0u));
  dst->range = range;
  std::uint16_t angle = unpack_left_shift_u16(src[2], 6u, 0x0fu);
  angle = static_cast<std::uint16_t>(angle | unpack_right_shift_u16(src[3], 2u, 0xfcu));
  if ((angle & (1u << 9)) != 0u) angle = static_cast<std::uint16_t>(angle | 0xfc00u);
  dst->angle = static_cast<std::int16_t>(angle);
  std::uint16_t rate = unpack_left_shift_u16(src[3], 9u, 0x03u);
  rate = static_cast<std::uint16_t>(rate | unpack_left_shift_u16(src[4], 1u, 0xffu));
  rate = static_cast<std::uint16_t>(rate | unpack_right_shift_u16(src[5], 7u, 0x80u));
  if ((rate & (1u << 10)) != 0u) rate = static_cast<std::uint16_t>(rate | 0xf800u);
  dst->range_rate = static_cast<std::int16_t>(rate);
  dst->moving = unpack_right_shift_u8(src[5], 6u, 0x40u);
  dst->width = unpack_right_shift_u8(src[5], 2u, 0x3cu);
  dst->quality = unpack_right_shift_u8(src[5], 0u, 0x03u);
  dst->amplitude = static_cast<std::int8_t>(unpack_right_shift_u8(src[6], 0u, 0xffu));
  dst->counter = unpack_right_shift_u8(src[7], 4u, 0xf0u);
  dst->crc4 = unpack_right_shift_u8(src[7], 0u, 0x0fu);
  return 0;
}

inline int radar_track_pack(std::uint8_t* dst, const RadarTrack* src, std::size_t size) {
  if (size < 8u) return -1;
  std::memset(dst, 0, 8);
  dst[0] |= pack_left_shift_u8(src->track_id, 2u, 0xfcu);
  dst[0] |= pack_left_shift_u8(src->status, 0u, 0x03u);
  dst[1] |= pack_right_shift_u16(src->range, 4u, 0xffu);
  dst[2] |= pack_left_shift_u16(src->range, 4u, 0xf0u);
  const auto angle = static_cast<std::uint16_t>(src->angle);
  dst[2] |= pack_right_shift_u16(angle, 6u, 0x0fu);
  dst[3] |= pack_left_shift_u16(angle, 2u, 0xfcu);
  const auto rate = static_cast<std::uint16_t>(src->range_rate);
  dst[3] |= pack_right_shift_u16(rate, 9u, 0x03u);
  dst[4] |= pack_right_shift_u16(rate, 1u, 0xffu);
  dst[5] |= pack_left_shift_u16(rate, 7u, 0x80u);
  dst[5] |= pack_left_shift_u8(src->moving, 6u, 0x40u);
  dst[5] |= pack_left_shift_u8(src->width, 2u, 0x3cu);
  dst[5] |= pack_left_shift_u8(src->quality, 0u, 0x03u);
  dst[6] |= pack_left_shift_u8(static_cast<std::uint8_t>(src->amplitude), 0u, 0xffu);
  dst[7] |= pack_left_shift_u8(src->counter, 4u, 0xf0u);
  dst[7] |= pack_left_shift_u8(src->crc4, 0u, 0x0fu);
  return 8;
}

inline double radar_track_range_decode(std::uint16_t value) {
  return static_cast<double>(value) * 0.05;
}
inline double radar_track_angle_decode(std::int16_t value) {
  return static_cast<double>(value) * 0.1;
}
inline double radar_track_range_rate_decode(std::int16_t value) {
  return static_cast<double>(value) * 0.05;
}
inline double radar_track_width_decode(std::uint8_t value) {
  return static_cast<double>(value) * 0.25;
}
inline double radar_track_amplitude_decode(std::int8_t value) {
  return static_cast<double>(value) * 0.5 + -20.0;
}
inline std::uint16_t radar_track_range_encode(double value) {
  return static_cast<std::uint16_t>(round_away(value / 0.05));
}
inline std::int16_t radar_track_angle_encode(double value) {
  return static_cast<std::int16_t>(round_away(value / 0.1));
}
inline std::int16_t radar_track_range_rate_encode(double value) {
  return static_cast<std::int16_t>(round_away(value / 0.05));
}
inline std::uint8_t radar_track_width_encode(double value) {
  return static_cast<std::uint8_t>(round_away(value / 0.25));
}
inline std::int8_t radar_track_amplitude_encode(double value) {
  return static_cast<std::int8_t>(round_away((value - -20.0) / 0.5));
}
inline std::uint8_t radar_track_u8_encode(double value) {
  return static_cast<std::uint8_t>(round_away(value));
}
inline bool radar_track_u8_is_in_range(std::uint8_t value, std::uint8_t maximum) {
  return value <= maximum;
}
inline bool radar_track_range_is_in_range(std::uint16_t value) {
  return value <= 4095u;
}
inline bool radar_track_angle_is_in_range(std::int16_t value) {
  return value >= -512 && value <= 511;
}
inline bool radar_track_range_rate_is_in_range(std::int16_t value) {
  return value >= -1024 && value <= 1023;
}
inline bool radar_track_amplitude_is_in_range(std::int8_t value) {
  (void)value;  // [-84|43.5] covers every raw value of the 8 bits: the generator's check is empty
  return true;
}
}  // namespace inlined

}  // namespace agw::protocol::generated
