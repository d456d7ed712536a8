// The refusals of gateway/commands/DESIGN.md ("The command table", "Command × state") in words.
#include "gateway/ctl/explain.hpp"

#include <fmt/format.h>

#include "gateway/security/security_session.hpp"

namespace agw::gateway::ctl {
namespace {

std::string words(std::string_view command, std::string_view result, std::string_view cal_state,
                  std::string_view security_state, const LockoutKnowledge& lockout) {
  const long lockout_s = security::kLockoutDuration.count();
  if (result == "NACK_UNKNOWN_COMMAND")
    return fmt::format(
        "the gateway does not implement {} (an older gateway, or a DBC of another "
        "contract revision: compare `angle-gateway-ctl params` DBC_REVISION)",
        command);
  if (result == "NACK_BAD_LENGTH") return "the gateway received a frame that is not 8 bytes";
  if (result == "NACK_BAD_ARGUMENT") {
    if (command == "READ_PARAMETER") return "the gateway has no parameter of that index";
    if (command == "START_CALIBRATION")
      return "method, revolutions (1..100) or harmonic orders refused";
    return "an argument is outside its range in the gateway's DBC";
  }
  if (result == "NACK_WRONG_STATE") {
    if (command == "SEND_KEY")
      return "no seed outstanding (each key uses its seed up: request a new one)";
    if (cal_state == "COLLECTING") {
      if (command == "ADD_POINT") return "the running calibration is not MULTIPOINT";
      return "a calibration is running (abort it first: angle-gateway-ctl abort)";
    }
    if (command == "ADD_POINT" || command == "FINISH")
      return fmt::format(
          "no calibration is collecting (CalState {}; start one with "
          "angle-gateway-ctl calibrate)",
          cal_state);
    return fmt::format("not possible in CalState {}", cal_state);
  }
  if (result == "NACK_LOCKED")
    return "the gateway is locked: unlock it with --key-file FILE (the gateway's secret)";
  if (result == "NACK_WRONG_KEY") {
    if (security_state == "LOCKED_OUT")
      return fmt::format(
          "the key does not fit the seed (wrong key file?); that was the {}rd "
          "wrong key in a row: LOCKED_OUT, seeds and keys are refused for {} s",
          security::kMaxFailedKeys, lockout_s);
    return fmt::format(
        "the key does not fit the seed (wrong key file?); the {}rd wrong key in a "
        "row locks the gateway out for {} s",
        security::kMaxFailedKeys, lockout_s);
  }
  if (result == "NACK_LOCKED_OUT") {
    if (lockout.left)
      return fmt::format("LOCKED_OUT after {} wrong keys in a row: {} s left",
                         security::kMaxFailedKeys, lockout.left->count());
    return fmt::format(
        "LOCKED_OUT after {} wrong keys in a row: at most {} s left (the gateway "
        "does not say how long; `unlock --wait` waits it out)",
        security::kMaxFailedKeys, lockout_s);
  }
  if (result == "NACK_STORAGE_ERROR") {
    if (command == "LOAD")
      return "the stored calibration file cannot be read or is corrupt (the gateway's log says "
             "why); nothing changed";
    return "the gateway could not write its calibration file (the gateway's log says why); the "
           "stored calibration is unchanged";
  }
  if (result == "NACK_BUSY")
    return "the gateway is busy (a fit or a save is running, or its sensor has not delivered a "
           "sample since the last change); try again";
  if (result == "NACK_FIT_INSUFFICIENT_DATA")
    return "too little data for the fit (too small an arc, too few samples or revolutions, or "
           "too few points)";
  if (result == "NACK_FIT_FAILED")
    return "the fit failed (the data does not fit the model: motion not as the method needs, "
           "or a fault during the collection)";
  if (result == "NACK_POINT_SPACING") {
    if (command == "ADD_POINT")
      return "a point closer than 0.5 deg to an earlier one, or 255 points already";
    return "reference points more than 30 deg apart";
  }
  if (result == "NACK_NO_STORED_CALIBRATION") return "the gateway has no stored calibration";
  if (result == "NACK_NO_VALID_POSITION")
    return "the sensor has no valid, recent position (a fault, or no samples)";
  return {};
}

std::string joined(std::string_view name, std::uint8_t raw, const std::string& text) {
  const std::string n = name.empty() ? fmt::format("Result {}", raw) : std::string(name);
  return text.empty() ? n : fmt::format("{}: {}", n, text);
}

}  // namespace

std::string explain_refusal(std::string_view command, const Answer& answer,
                            const LockoutKnowledge& lockout) {
  if (answer.kind == Answer::Kind::kInvalidCommand)
    return joined(answer.result_name, answer.result,
                  fmt::format("the gateway does not know command {} (an older gateway, or a DBC "
                              "of another contract revision)",
                              answer.rejected_command.value_or(0)));
  return joined(answer.result_name, answer.result,
                words(command, answer.result_name, answer.cal_state_name,
                      answer.security_state_name, lockout));
}

std::string explain_result(std::string_view result_name) {
  return joined(result_name, 0, words("", result_name, "", "", {}));
}

}  // namespace agw::gateway::ctl
