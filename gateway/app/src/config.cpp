// load_config, apply_source_spec, validate: see config.hpp. Reading the TOML text into a
// GatewayConfig (parse_config) is config_toml.cpp.
#include "gateway/app/config.hpp"

#include <fmt/format.h>

#include "common/text_file.hpp"

namespace agw::gateway::app {

std::string_view to_string(SourceKind kind) noexcept {
  switch (kind) {
    case SourceKind::kSim:
      return "sim";
    case SourceKind::kReplay:
      return "replay";
    case SourceKind::kHw:
      return "hw";
  }
  return "?";
}

std::expected<GatewayConfig, std::string> load_config(const std::string& path) {
  auto text = common::read_text_file(path);
  if (!text) {
    const common::FileError& e = text.error();
    return std::unexpected(fmt::format("{}: cannot {} the configuration file: {}", path,
                                       e.message.starts_with("cannot open") ? "open" : "read",
                                       e.code.message()));
  }
  return parse_config(*text, path);
}

std::expected<void, std::string> apply_source_spec(GatewayConfig& c, std::string_view spec) {
  const auto colon = spec.find(':');
  const std::string_view kind = spec.substr(0, colon);
  const std::string_view arg = colon == std::string_view::npos ? "" : spec.substr(colon + 1);
  if (kind == "sim") {
    c.source = SourceKind::kSim;
    if (!arg.empty()) c.sim_scenario = std::string(arg);
    return {};
  }
  if (kind == "replay") {
    if (arg.empty()) return std::unexpected("--source replay:PATH needs a path");
    c.source = SourceKind::kReplay;
    c.replay.path = std::string(arg);
    return {};
  }
  if (kind == "hw" && arg.empty()) {
    c.source = SourceKind::kHw;
    return {};
  }
  return std::unexpected(
      fmt::format("--source '{}': expected sim, sim:SCENARIO, replay:PATH or hw", spec));
}

std::string validate(const GatewayConfig& c) {
  if (c.source == SourceKind::kReplay && c.replay.path.empty())
    return "source.kind = \"replay\" needs replay.path (or --source replay:PATH)";
  if (c.source == SourceKind::kHw) {
    std::string why = source::hw::validate_config(c.hw);
    if (!why.empty()) return "[hw] " + why;
  }
  if (c.security_enabled && c.key_file.empty())
    return "security.enabled needs security.key_file (or --insecure for bench use)";
  if (c.can_fd_brs && !c.can_fd) return "can.fd_brs needs can.fd = true";
  if (c.tick_period > c.stale_timeout)
    return "source.stale_timeout_ms must be at least one tick (source.tick_us)";
  return {};
}

}  // namespace agw::gateway::app
