// calib/io/toml_reader.hpp — reading a TOML document (toml++) into C++ values key by key, with
// the first problem kept as an IoError at the offending key's or value's file:line:col. The one
// TOML reader of the tree: the scenario files (scenario_toml.cpp) and the gateway's
// configuration (gateway/app/src/config_toml.cpp) are read with it.
//
// Contract:
//  - fields(table, path, known): every key of the table must be one of `known` (else
//    kUnknownKey, at the key), and each is read by its Read function, which gets the node and
//    its dotted path ("bridge.vcc_v", "motion.segments[0].type"). A key left out keeps the value
//    its target had (the default, or the base scenario's).
//  - The value readers check the TOML type (kWrongType: "PATH: expected X, found Y", at the
//    value) and the range (kOutOfRange: "PATH: V is outside [LO, HI]", at the value); on a
//    failure the target is left as it was.
//  - Only the first failure is kept (error); every Read returns false from then on, so that a
//    reader stops at it.
//  - The two formats word three messages differently (their users and tests know those words),
//    so that difference is a Wording; everything else is shared.
//  - toml++ exceptions are not caught here: parse the text first (toml::parse, caught by the
//    caller, whose syntax error names file:line:col too).
#pragma once

#include <toml++/toml.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "calib/io/error.hpp"

namespace agw::calib::io {

/// What a TOML value is, in words ("an integer"), for "expected X, found Y" messages.
[[nodiscard]] std::string_view toml_type_name(const toml::node& n) noexcept;

/// One name of an enumeration in a file.
template <class E>
struct TomlChoice {
  std::string_view name;
  E value;
};

class TomlReader {
 public:
  /// Reads `node` (at dotted `path`) into its target; false after a failure.
  using Read = std::function<bool(const toml::node& node, const std::string& path)>;
  struct Field {
    std::string_view key;
    Read read;
  };

  struct Wording {
    /// The message for a key not in `known` (the known keys joined by ", ") in the table at
    /// `path` ("" for the document).
    std::string (*unknown_key)(std::string_view key, const std::string& path,
                               std::string_view known);
    /// Between value and range: "PATH: V <out_of_range> [LO, HI]".
    std::string_view out_of_range;
    /// A boolean in "PATH: expected <boolean>, found …".
    std::string_view boolean;
    /// A choice given as another type: true "expected one of \"a\", \"b\"", false "expected a
    /// string".
    bool choice_type_lists_names;
  };

  TomlReader(std::string file, Wording wording)
      : file_(std::move(file)), wording_(std::move(wording)) {}

  /// The first failure, if any.
  std::optional<IoError> error;

  [[nodiscard]] const std::string& file() const noexcept { return file_; }

  /// Keeps the first failure (at `where`; line 0 = the whole file); returns false.
  bool fail(IoErrc code, const toml::source_region& where, std::string message);
  /// kWrongType: "PATH: expected <expected>, found <type of n>".
  bool wrong_type(const toml::node& n, const std::string& path, std::string_view expected);
  /// The table at n, or nullptr after wrong_type(…, "a table").
  const toml::table* as_table(const toml::node& n, const std::string& path);

  // ---- tables
  bool fields(const toml::table& t, const std::string& path, std::span<const Field> known);
  bool fields(const toml::table& t, const std::string& path, std::initializer_list<Field> known) {
    return fields(t, path, std::span<const Field>(known.begin(), known.size()));
  }
  /// A table of the keys `known`.
  Read section(std::vector<Field> known);
  /// A table read by `body`.
  Read table(std::function<bool(const toml::table&, const std::string& path)> body);
  /// An array of tables ([[path]] or an inline array), each read by `element` with its index.
  Read array_of_tables(
      std::function<bool(const toml::table&, const std::string& path, std::size_t)> element);

  // ---- values
  Read boolean(bool& out);
  /// A string; non_empty: "PATH: must not be empty" (kInvalidValue) for "".
  Read text(std::string& out, bool non_empty = false);
  /// An integer or floating-point number, finite ("PATH: must be finite"), times scale.
  Read number(double& out, double scale = 1.0);
  /// A number in [lo, hi] ((lo, hi] when lo_open); NaN and infinities are outside.
  Read number(double& out, double lo, double hi, bool lo_open = false);
  /// An integer in [lo, hi].
  template <class T>
  Read integer(T& out, std::int64_t lo, std::int64_t hi) {
    return [this, &out, lo, hi](const toml::node& n, const std::string& path) {
      std::int64_t v = 0;
      if (!integer_value(n, path, lo, hi, v)) return false;
      out = static_cast<T>(v);
      return true;
    };
  }
  /// One of the names of `choices` ("PATH: \"x\" is not one of \"a\", \"b\"", kInvalidValue).
  template <class E, std::size_t N>
  Read choice(E& out, const TomlChoice<E> (&choices)[N]) {
    std::vector<std::string_view> names;
    std::vector<E> values;
    for (const auto& c : choices) {
      names.push_back(c.name);
      values.push_back(c.value);
    }
    return [this, &out, names, values](const toml::node& n, const std::string& path) {
      std::size_t i = 0;
      if (!choice_index(n, path, names, i)) return false;
      out = values[i];
      return true;
    };
  }
  /// Accepts anything (a key read elsewhere, e.g. a segment's `type`).
  static Read ignore() {
    return [](const toml::node&, const std::string&) { return true; };
  }

 private:
  bool integer_value(const toml::node& n, const std::string& path, std::int64_t lo, std::int64_t hi,
                     std::int64_t& out);
  bool choice_index(const toml::node& n, const std::string& path,
                    std::span<const std::string_view> names, std::size_t& out);

  std::string file_;
  Wording wording_;
};

/// `"a", "b", "c"`: the names of an enumeration in messages.
[[nodiscard]] std::string quoted_names(std::span<const std::string_view> names);

}  // namespace agw::calib::io
