#include "gateway/source/hw/pin_mapping.hpp"

namespace agw::gateway::source::hw {

PinMapping PinMapping::make(Orientation o, int counter_direction) noexcept {
  const std::int8_t dir = counter_direction < 0 ? std::int8_t{-1} : std::int8_t{+1};
  PinMapping m;
  m.swap_cos = true;  // cos_diff = −COS in both orientations
  if (o == Orientation::kTiMeasured) {
    m.swap_sin = false;
    m.invert_q0 = false;
    m.count_sign = dir;
  } else {
    m.swap_sin = true;
    m.invert_q0 = true;
    m.count_sign = static_cast<std::int8_t>(-dir);
  }
  m.invert_q1 = false;
  return m;
}

void PinMapping::apply(const TiPins& p, calib::Sample& out) const noexcept {
  out.sin_p = swap_sin ? p.sin_n : p.sin_p;
  out.sin_n = swap_sin ? p.sin_p : p.sin_n;
  out.cos_p = swap_cos ? p.cos_n : p.cos_p;
  out.cos_n = swap_cos ? p.cos_p : p.cos_n;
  out.q0 = p.q0 != invert_q0;
  out.q1 = p.q1 != invert_q1;
  out.has_quadrant_count = p.has_count;
  out.quadrant_count = p.has_count ? wrap_count11(std::int64_t{count_sign} * p.count) : 0;
}

}  // namespace agw::gateway::source::hw
