// CalProtocol: CalCommand encode / CalResponse decode by DBC names (protocol::MessageCodec).
#include "gateway/ctl/cal_protocol.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>

#include "protocol/signal_binder.hpp"

namespace agw::gateway::ctl {
namespace {

using protocol::MessageCodec;
using protocol::SignalHandle;

std::string_view name_or_empty(const MessageCodec& codec, SignalHandle h, std::uint64_t raw) {
  const std::string* text = codec.choice_text(h, raw);
  return text == nullptr ? std::string_view{} : std::string_view(*text);
}

std::vector<NamedCode> table(const MessageCodec& codec, SignalHandle h) {
  std::vector<NamedCode> out;
  if (!h.valid()) return out;
  for (const auto& c : codec.signal(h).choices)
    out.push_back({static_cast<std::uint64_t>(c.value), c.text});
  return out;
}

}  // namespace

std::expected<CalProtocol, std::string> CalProtocol::create(
    const protocol::dbc::Database& database) {
  const auto* command = database.find_message("CalCommand");
  const auto* response = database.find_message("CalResponse");
  if (command == nullptr) return std::unexpected(std::string("the DBC has no message CalCommand"));
  if (response == nullptr)
    return std::unexpected(std::string("the DBC has no message CalResponse"));
  auto command_codec = MessageCodec::build(*command);
  if (!command_codec)
    return std::unexpected(fmt::format("CalCommand: {}", to_string(command_codec.error().code)));
  auto response_codec = MessageCodec::build(*response);
  if (!response_codec)
    return std::unexpected(fmt::format("CalResponse: {}", to_string(response_codec.error().code)));

  CalProtocol p(std::move(*command_codec), std::move(*response_codec));
  p.command_msg_ = {command->id, command->extended};
  p.response_msg_ = {response->id, response->extended};

  protocol::SignalBinder in(p.command_codec_);
  p.in_ = {in.signal("Command"), in.signal("ParameterIndex")};
  p.codes_.read_parameter = in.choice(p.in_.command, "READ_PARAMETER").value_or(0);
  if (!in.error().empty()) return std::unexpected(in.error());

  protocol::SignalBinder out(p.response_codec_);
  p.out_ = commands::bind_cal_response_signals(out);
  p.codes_.invalid_command = out.choice(p.out_.command, "INVALID_COMMAND").value_or(0);
  p.codes_.progress = out.choice(p.out_.command, "CALIBRATION_PROGRESS").value_or(0);
  p.codes_.result = out.choice(p.out_.command, "CALIBRATION_RESULT").value_or(0);
  p.codes_.end_of_results = out.choice(p.out_.result_index, "END_OF_RESULTS").value_or(0);
  p.codes_.ack = out.choice(p.out_.result, "ACK").value_or(0);
  if (!out.error().empty()) return std::unexpected(out.error());
  return p;
}

std::expected<std::uint8_t, std::string> CalProtocol::code_of(std::string_view command) const {
  const auto raw = command_codec_.find_choice(in_.command, command);
  if (!raw)
    return std::unexpected(
        fmt::format("the DBC's CalCommand.Command has no value \"{}\"", command));
  return static_cast<std::uint8_t>(*raw);
}

std::expected<protocol::CanFrame, std::string> CalProtocol::encode(const Request& r) const {
  const auto code = code_of(r.command);
  if (!code) return std::unexpected(code.error());
  std::vector<protocol::SignalValue> values;
  values.push_back({in_.command, static_cast<double>(*code)});
  for (const Argument& a : r.arguments) {
    const auto h = command_codec_.find_signal(a.signal);
    if (!h) return std::unexpected(fmt::format("CalCommand has no signal {}", a.signal));
    double v = 0.0;
    if (const auto* name = std::get_if<std::string>(&a.value)) {
      const auto raw = command_codec_.find_choice(*h, *name);
      if (!raw)
        return std::unexpected(fmt::format("CalCommand.{} has no value \"{}\"", a.signal, *name));
      v = command_codec_.to_physical(*h, *raw);
    } else {
      v = std::get<double>(a.value);
    }
    values.push_back({*h, v});
  }
  protocol::CanFrame frame;
  frame.id = command_msg_.id;
  frame.extended = command_msg_.extended;
  frame.len = static_cast<std::uint8_t>(command_codec_.message().size);
  const auto report = command_codec_.encode(values, std::span(frame.data.data(), frame.len));
  if (!report) {
    const auto& e = report.error();
    if (e.code == protocol::CodecErrc::kOutOfRange && e.signal != protocol::kNoSignal) {
      const auto& s = command_codec_.message().signals[e.signal];
      double given = 0.0;
      for (const auto& v : values)
        if (v.handle.index() == e.signal) given = v.physical;
      return std::unexpected(fmt::format("{} {:g} is outside {:g}..{:g}{}{}", s.name, given,
                                         s.minimum, s.maximum, s.unit.empty() ? "" : " ", s.unit));
    }
    return std::unexpected(
        fmt::format("{} {}: {}", r.command, "cannot be encoded", command_codec_.describe(e)));
  }
  return frame;
}

bool CalProtocol::is_response(const protocol::CanFrame& frame) const noexcept {
  return !frame.error && !frame.remote && frame.id == response_msg_.id &&
         frame.extended == response_msg_.extended;
}

std::expected<Answer, std::string> CalProtocol::decode(const protocol::CanFrame& frame) const {
  if (!is_response(frame)) return std::unexpected(std::string("not a CalResponse data frame"));
  const auto payload = frame.payload();
  if (payload.size() != response_codec_.message().size)
    return std::unexpected(fmt::format("CalResponse of {} bytes (the DBC says {})", payload.size(),
                                       response_codec_.message().size));
  const MessageCodec& c = response_codec_;
  const auto raw = [&](SignalHandle h) -> std::optional<std::uint64_t> {
    if (!h.valid()) return std::nullopt;
    const auto active = c.is_active(h, payload);
    if (!active || !*active) return std::nullopt;
    const auto v = c.decode_raw(h, payload);
    return v ? std::optional(*v) : std::nullopt;
  };
  const auto physical = [&](SignalHandle h) -> std::optional<double> {
    const auto r = raw(h);
    return r ? std::optional(c.to_physical(h, *r)) : std::nullopt;
  };

  Answer a;
  const auto command = raw(out_.command);
  const auto result = raw(out_.result);
  const auto cal_state = raw(out_.cal_state);
  const auto security_state = raw(out_.security_state);
  if (!command || !result || !cal_state || !security_state)
    return std::unexpected(
        std::string("CalResponse without Command/Result/CalState/SecurityState"));
  a.command = static_cast<std::uint8_t>(*command);
  a.command_name = name_or_empty(c, out_.command, *command);
  a.result = static_cast<std::uint8_t>(*result);
  a.result_name = name_or_empty(c, out_.result, *result);
  a.ack = *result == codes_.ack;
  a.cal_state = static_cast<std::uint8_t>(*cal_state);
  a.cal_state_name = name_or_empty(c, out_.cal_state, *cal_state);
  a.security_state = static_cast<std::uint8_t>(*security_state);
  a.security_state_name = name_or_empty(c, out_.security_state, *security_state);

  if (const auto v = raw(out_.rejected_command)) a.rejected_command = static_cast<std::uint8_t>(*v);
  if (const auto v = raw(out_.parameter_index)) {
    a.parameter_index = static_cast<std::uint8_t>(*v);
    ParameterReading reading{static_cast<std::uint8_t>(*v),
                             name_or_empty(c, out_.parameter_index, *v), std::uint32_t{0}};
    if (const auto i = raw(out_.parameter_integer)) {
      reading.value = static_cast<std::uint32_t>(*i);
      a.parameter = reading;
    } else if (const auto f = physical(out_.parameter_value)) {
      reading.value = static_cast<float>(*f);
      a.parameter = reading;
    }
  }
  if (const auto v = raw(out_.seed)) a.seed = static_cast<std::uint32_t>(*v);
  if (const auto v = physical(out_.progress)) {
    a.progress = Progress{*v, physical(out_.collected_revolutions).value_or(0.0),
                          static_cast<std::uint32_t>(raw(out_.collected_points).value_or(0))};
  }
  if (const auto index = raw(out_.result_index)) {
    if (const auto v = physical(out_.result_value))
      a.figure = Figure{static_cast<std::uint8_t>(*index),
                        name_or_empty(c, out_.result_index, *index), static_cast<float>(*v)};
    if (const auto n = raw(out_.result_count)) a.result_count = static_cast<std::uint32_t>(*n);
  }

  if (*command == codes_.progress) {
    a.kind = Answer::Kind::kProgress;
  } else if (*command == codes_.result) {
    a.kind = a.result_count && raw(out_.result_index) == codes_.end_of_results
                 ? Answer::Kind::kEndOfResults
                 : Answer::Kind::kResult;
  } else if (*command == codes_.invalid_command) {
    a.kind = Answer::Kind::kInvalidCommand;
  } else if (command_codec_.choice_text(in_.command, *command) != nullptr) {
    a.kind = Answer::Kind::kAnswer;
  } else {
    a.kind = Answer::Kind::kOther;
  }
  return a;
}

bool CalProtocol::matches(const Answer& answer, std::uint8_t code,
                          std::optional<std::uint8_t> parameter_index) const noexcept {
  if (answer.kind == Answer::Kind::kInvalidCommand) return answer.rejected_command == code;
  if (answer.kind != Answer::Kind::kAnswer || answer.command != code) return false;
  // READ_PARAMETER echoes the index, also when it refuses it (NACK_BAD_ARGUMENT): an answer to
  // another tester's READ_PARAMETER of another index is not ours.
  if (code == codes_.read_parameter && parameter_index)
    return answer.parameter_index == parameter_index;
  return true;
}

std::vector<NamedCode> CalProtocol::parameters() const {
  return table(command_codec_, in_.parameter_index);
}

std::vector<NamedCode> CalProtocol::methods() const {
  const auto h = command_codec_.find_signal("Method");
  return h ? table(command_codec_, *h) : std::vector<NamedCode>{};
}

std::string_view CalProtocol::command_value_name(std::string_view signal, std::uint64_t raw) const {
  const auto h = command_codec_.find_signal(signal);
  if (!h) return {};
  return name_or_empty(command_codec_, *h, raw);
}

std::optional<CalProtocol::Range> CalProtocol::argument_range(std::string_view signal) const {
  const auto h = command_codec_.find_signal(signal);
  if (!h) return std::nullopt;
  const auto& s = command_codec_.signal(*h);
  return Range{s.minimum, s.maximum, s.unit};
}

}  // namespace agw::gateway::ctl
