// CommandFrameCodec: CalCommand/CalResponse by name through protocol::MessageCodec.
#include "gateway/commands/command_frames.hpp"

#include <fmt/format.h>

#include <array>
#include <bit>
#include <cmath>
#include <utility>

#include "gateway/commands/parameters.hpp"

namespace agw::gateway::commands {
namespace {

using protocol::MessageCodec;
using protocol::SignalHandle;

struct NamedValue {
  std::string name;
  std::uint64_t value;
};

std::vector<NamedValue> command_names(bool response) {
  std::vector<NamedValue> v;
  for (unsigned c = 1; c <= 12; ++c)
    v.push_back({std::string(to_string(static_cast<CommandCode>(c))), c});
  if (response) {
    v.push_back({"INVALID_COMMAND", 0});
    v.push_back({"CALIBRATION_PROGRESS", 240});
    v.push_back({"CALIBRATION_RESULT", 241});
  }
  return v;
}

std::vector<NamedValue> result_names() {
  std::vector<NamedValue> v;
  for (unsigned r = 0; r <= static_cast<unsigned>(Result::kNackNoValidPosition); ++r)
    v.push_back({std::string(to_string(static_cast<Result>(r))), r});
  return v;
}

std::vector<NamedValue> cal_state_names() {
  std::vector<NamedValue> v;
  for (unsigned s = 0; s <= 4; ++s)
    v.push_back({std::string(to_string(static_cast<CalState>(s))), s});
  return v;
}

std::vector<NamedValue> security_state_names() {
  std::vector<NamedValue> v;
  for (unsigned s = 0; s <= 3; ++s)
    v.push_back({std::string(to_string(static_cast<security::SecurityState>(s))), s});
  return v;
}

std::vector<NamedValue> parameter_names() {
  std::vector<NamedValue> v = {
      {"CAL_VALID", 0},        {"OFFSET_SIN_MV", 1},    {"OFFSET_COS_MV", 2},
      {"AMPLITUDE_SIN_MV", 3}, {"AMPLITUDE_COS_MV", 4}, {"BETA_DEG", 5},
      {"ZERO_OFFSET_DEG", 6},  {"DIRECTION", 7},        {"MECHANICAL_KIND", 8},
      {"HARMONIC_COUNT", 9},   {"TABLE_COUNT", 10},     {"STORE_GENERATION", 11},
      {"DBC_REVISION", 12}};
  for (unsigned i = 0; i < kHarmonicParameterCount; ++i) {
    v.push_back({fmt::format("HARMONIC_ORDER_{}", i), 32 + i});
    v.push_back({fmt::format("HARMONIC_COS_DEG_{}", i), 48 + i});
    v.push_back({fmt::format("HARMONIC_SIN_DEG_{}", i), 64 + i});
  }
  return v;
}

std::vector<NamedValue> result_index_names() {
  std::vector<NamedValue> v;
  for (unsigned i = 0; i < kResultIndexCount; ++i)
    v.push_back({std::string(to_string(static_cast<ResultIndex>(i))), i});
  v.push_back({"END_OF_RESULTS", static_cast<std::uint64_t>(ResultIndex::kEndOfResults)});
  return v;
}

/// Checks that the value table of `h` gives each name the number this build implements.
void check_values(protocol::SignalBinder& binder, SignalHandle h,
                  const std::vector<NamedValue>& expected) {
  for (const NamedValue& nv : expected) {
    const auto raw = binder.choice(h, nv.name);
    if (raw && *raw != nv.value) {
      const MessageCodec& codec = binder.codec();
      binder.fail(fmt::format("{}.{}: \"{}\" is {} in the DBC, this build implements it as {}",
                              codec.message().name, codec.signal(h).name, nv.name, *raw, nv.value));
    }
  }
}

/// The DBC's multiplexing must select, for every value this build sends, the signal it writes:
/// RejectedCommand under INVALID_COMMAND, ParameterInteger / ParameterValue by the parameter's
/// kind, ResultValue for the figures and ResultCount for END_OF_RESULTS. Empty when it does.
std::string check_branches(const MessageCodec& codec, const CalResponseSignals& out) {
  std::array<std::uint8_t, kCalCommandLength> p{};
  const auto with = [&](std::uint64_t command, SignalHandle sub, std::uint64_t value) {
    p.fill(0);
    (void)codec.encode_raw(out.command, command, p);
    if (sub.valid()) (void)codec.encode_raw(sub, value, p);
  };
  const auto active = [&](SignalHandle h) { return codec.is_active(h, p).value_or(false); };
  const auto name = [&](SignalHandle h) { return codec.signal(h).name; };

  with(static_cast<std::uint64_t>(CommandCode::kInvalidCommand), {}, 0);
  if (!active(out.rejected_command))
    return fmt::format("CalResponse: Command INVALID_COMMAND must select {}",
                       name(out.rejected_command));
  for (unsigned i = 0; i < 256; ++i) {
    const auto index = static_cast<std::uint8_t>(i);
    if (!codec.choice_text(out.parameter_index, index)) continue;  // not a parameter
    with(static_cast<std::uint64_t>(CommandCode::kReadParameter), out.parameter_index, index);
    const bool integer = is_integer_parameter(index);
    const SignalHandle want = integer ? out.parameter_integer : out.parameter_value;
    const SignalHandle other = integer ? out.parameter_value : out.parameter_integer;
    if (!active(want) || active(other))
      return fmt::format("CalResponse: ParameterIndex {} ({}) must select {} (only)", i,
                         *codec.choice_text(out.parameter_index, index), name(want));
  }
  for (unsigned i = 0; i <= kResultIndexCount; ++i) {
    const bool end = i == kResultIndexCount;
    const std::uint64_t index = end ? static_cast<std::uint64_t>(ResultIndex::kEndOfResults) : i;
    with(static_cast<std::uint64_t>(CommandCode::kCalibrationResult), out.result_index, index);
    const SignalHandle want = end ? out.result_count : out.result_value;
    const SignalHandle other = end ? out.result_value : out.result_count;
    if (!active(want) || active(other))
      return fmt::format("CalResponse: ResultIndex {} must select {} (only)", index, name(want));
  }
  return {};
}

const protocol::dbc::Message* find_message(const protocol::dbc::Database& db,
                                           std::string_view name) {
  for (const auto& m : db.messages)
    if (m.name == name) return &m;
  return nullptr;
}

}  // namespace

CalResponseSignals bind_cal_response_signals(protocol::SignalBinder& binder) {
  return {binder.signal("Command"),
          binder.signal("Result"),
          binder.signal("CalState"),
          binder.signal("SecurityState"),
          binder.signal("RejectedCommand"),
          binder.signal("ParameterIndex"),
          binder.signal("ParameterValue"),
          binder.signal("ParameterInteger"),
          binder.signal("Seed"),
          binder.signal("Progress"),
          binder.signal("CollectedRevolutions"),
          binder.signal("CollectedPoints"),
          binder.signal("ResultIndex"),
          binder.signal("ResultValue"),
          binder.signal("ResultCount")};
}

std::expected<CommandFrameCodec, std::string> CommandFrameCodec::create(
    const protocol::dbc::Database& database) {
  const auto* command = find_message(database, "CalCommand");
  const auto* response = find_message(database, "CalResponse");
  if (command == nullptr) return std::unexpected(std::string("DBC has no message CalCommand"));
  if (response == nullptr) return std::unexpected(std::string("DBC has no message CalResponse"));
  const std::string contract = fmt::format("angle_gateway {}", kDbcContractRevision);
  if (database.version != contract) {
    return std::unexpected(
        fmt::format("DBC VERSION is \"{}\"; this build implements the contract "
                    "\"{}\" (dbc/angle_gateway.dbc of its source)",
                    database.version, contract));
  }
  if (command->size != kCalCommandLength || response->size != kCalCommandLength) {
    return std::unexpected(fmt::format("CalCommand and CalResponse must be {} bytes (DBC: {}, {})",
                                       kCalCommandLength, command->size, response->size));
  }
  auto command_codec = MessageCodec::build(*command);
  if (!command_codec)
    return std::unexpected(fmt::format("CalCommand: {}", "codec cannot be built"));
  auto response_codec = MessageCodec::build(*response);
  if (!response_codec)
    return std::unexpected(fmt::format("CalResponse: {}", "codec cannot be built"));

  CommandFrameCodec c(std::move(*command_codec), std::move(*response_codec));
  c.command_id_ = command->id;
  c.command_extended_ = command->extended;
  c.response_id_ = response->id;
  c.response_extended_ = response->extended;

  protocol::SignalBinder in(c.command_codec_);
  c.in_ = {in.signal("Command"),        in.signal("Method"),         in.signal("Revolutions"),
           in.signal("HarmonicOrders"), in.signal("ReferenceAngle"), in.signal("ZeroAngle"),
           in.signal("Direction"),      in.signal("ParameterIndex"), in.signal("Key")};
  check_values(in, c.in_.command, command_names(false));
  check_values(in, c.in_.method,
               {{"ELLIPSE", 0}, {"HARMONIC_CONSTANT_SPEED", 1}, {"MULTIPOINT", 2}});
  check_values(in, c.in_.direction, {{"CCW", 0}, {"CW", 1}});
  check_values(in, c.in_.parameter_index, parameter_names());
  if (!in.error().empty()) return std::unexpected(in.error());

  protocol::SignalBinder out(c.response_codec_);
  c.out_ = bind_cal_response_signals(out);
  check_values(out, c.out_.command, command_names(true));
  check_values(out, c.out_.result, result_names());
  check_values(out, c.out_.cal_state, cal_state_names());
  check_values(out, c.out_.security_state, security_state_names());
  check_values(out, c.out_.parameter_index, parameter_names());
  check_values(out, c.out_.result_index, result_index_names());
  if (!out.error().empty()) return std::unexpected(out.error());
  if (std::string e = check_branches(c.response_codec_, c.out_); !e.empty())
    return std::unexpected(e);
  return c;
}

std::expected<std::uint64_t, Result> CommandFrameCodec::argument(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  const auto raw = command_codec_.decode_raw(handle, payload);
  if (!raw) return std::unexpected(Result::kNackBadArgument);
  const protocol::dbc::Signal& s = command_codec_.signal(handle);
  if (!s.choices.empty() && command_codec_.choice_text(handle, *raw) == nullptr)
    return std::unexpected(Result::kNackBadArgument);
  if (s.minimum != 0.0 || s.maximum != 0.0) {
    // Half a raw step of slack: 359.99 written as 35999 · 0.01 is in range.
    const double slack = std::abs(s.factor) / 2.0;
    const double v = command_codec_.to_physical(handle, *raw);
    if (!(v >= s.minimum - slack && v <= s.maximum + slack))
      return std::unexpected(Result::kNackBadArgument);
  }
  return *raw;
}

std::expected<Command, FrameRejection> CommandFrameCodec::decode(
    const protocol::CanFrame& frame) const noexcept {
  if (frame.error || frame.remote || frame.id != command_id_ || frame.extended != command_extended_)
    return std::unexpected(FrameRejection{false, 0, Result::kAck});
  const std::size_t max_len = frame.fd ? protocol::kFdMaxLen : protocol::kClassicMaxLen;
  const std::size_t len = std::min<std::size_t>(frame.len, max_len);
  const std::uint8_t first = len > 0 ? frame.data[0] : 0;
  if (frame.len != kCalCommandLength)
    return std::unexpected(FrameRejection{true, first, Result::kNackBadLength});
  const std::span<const std::uint8_t> payload(frame.data.data(), kCalCommandLength);

  const auto code = command_codec_.decode_raw(in_.command, payload);
  if (!code || !is_command_code(*code))
    return std::unexpected(FrameRejection{true, first, Result::kNackUnknownCommand});
  const auto bad = [&](Result r) { return std::unexpected(FrameRejection{true, first, r}); };

  switch (static_cast<CommandCode>(*code)) {
    case CommandCode::kStartCalibration: {
      const auto method = argument(in_.method, payload);
      const auto revolutions = argument(in_.revolutions, payload);
      const auto orders = argument(in_.harmonic_orders, payload);
      if (!method) return bad(method.error());
      if (!revolutions) return bad(revolutions.error());
      if (!orders) return bad(orders.error());
      return StartCalibration{static_cast<Method>(*method), static_cast<std::uint8_t>(*revolutions),
                              static_cast<std::uint16_t>(*orders)};
    }
    case CommandCode::kAbort:
      return Abort{};
    case CommandCode::kAddPoint: {
      const auto angle = argument(in_.reference_angle, payload);
      if (!angle) return bad(angle.error());
      return AddPoint{command_codec_.to_physical(in_.reference_angle, *angle)};
    }
    case CommandCode::kFinish:
      return Finish{};
    case CommandCode::kSave:
      return Save{};
    case CommandCode::kLoad:
      return Load{};
    case CommandCode::kResetDefaults:
      return ResetDefaults{};
    case CommandCode::kSetZero: {
      const auto angle = argument(in_.zero_angle, payload);
      if (!angle) return bad(angle.error());
      return SetZero{command_codec_.to_physical(in_.zero_angle, *angle)};
    }
    case CommandCode::kSetDirection: {
      const auto direction = argument(in_.direction, payload);
      if (!direction) return bad(direction.error());
      return SetDirection{static_cast<Direction>(*direction)};
    }
    case CommandCode::kReadParameter: {
      // Any index: the machine refuses an unknown one (NACK_BAD_ARGUMENT) echoing it.
      const auto index = command_codec_.decode_raw(in_.parameter_index, payload);
      if (!index) return bad(Result::kNackBadArgument);
      return ReadParameter{static_cast<std::uint8_t>(*index)};
    }
    case CommandCode::kRequestSeed:
      return RequestSeed{};
    case CommandCode::kSendKey: {
      const auto key = argument(in_.key, payload);
      if (!key) return bad(key.error());
      return SendKey{static_cast<std::uint32_t>(*key)};
    }
    case CommandCode::kInvalidCommand:
    case CommandCode::kCalibrationProgress:
    case CommandCode::kCalibrationResult:
      break;
  }
  return std::unexpected(FrameRejection{true, first, Result::kNackUnknownCommand});
}

protocol::CanFrame CommandFrameCodec::encode(const Response& r) const noexcept {
  protocol::CanFrame frame;
  frame.id = response_id_;
  frame.extended = response_extended_;
  frame.len = kCalCommandLength;
  const std::span<std::uint8_t> payload(frame.data.data(), kCalCommandLength);
  constexpr auto kClamp = protocol::RangePolicy::kClamp;
  const auto& codec = response_codec_;
  // Multiplexor first: the multiplexed signals are written only when it selects them. Results of
  // the integer writes are ignored: every value is in range or clamped by construction.
  (void)codec.encode_raw(out_.command, r.command, payload, kClamp);
  (void)codec.encode_raw(out_.result, static_cast<std::uint64_t>(r.result), payload, kClamp);
  (void)codec.encode_raw(out_.cal_state, static_cast<std::uint64_t>(r.cal_state), payload, kClamp);
  (void)codec.encode_raw(out_.security_state, static_cast<std::uint64_t>(r.security_state), payload,
                         kClamp);
  if (const auto* p = std::get_if<ParameterPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.parameter_index, p->index, payload, kClamp);
    // The DBC selects the signal by the index (checked at start-up); a value of the other kind
    // (an unknown index in a NACK) selects nothing and is not written.
    if (const auto* f = std::get_if<float>(&p->value))
      (void)codec.encode_raw(out_.parameter_value, std::bit_cast<std::uint32_t>(*f), payload);
    else
      (void)codec.encode_raw(out_.parameter_integer, std::get<std::uint32_t>(p->value), payload);
  } else if (const auto* s = std::get_if<SeedPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.seed, s->seed, payload, kClamp);
  } else if (const auto* g = std::get_if<ProgressPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.progress, g->percent, payload, kClamp);
    const double revolutions = std::isfinite(g->revolutions) ? g->revolutions : 0.0;
    (void)codec.encode_physical(out_.collected_revolutions, revolutions, payload, kClamp);
    (void)codec.encode_raw(out_.collected_points, g->points, payload, kClamp);
  } else if (const auto* f = std::get_if<ResultPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.result_index, static_cast<std::uint64_t>(f->index), payload,
                           kClamp);
    (void)codec.encode_raw(out_.result_value, std::bit_cast<std::uint32_t>(f->value), payload);
  } else if (const auto* e = std::get_if<ResultsEndPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.result_index,
                           static_cast<std::uint64_t>(ResultIndex::kEndOfResults), payload, kClamp);
    (void)codec.encode_raw(out_.result_count, e->count, payload, kClamp);
  } else if (const auto* x = std::get_if<RejectedPayload>(&r.payload)) {
    (void)codec.encode_raw(out_.rejected_command, x->command, payload, kClamp);
  }
  return frame;
}

void dispatch_frame(const CommandFrameCodec& codec, CommandStateMachine& machine,
                    const protocol::CanFrame& frame) {
  auto command = codec.decode(frame);
  if (command) {
    machine.handle(*command);
  } else if (command.error().answer) {
    machine.reject(command.error().command, command.error().nack);
  }
}

}  // namespace agw::gateway::commands
