// The generated message functions, compiled on their own as the generator's .c file is.
#include "protocol/bench/generated_messages.hpp"

namespace agw::protocol::generated {

int angle_data_unpack(AngleData* dst, const std::uint8_t* src, std::size_t size) {
  return inlined::angle_data_unpack(dst, src, size);
}
int angle_data_pack(std::uint8_t* dst, const AngleData* src, std::size_t size) {
  return inlined::angle_data_pack(dst, src, size);
}
double angle_data_angle_decode(std::uint16_t value) {
  return inlined::angle_data_angle_decode(value);
}
double angle_data_velocity_decode(std::int32_t value) {
  return inlined::angle_data_velocity_decode(value);
}
std::uint16_t angle_data_angle_encode(double value) {
  return inlined::angle_data_angle_encode(value);
}
std::int16_t angle_data_turns_encode(double value) {
  return inlined::angle_data_turns_encode(value);
}
std::int32_t angle_data_velocity_encode(double value) {
  return inlined::angle_data_velocity_encode(value);
}
std::uint8_t angle_data_u8_encode(double value) {
  return inlined::angle_data_u8_encode(value);
}
bool angle_data_alive_counter_is_in_range(std::uint8_t value) {
  return inlined::angle_data_alive_counter_is_in_range(value);
}
bool angle_data_status_is_in_range(std::uint8_t value) {
  return inlined::angle_data_status_is_in_range(value);
}
bool angle_data_security_disabled_is_in_range(std::uint8_t value) {
  return inlined::angle_data_security_disabled_is_in_range(value);
}
bool angle_data_angle_is_in_range(std::uint16_t value) {
  return inlined::angle_data_angle_is_in_range(value);
}
bool angle_data_turns_is_in_range(std::int16_t value) {
  return inlined::angle_data_turns_is_in_range(value);
}
bool angle_data_velocity_is_in_range(std::int32_t value) {
  return inlined::angle_data_velocity_is_in_range(value);
}
int radar_track_unpack(RadarTrack* dst, const std::uint8_t* src, std::size_t size) {
  return inlined::radar_track_unpack(dst, src, size);
}
int radar_track_pack(std::uint8_t* dst, const RadarTrack* src, std::size_t size) {
  return inlined::radar_track_pack(dst, src, size);
}
double radar_track_range_decode(std::uint16_t value) {
  return inlined::radar_track_range_decode(value);
}
double radar_track_angle_decode(std::int16_t value) {
  return inlined::radar_track_angle_decode(value);
}
double radar_track_range_rate_decode(std::int16_t value) {
  return inlined::radar_track_range_rate_decode(value);
}
double radar_track_width_decode(std::uint8_t value) {
  return inlined::radar_track_width_decode(value);
}
double radar_track_amplitude_decode(std::int8_t value) {
  return inlined::radar_track_amplitude_decode(value);
}
std::uint16_t radar_track_range_encode(double value) {
  return inlined::radar_track_range_encode(value);
}
std::int16_t radar_track_angle_encode(double value) {
  return inlined::radar_track_angle_encode(value);
}
std::int16_t radar_track_range_rate_encode(double value) {
  return inlined::radar_track_range_rate_encode(value);
}
std::uint8_t radar_track_width_encode(double value) {
  return inlined::radar_track_width_encode(value);
}
std::int8_t radar_track_amplitude_encode(double value) {
  return inlined::radar_track_amplitude_encode(value);
}
std::uint8_t radar_track_u8_encode(double value) {
  return inlined::radar_track_u8_encode(value);
}
bool radar_track_u8_is_in_range(std::uint8_t value, std::uint8_t maximum) {
  return inlined::radar_track_u8_is_in_range(value, maximum);
}
bool radar_track_range_is_in_range(std::uint16_t value) {
  return inlined::radar_track_range_is_in_range(value);
}
bool radar_track_angle_is_in_range(std::int16_t value) {
  return inlined::radar_track_angle_is_in_range(value);
}
bool radar_track_range_rate_is_in_range(std::int16_t value) {
  return inlined::radar_track_range_rate_is_in_range(value);
}
bool radar_track_amplitude_is_in_range(std::int8_t value) {
  return inlined::radar_track_amplitude_is_in_range(value);
}

}  // namespace agw::protocol::generated
