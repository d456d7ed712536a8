// calib/io/toml_type_name.hpp — what a TOML value is, in words, for "expected X, found Y"
// messages (the scenario reader here and the gateway's configuration reader).
#pragma once

#include <toml++/toml.h>

#include <string_view>

namespace agw::calib::io {

[[nodiscard]] inline std::string_view toml_type_name(const toml::node& n) noexcept {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

}  // namespace agw::calib::io
