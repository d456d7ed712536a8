// calib/io/src/toml_reader.cpp — see toml_reader.hpp.
#include "calib/io/toml_reader.hpp"

#include <fmt/format.h>

#include <cmath>

namespace agw::calib::io {

std::string_view toml_type_name(const toml::node& n) noexcept {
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

std::string quoted_names(std::span<const std::string_view> names) {
  std::string out;
  for (const std::string_view name : names)
    out += fmt::format("{}\"{}\"", out.empty() ? "" : ", ", name);
  return out;
}

bool TomlReader::fail(IoErrc code, const toml::source_region& where, std::string message) {
  if (!error)
    error = IoError{make_error_code(code), file_, where.begin.line, where.begin.column,
                    std::move(message)};
  return false;
}

bool TomlReader::wrong_type(const toml::node& n, const std::string& path,
                            std::string_view expected) {
  return fail(IoErrc::kWrongType, n.source(),
              fmt::format("{}: expected {}, found {}", path, expected, toml_type_name(n)));
}

const toml::table* TomlReader::as_table(const toml::node& n, const std::string& path) {
  const toml::table* t = n.as_table();
  if (t == nullptr) wrong_type(n, path, "a table");
  return t;
}

bool TomlReader::fields(const toml::table& t, const std::string& path,
                        std::span<const Field> known) {
  for (auto&& [key, node] : t) {
    const Field* field = nullptr;
    for (const Field& f : known)
      if (f.key == key.str()) field = &f;
    if (field == nullptr) {
      std::string list;
      for (const Field& f : known)
        list += fmt::format("{}{}", list.empty() ? "" : ", ", f.key);
      return fail(IoErrc::kUnknownKey, key.source(), wording_.unknown_key(key.str(), path, list));
    }
    const std::string sub =
        path.empty() ? std::string(key.str()) : path + "." + std::string(key.str());
    if (!field->read(node, sub)) return false;
  }
  return true;
}

TomlReader::Read TomlReader::section(std::vector<Field> known) {
  return [this, known = std::move(known)](const toml::node& n, const std::string& path) {
    const toml::table* t = as_table(n, path);
    return t != nullptr && fields(*t, path, known);
  };
}

TomlReader::Read TomlReader::table(
    std::function<bool(const toml::table&, const std::string&)> body) {
  return [this, body = std::move(body)](const toml::node& n, const std::string& path) {
    const toml::table* t = as_table(n, path);
    return t != nullptr && body(*t, path);
  };
}

TomlReader::Read TomlReader::array_of_tables(
    std::function<bool(const toml::table&, const std::string&, std::size_t)> element) {
  return [this, element = std::move(element)](const toml::node& n, const std::string& path) {
    const toml::array* a = n.as_array();
    if (a == nullptr) return wrong_type(n, path, fmt::format("an array of tables ([[{}]])", path));
    for (std::size_t i = 0; i < a->size(); ++i) {
      const std::string sub = fmt::format("{}[{}]", path, i);
      const toml::table* t = as_table((*a)[i], sub);
      if (t == nullptr || !element(*t, sub, i)) return false;
    }
    return true;
  };
}

TomlReader::Read TomlReader::boolean(bool& out) {
  return [this, &out](const toml::node& n, const std::string& path) {
    const auto* b = n.as_boolean();
    if (b == nullptr) return wrong_type(n, path, wording_.boolean);
    out = b->get();
    return true;
  };
}

TomlReader::Read TomlReader::text(std::string& out, bool non_empty) {
  return [this, &out, non_empty](const toml::node& n, const std::string& path) {
    const auto* s = n.as_string();
    if (s == nullptr) return wrong_type(n, path, "a string");
    if (non_empty && s->get().empty())
      return fail(IoErrc::kInvalidValue, n.source(), fmt::format("{}: must not be empty", path));
    out = s->get();
    return true;
  };
}

namespace {

/// An integer or floating-point node as a double; nullopt for any other type.
std::optional<double> number_of(const toml::node& n) {
  if (const auto* f = n.as_floating_point()) return f->get();
  if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

}  // namespace

TomlReader::Read TomlReader::number(double& out, double scale) {
  return [this, &out, scale](const toml::node& n, const std::string& path) {
    const auto v = number_of(n);
    if (!v) return wrong_type(n, path, "a number");
    if (!std::isfinite(*v))
      return fail(IoErrc::kOutOfRange, n.source(), fmt::format("{}: must be finite", path));
    out = *v * scale;
    return true;
  };
}

TomlReader::Read TomlReader::number(double& out, double lo, double hi, bool lo_open) {
  return [this, &out, lo, hi, lo_open](const toml::node& n, const std::string& path) {
    const auto v = number_of(n);
    if (!v) return wrong_type(n, path, "a number");
    if (!std::isfinite(*v) || *v < lo || *v > hi || (lo_open && *v <= lo))
      return fail(IoErrc::kOutOfRange, n.source(),
                  fmt::format("{}: {} {} {}{}, {}]", path, *v, wording_.out_of_range,
                              lo_open ? "(" : "[", lo, hi));
    out = *v;
    return true;
  };
}

bool TomlReader::integer_value(const toml::node& n, const std::string& path, std::int64_t lo,
                               std::int64_t hi, std::int64_t& out) {
  const auto* i = n.as_integer();
  if (i == nullptr) return wrong_type(n, path, "an integer");
  const std::int64_t v = i->get();
  if (v < lo || v > hi)
    return fail(IoErrc::kOutOfRange, n.source(),
                fmt::format("{}: {} {} [{}, {}]", path, v, wording_.out_of_range, lo, hi));
  out = v;
  return true;
}

bool TomlReader::choice_index(const toml::node& n, const std::string& path,
                              std::span<const std::string_view> names, std::size_t& out) {
  const auto* s = n.as_string();
  if (s == nullptr)
    return wrong_type(n, path,
                      wording_.choice_type_lists_names ? "one of " + quoted_names(names)
                                                       : std::string("a string"));
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == s->get()) {
      out = i;
      return true;
    }
  }
  return fail(IoErrc::kInvalidValue, n.source(),
              fmt::format("{}: \"{}\" is not one of {}", path, s->get(), quoted_names(names)));
}

}  // namespace agw::calib::io
