// angle-gateway-ctl against a scripted gateway (black box: command line in, frames, output and
// exit status out). Request frames are compared byte for byte with the DBC's layout.
#include "gateway/ctl/commands.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <nlohmann/json.hpp>

#include "gateway/app/config.hpp"
#include "gateway/ctl/options.hpp"
#include "gateway/ctl/session.hpp"
#include "gateway/ctl/tests/fake_gateway.hpp"
#include "gateway/security/secret.hpp"
#include "protocol/e2e.hpp"
#include "protocol/e2e_dbc.hpp"

namespace agw::gateway::ctl {
namespace {

using namespace std::chrono_literals;
using testing::Captured;
using testing::FakeGateway;
using testing::response;
using Bytes = std::array<std::uint8_t, 8>;

constexpr std::uint32_t kCalCommandId = 0x6F0;  // BO_ 1776 CalCommand

struct Outcome {
  int status = -1;
  std::string out, err;
};

/// Parses `args` as the command line and runs it on `gw`.
Outcome run_ctl(FakeGateway& gw, std::vector<std::string> args, bool tty = false) {
  args.insert(args.begin(), "angle-gateway-ctl");
  std::vector<const char*> argv;
  for (const auto& a : args)
    argv.push_back(a.c_str());
  const ParseOutcome parsed = parse_command_line(static_cast<int>(argv.size()), argv.data());
  Outcome o;
  if (!parsed.options) {
    o.status = parsed.exit_status;
    o.out = parsed.output;
    o.err = parsed.error;
    return o;
  }
  Captured out, err;
  Console console{out.file(), err.file(), tty, tty, gw.now()};
  o.status = run_on(*parsed.options, console, testing::gateway_dbc(), gw);
  o.out = out.text();
  o.err = err.text();
  return o;
}

Bytes bytes_of(const protocol::CanFrame& f) {
  Bytes b{};
  std::memcpy(b.data(), f.data.data(), 8);
  return b;
}

/// A gateway that ACKs every command (IDLE, UNLOCKED).
std::vector<protocol::CanFrame> ack_all(const protocol::CanFrame& f) {
  return {response(testing::command_name(f), "ACK")};
}

struct SimpleCase {
  std::vector<std::string> args;
  Bytes frame;
};

class SimpleCommand : public ::testing::TestWithParam<SimpleCase> {};

TEST_P(SimpleCommand, SendsTheDbcFrameAndExitsZeroOnAck) {
  FakeGateway gw;
  gw.on_command = ack_all;
  const Outcome o = run_ctl(gw, GetParam().args);
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_EQ(gw.sent.size(), 1u);
  EXPECT_EQ(gw.sent[0].id, kCalCommandId);
  EXPECT_FALSE(gw.sent[0].extended);
  EXPECT_EQ(gw.sent[0].len, 8);
  EXPECT_EQ(bytes_of(gw.sent[0]), GetParam().frame);
  EXPECT_NE(o.out.find("ACK"), std::string::npos) << o.out;
}

INSTANTIATE_TEST_SUITE_P(
    EveryArgumentLayout, SimpleCommand,
    ::testing::Values(SimpleCase{{"save"}, {0x05, 0, 0, 0, 0, 0, 0, 0}},
                      SimpleCase{{"load"}, {0x06, 0, 0, 0, 0, 0, 0, 0}},
                      SimpleCase{{"reset-defaults"}, {0x07, 0, 0, 0, 0, 0, 0, 0}},
                      SimpleCase{{"abort"}, {0x02, 0, 0, 0, 0, 0, 0, 0}},
                      // ZeroAngle 8|16@1+ (0.01): 90.00 deg → 9000 = 0x2328, little-endian.
                      SimpleCase{{"set-zero", "90"}, {0x08, 0x28, 0x23, 0, 0, 0, 0, 0}},
                      SimpleCase{{"set-zero"}, {0x08, 0, 0, 0, 0, 0, 0, 0}},
                      // -90 deg is 270.00 deg: 27000 = 0x6978.
                      SimpleCase{{"set-zero", "--", "-90"}, {0x08, 0x78, 0x69, 0, 0, 0, 0, 0}},
                      SimpleCase{{"set-direction", "cw"}, {0x09, 0x01, 0, 0, 0, 0, 0, 0}},
                      SimpleCase{{"set-direction", "CCW"}, {0x09, 0x00, 0, 0, 0, 0, 0, 0}},
                      // ReferenceAngle 8|16@1+ (0.01): 12.5 deg → 1250 = 0x04E2.
                      SimpleCase{{"add-point", "12.5"}, {0x03, 0xE2, 0x04, 0, 0, 0, 0, 0}}));

TEST(Unlock, SendsRequestSeedThenTheHmacKeyBigEndian) {
  const std::string key_file = testing::write_key_file();
  const auto secret = security::load_secret_file(key_file);
  ASSERT_TRUE(secret) << secret.error();
  constexpr std::uint32_t kSeed = 0xDEADBEEF;
  const std::uint32_t key = security::compute_key(*secret, kSeed);
  FakeGateway gw;
  gw.on_command = [&](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    if (f.data[0] == 11)
      return {response("REQUEST_SEED", "ACK", "IDLE", "LOCKED", {{"Seed", kSeed}})};
    return {response("SEND_KEY", "ACK", "IDLE", "UNLOCKED")};
  };
  const Outcome o = run_ctl(gw, {"-k", key_file, "unlock"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_EQ(gw.sent.size(), 2u);
  EXPECT_EQ(bytes_of(gw.sent[0]), (Bytes{0x0B, 0, 0, 0, 0, 0, 0, 0}));
  // Key 15|32@0+: big-endian from byte 1.
  EXPECT_EQ(bytes_of(gw.sent[1]),
            (Bytes{0x0C, static_cast<std::uint8_t>(key >> 24), static_cast<std::uint8_t>(key >> 16),
                   static_cast<std::uint8_t>(key >> 8), static_cast<std::uint8_t>(key), 0, 0, 0}));
  EXPECT_NE(o.out.find("unlocked"), std::string::npos) << o.out;
  // The key never appears in the output.
  const std::string key_hex = fmt::format("{:08x}", key);
  const std::string key_dec = std::to_string(key);
  for (const std::string& text : {o.out, o.err}) {
    EXPECT_EQ(text.find(key_hex), std::string::npos);
    EXPECT_EQ(text.find(key_dec), std::string::npos);
  }
}

TEST(Unlock, SeedZeroMeansAlreadyUnlockedAndSendsNoKey) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("REQUEST_SEED", "ACK", "IDLE", "UNLOCKED", {{"Seed", 0}})};
  };
  const Outcome o = run_ctl(gw, {"-k", testing::write_key_file(), "unlock"});
  EXPECT_EQ(o.status, kExitOk);
  EXPECT_EQ(gw.sent_commands(), (std::vector<std::string>{"REQUEST_SEED"}));
  EXPECT_NE(o.out.find("already unlocked"), std::string::npos) << o.out;
}

TEST(Unlock, WrongKeyThatLocksOutSaysLockedOut) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    if (f.data[0] == 11)
      return {response("REQUEST_SEED", "ACK", "IDLE", "LOCKED", {{"Seed", 1234}})};
    return {response("SEND_KEY", "NACK_WRONG_KEY", "IDLE", "LOCKED_OUT")};
  };
  const Outcome o = run_ctl(gw, {"-k", testing::write_key_file(), "unlock"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_NE(o.err.find("NACK_WRONG_KEY"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("LOCKED_OUT"), std::string::npos) << o.err;
}

TEST(Unlock, LockedOutSaysTheSecondsLeft) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("REQUEST_SEED", "NACK_LOCKED_OUT", "IDLE", "LOCKED_OUT")};
  };
  const Outcome o = run_ctl(gw, {"-k", testing::write_key_file(), "unlock"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_NE(
      o.err.find("NACK_LOCKED_OUT: LOCKED_OUT after 3 wrong keys in a row: at most 10 s left"),
      std::string::npos)
      << o.err;
}

TEST(Unlock, NeedsAKeyFile) {
  FakeGateway gw;
  const Outcome o = run_ctl(gw, {"unlock"});
  EXPECT_EQ(o.status, kExitUsage);
  EXPECT_TRUE(gw.sent.empty());
}

// Every refusal the DBC names: in words on stderr, exit status 1, nothing else sent.
class Refusal : public ::testing::TestWithParam<std::string> {};

TEST_P(Refusal, IsExplainedAndExitsOne) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("SAVE", GetParam(), "COLLECTING")};
  };
  const Outcome o = run_ctl(gw, {"save"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_EQ(gw.sent.size(), 1u);
  EXPECT_NE(o.err.find("SAVE: " + GetParam() + ": "), std::string::npos) << o.err;
  EXPECT_EQ(o.out, "");
}

INSTANTIATE_TEST_SUITE_P(EveryNack, Refusal,
                         ::testing::Values("NACK_UNKNOWN_COMMAND", "NACK_BAD_LENGTH",
                                           "NACK_BAD_ARGUMENT", "NACK_WRONG_STATE", "NACK_LOCKED",
                                           "NACK_WRONG_KEY", "NACK_LOCKED_OUT",
                                           "NACK_STORAGE_ERROR", "NACK_BUSY",
                                           "NACK_FIT_INSUFFICIENT_DATA", "NACK_FIT_FAILED",
                                           "NACK_POINT_SPACING", "NACK_NO_STORED_CALIBRATION",
                                           "NACK_NO_VALID_POSITION"));

TEST(Refusal, WrongStateDuringACalibrationSaysSo) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("LOAD", "NACK_WRONG_STATE", "COLLECTING")};
  };
  const Outcome o = run_ctl(gw, {"load"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_NE(o.err.find("NACK_WRONG_STATE: a calibration is running"), std::string::npos) << o.err;
}

TEST(Refusal, InvalidCommandNamingOurCodeIsTheAnswer) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("INVALID_COMMAND", "NACK_UNKNOWN_COMMAND", "IDLE", "UNLOCKED",
                     {{"RejectedCommand", 5}})};
  };
  const Outcome o = run_ctl(gw, {"save"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_NE(o.err.find("does not know command 5"), std::string::npos) << o.err;
}

TEST(Refusal, InvalidCommandNamingAnotherCodeIsNotOurs) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("INVALID_COMMAND", "NACK_UNKNOWN_COMMAND", "IDLE", "UNLOCKED",
                     {{"RejectedCommand", 6}})};
  };
  const Outcome o = run_ctl(gw, {"--timeout", "0.5", "save"});
  EXPECT_EQ(o.status, kExitNoAnswer);
}

TEST(NoAnswer, TimesOutWithExitThreeAndSaysWhy) {
  FakeGateway gw;  // answers nothing
  const auto before = gw.now();
  const Outcome o = run_ctl(gw, {"--timeout", "0.5", "save"});
  EXPECT_EQ(o.status, kExitNoAnswer);
  EXPECT_NE(o.err.find("no answer to SAVE within 500 ms"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("is angle-gateway running there?"), std::string::npos) << o.err;
  EXPECT_LE(gw.now() - before, 600ms);  // the ctl's own time-out, on the fake's clock
}

TEST(NoAnswer, AnotherCommandsAnswerDoesNotCount) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("LOAD", "ACK")};
  };
  const Outcome o = run_ctl(gw, {"--timeout", "0.2", "save"});
  EXPECT_EQ(o.status, kExitNoAnswer);
}

TEST(Interface, DownIsExitFour) {
  FakeGateway gw;
  gw.send_failure = LinkFailure{LinkFailure::Kind::kDown, "CAN interface vcan0 is down"};
  const Outcome o = run_ctl(gw, {"save"});
  EXPECT_EQ(o.status, kExitInterface);
  EXPECT_NE(o.err.find("is down"), std::string::npos);
}

TEST(Params, ReadsEveryParameterByItsDbcName) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    const double index = f.data[1];
    // Integer parameters (the DBC multiplexes ParameterInteger on them), floats otherwise.
    const bool integer = index == 0 || (index >= 7 && index <= 12) || (index >= 32 && index <= 47);
    if (integer)
      return {response("READ_PARAMETER", "ACK", "SAVED", "LOCKED",
                       {{"ParameterIndex", index}, {"ParameterInteger", index == 12 ? 2 : 7}})};
    return {response("READ_PARAMETER", "ACK", "SAVED", "LOCKED",
                     {{"ParameterIndex", index}, {"ParameterValue", 30.1}})};
  };
  const Outcome o = run_ctl(gw, {"params", "--json"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_GE(gw.sent.size(), 13u);
  EXPECT_EQ(bytes_of(gw.sent[0]), (Bytes{0x0A, 0x00, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(bytes_of(gw.sent[12]), (Bytes{0x0A, 0x0C, 0, 0, 0, 0, 0, 0}));
  EXPECT_NE(o.out.find(R"("OFFSET_SIN_MV":30.1)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(R"("CAL_VALID":7)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(R"("DBC_REVISION":2)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(R"("CalState":"SAVED")"), std::string::npos) << o.out;
}

// ---- calibrate ------------------------------------------------------------------------------

/// A gateway that runs a calibration: START → ACK, progress, the figures, END_OF_RESULTS.
struct CalibratingGateway {
  FakeGateway gw;
  bool fit_ok = true;
  bool interrupt_after_progress = false;
  bool silent_after_start = false;
  CalibratingGateway() {
    gw.on_command = [this](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
      const std::string c = testing::command_name(f);
      if (c != "START_CALIBRATION") return {response(c, "ACK", c == "SAVE" ? "SAVED" : "IDLE")};
      std::vector<protocol::CanFrame> out{response(c, "ACK", "COLLECTING")};
      if (silent_after_start) return out;
      for (double p : {0.0, 50.0, 100.0})
        out.push_back(response("CALIBRATION_PROGRESS", "ACK", p < 100 ? "COLLECTING" : "FITTING",
                               "UNLOCKED",
                               {{"Progress", p}, {"CollectedRevolutions", p / 100.0 * 3}}));
      if (interrupt_after_progress) return out;
      if (fit_ok) {
        out.push_back(response("CALIBRATION_RESULT", "ACK", "FITTED", "UNLOCKED",
                               {{"ResultIndex", 0}, {"ResultValue", 1}}));
        out.push_back(response("CALIBRATION_RESULT", "ACK", "FITTED", "UNLOCKED",
                               {{"ResultIndex", 4}, {"ResultValue", 12.25}}));
        out.push_back(response("CALIBRATION_RESULT", "ACK", "FITTED", "UNLOCKED",
                               {{"ResultIndex", 255}, {"ResultCount", 2}}));
      } else {
        out.push_back(response("CALIBRATION_RESULT", "NACK_FIT_FAILED", "IDLE", "UNLOCKED",
                               {{"ResultIndex", 0}, {"ResultValue", 1}}));
        out.push_back(response("CALIBRATION_RESULT", "NACK_FIT_FAILED", "IDLE", "UNLOCKED",
                               {{"ResultIndex", 255}, {"ResultCount", 1}}));
      }
      return out;
    };
  }
};

TEST(Calibrate, HarmonicStartFrameCarriesMethodRevolutionsAndOrders) {
  CalibratingGateway g;
  const Outcome o = run_ctl(g.gw, {"calibrate", "--method", "harmonic", "--orders", "1-3,8",
                                   "--revolutions", "5", "--no-save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_EQ(g.gw.sent.size(), 1u);
  // Method 8|8, Revolutions 16|8, HarmonicOrders 24|16 (bits 0,1,2,7 = 0x0087).
  EXPECT_EQ(bytes_of(g.gw.sent[0]), (Bytes{0x01, 0x01, 0x05, 0x87, 0x00, 0, 0, 0}));
}

TEST(Calibrate, EllipseDefaultsToOneRevolution) {
  CalibratingGateway g;
  const Outcome o = run_ctl(g.gw, {"calibrate", "-m", "ellipse", "--no-save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_FALSE(g.gw.sent.empty());
  EXPECT_EQ(bytes_of(g.gw.sent[0]), (Bytes{0x01, 0x00, 0x01, 0, 0, 0, 0, 0}));
}

TEST(Calibrate, ShowsProgressAndTheResultTableAndSavesOnSave) {
  CalibratingGateway g;
  const Outcome o = run_ctl(g.gw, {"calibrate", "--method", "harmonic", "--save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  EXPECT_EQ(g.gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION", "SAVE"}));
  EXPECT_EQ(bytes_of(g.gw.sent[1]), (Bytes{0x05, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_NE(o.out.find("progress 0 % (0.00 rev)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("progress 50 % (1.50 rev)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("progress 100 % (3.00 rev)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("fit: ACK"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("METHOD"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("(HARMONIC_CONSTANT_SPEED)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("OFFSET_SIN_MV         12.25"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("SAVE: ACK (CalState SAVED)"), std::string::npos) << o.out;
}

TEST(Calibrate, ProgressBarOnATerminal) {
  CalibratingGateway g;
  const Outcome o = run_ctl(g.gw, {"calibrate", "--method", "harmonic", "--no-save"}, true);
  EXPECT_EQ(o.status, kExitOk) << o.err;
  EXPECT_NE(o.out.find("\r[###############---------------]  50 %  1.50 rev"), std::string::npos)
      << o.out;
}

TEST(Calibrate, JsonResult) {
  CalibratingGateway g;
  const Outcome o = run_ctl(g.gw, {"--json", "calibrate", "--method", "harmonic", "--no-save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  EXPECT_NE(o.out.find(R"("outcome":"ACK","figures":{"METHOD":1.0,"OFFSET_SIN_MV":12.25})"),
            std::string::npos)
      << o.out;
}

TEST(Calibrate, FailedFitIsRefusedInWordsAndNotSaved) {
  CalibratingGateway g;
  g.fit_ok = false;
  const Outcome o = run_ctl(g.gw, {"calibrate", "--method", "ellipse", "--save"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_EQ(g.gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION"}));
  EXPECT_NE(o.err.find("NACK_FIT_FAILED: the fit failed"), std::string::npos) << o.err;
  EXPECT_NE(o.out.find("fit: NACK_FIT_FAILED"), std::string::npos) << o.out;
  EXPECT_EQ(o.out.find("figures the gateway announced"), std::string::npos) << o.out;
}

TEST(Calibrate, InterruptSendsAbortAndWaitsForItsAnswer) {
  CalibratingGateway g;
  g.interrupt_after_progress = true;
  g.gw.pending.clear();
  // The SIGINT arrives after the progress frames START's answer brought.
  auto inner = g.gw.on_command;
  g.gw.on_command = [&](const protocol::CanFrame& f) {
    auto out = inner(f);
    if (testing::command_name(f) == "START_CALIBRATION") {
      for (const auto& r : out)
        g.gw.push(r);
      g.gw.push_interrupt();
      return std::vector<protocol::CanFrame>{};
    }
    return out;
  };
  const Outcome o = run_ctl(g.gw, {"calibrate", "--method", "harmonic", "--save"});
  EXPECT_EQ(o.status, kExitInterrupted);
  EXPECT_EQ(g.gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION", "ABORT"}));
  EXPECT_NE(o.err.find("ABORT: ACK"), std::string::npos) << o.err;
}

TEST(Calibrate, SilentGatewayDuringTheCollectionIsNoAnswerAndGetsAnAbort) {
  CalibratingGateway g;
  g.silent_after_start = true;
  const Outcome o = run_ctl(g.gw, {"--timeout", "0.5", "calibrate", "--method", "ellipse"});
  EXPECT_EQ(o.status, kExitNoAnswer);
  EXPECT_EQ(g.gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION", "ABORT"}));
  EXPECT_NE(o.err.find("went silent"), std::string::npos) << o.err;
}

TEST(Calibrate, RefusedStartIsExitOneAndNothingElseIsSent) {
  FakeGateway gw;
  gw.on_command = [](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("START_CALIBRATION", "NACK_LOCKED", "IDLE", "LOCKED")};
  };
  const Outcome o = run_ctl(gw, {"calibrate", "--method", "ellipse"});
  EXPECT_EQ(o.status, kExitRefused);
  EXPECT_EQ(gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION"}));
  EXPECT_NE(o.err.find("NACK_LOCKED: the gateway is locked"), std::string::npos) << o.err;
}

/// Makes `gw` locked: REQUEST_SEED answers seed 42, SEND_KEY unlocks (any key); other commands
/// go to what `gw` answered before.
void locked_until_key(FakeGateway& gw) {
  gw.on_command =
      [inner = gw.on_command](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    const std::string c = testing::command_name(f);
    if (c == "REQUEST_SEED") return {response(c, "ACK", "IDLE", "LOCKED", {{"Seed", 42}})};
    if (c == "SEND_KEY") return {response(c, "ACK", "IDLE", "UNLOCKED")};
    return inner(f);
  };
}

TEST(Calibrate, UnlocksFirstWithAKeyFile) {
  CalibratingGateway g;
  locked_until_key(g.gw);
  const Outcome o = run_ctl(
      g.gw, {"-k", testing::write_key_file(), "calibrate", "--method", "ellipse", "--save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  EXPECT_EQ(g.gw.sent_commands(),
            (std::vector<std::string>{"REQUEST_SEED", "SEND_KEY", "START_CALIBRATION", "SAVE"}));
}

/// A gateway that answers START_CALIBRATION (COLLECTING) and then sends CALIBRATION_PROGRESS
/// frames in `cal_state` with `progress` every 100 ms for 10 s, but never a result; other
/// commands get ACK in IDLE.
void progress_without_result(FakeGateway& gw, std::string_view cal_state,
                             std::vector<std::pair<std::string, double>> progress) {
  gw.on_command = [&gw, cal_state,
                   progress](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    const std::string c = testing::command_name(f);
    if (c == "START_CALIBRATION") {
      for (int i = 1; i <= 100; ++i)
        gw.push_at(response("CALIBRATION_PROGRESS", "ACK", cal_state, "UNLOCKED", progress),
                   gw.clock + i * 100ms);
      return {response(c, "ACK", "COLLECTING")};
    }
    return {response(c, "ACK", "IDLE")};
  };
}

TEST(Calibrate, CollectionThatNeverEndsIsAbortedAtTheCollectTimeout) {
  // Progress every 100 ms for ever: the gateway is alive, the collection does not end.
  FakeGateway gw;
  progress_without_result(gw, "COLLECTING", {{"Progress", 1}, {"CollectedRevolutions", 0.01}});
  const Outcome o =
      run_ctl(gw, {"calibrate", "--method", "ellipse", "--collect-timeout", "2", "--save"});
  EXPECT_EQ(o.status, kExitNoAnswer) << o.err;
  EXPECT_EQ(gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION", "ABORT"}));
  EXPECT_NE(o.err.find("the collection did not end within 2 s"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("ABORT: ACK (CalState IDLE)"), std::string::npos) << o.err;
}

TEST(Calibrate, FitThatNeverEndsIsAbortedAtTheFitTimeout) {
  // The collection ends (FITTING), then progress frames keep the link alive but no result comes.
  FakeGateway gw;
  progress_without_result(gw, "FITTING", {{"Progress", 100}, {"CollectedRevolutions", 1}});
  const Outcome o = run_ctl(gw, {"calibrate", "--method", "ellipse", "--fit-timeout", "3"});
  EXPECT_EQ(o.status, kExitNoAnswer) << o.err;
  EXPECT_EQ(gw.sent_commands(), (std::vector<std::string>{"START_CALIBRATION", "ABORT"}));
  EXPECT_NE(o.err.find("the fit did not end within 3 s"), std::string::npos) << o.err;
}

TEST(Calibrate, AbortTypedAtTheMultipointPromptSendsAbort) {
  FakeGateway gw;
  gw.on_command = [&](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    const std::string c = testing::command_name(f);
    return {response(c, "ACK", c == "ABORT" ? "IDLE" : "COLLECTING")};
  };
  gw.push_line("0");
  gw.push_line("abort");
  const Outcome o = run_ctl(gw, {"calibrate", "--method", "multipoint", "--no-save"});
  EXPECT_EQ(o.status, kExitRefused) << o.err;
  EXPECT_EQ(gw.sent_commands(),
            (std::vector<std::string>{"START_CALIBRATION", "ADD_POINT", "ABORT"}));
  EXPECT_NE(o.err.find("aborted by the user: sending ABORT"), std::string::npos) << o.err;
}

TEST(Calibrate, TimingSplitsTheRunIntoTheCtlsTimeAndTheGateways) {
  CalibratingGateway g;
  locked_until_key(g.gw);
  const Outcome o = run_ctl(g.gw, {"-k", testing::write_key_file(), "--json", "--timing",
                                   "calibrate", "--method", "ellipse", "--save"});
  ASSERT_EQ(o.status, kExitOk) << o.err;
  const auto line = o.out.find(R"({"event":"timing")");
  ASSERT_NE(line, std::string::npos) << o.out;
  const auto j = nlohmann::json::parse(o.out.substr(line, o.out.find('\n', line) - line));
  std::vector<std::string> waits;
  double sum = 0.0;
  for (const auto& p : j["pieces"]) {
    if (!p["ctl"].get<bool>()) waits.push_back(p["what"].get<std::string>());
    sum += p["ms"].get<double>();
  }
  // The fake gateway's clock moves 100 µs per frame taken: each wait has a length, the ctl's
  // own time is 0 on it.
  EXPECT_EQ(waits, (std::vector<std::string>{"REQUEST_SEED round trip", "SEND_KEY round trip",
                                             "START_CALIBRATION round trip", "collection and fit",
                                             "SAVE round trip"}));
  EXPECT_NEAR(sum, j["session_ms"].get<double>(), 1e-6);
  EXPECT_NEAR(j["collection_and_fit_ms"].get<double>(), 0.6, 1e-6);  // 6 frames after START's
  EXPECT_NEAR(j["added_ms"].get<double>(),
              j["round_trips_ms"].get<double>() + j["ctl_ms"].get<double>(), 1e-6);
  EXPECT_NE(o.err.find("timing: collection and fit"), std::string::npos) << o.err;
}

TEST(SessionTimingTest, CtlPiecesFillTheGapsBetweenTheGatewaysWaits) {
  const SteadyTime t0{};
  const auto at = [&](int ms) { return t0 + std::chrono::milliseconds(ms); };
  const std::vector<RequestTiming> requests{{"REQUEST_SEED", at(10), at(12), {}},
                                            {"SEND_KEY", at(13), at(15), {}},
                                            {"START_CALIBRATION", at(16), at(18), {}},
                                            {"ADD_POINT", at(100), at(102), {}},
                                            {"SAVE", at(1020), at(1030), {}}};
  const SessionTiming t = session_timing(t0, requests, FitWindow{at(18), at(1018)}, at(1031));
  std::vector<std::pair<std::string, double>> pieces;
  for (const auto& p : t.pieces)
    pieces.emplace_back((p.ctl ? "ctl " : "gw ") + p.what,
                        std::chrono::duration<double, std::milli>(p.length()).count());
  EXPECT_EQ(pieces, (std::vector<std::pair<std::string, double>>{
                        {"ctl start-up", 10},
                        {"gw REQUEST_SEED round trip", 2},
                        {"ctl REQUEST_SEED → SEND_KEY", 1},
                        {"gw SEND_KEY round trip", 2},
                        {"ctl SEND_KEY → START_CALIBRATION", 1},
                        {"gw START_CALIBRATION round trip", 2},
                        {"gw collection and fit", 1000},  // ADD_POINT inside it
                        {"ctl END_OF_RESULTS → SAVE", 2},
                        {"gw SAVE round trip", 10},
                        {"ctl SAVE → end", 1}}));
  EXPECT_EQ(t.session, 1031ms);
  EXPECT_EQ(t.collection_and_fit, 1000ms);
  EXPECT_EQ(t.round_trips, 16ms);
  EXPECT_EQ(t.ctl, 15ms);
  EXPECT_EQ(t.added(), 31ms);
}

TEST(Calibrate, MultipointAddsThePointsReadFromInputAndFinishes) {
  FakeGateway gw;
  gw.on_command = [&](const protocol::CanFrame& f) -> std::vector<protocol::CanFrame> {
    const std::string c = testing::command_name(f);
    if (c == "FINISH")
      return {response("CALIBRATION_PROGRESS", "ACK", "COLLECTING", "UNLOCKED",
                       {{"Progress", 17}, {"CollectedPoints", 2}}),
              response(c, "ACK", "FITTING"),
              response("CALIBRATION_RESULT", "ACK", "FITTED", "UNLOCKED",
                       {{"ResultIndex", 10}, {"ResultValue", 2}}),
              response("CALIBRATION_RESULT", "ACK", "FITTED", "UNLOCKED",
                       {{"ResultIndex", 255}, {"ResultCount", 1}})};
    return {response(c, "ACK", "COLLECTING")};
  };
  gw.push_line("0");
  gw.push_line("90.5");
  gw.push_line("finish");
  const Outcome o = run_ctl(gw, {"calibrate", "--method", "multipoint", "--no-save"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_EQ(gw.sent_commands(),
            (std::vector<std::string>{"START_CALIBRATION", "ADD_POINT", "ADD_POINT", "FINISH"}));
  EXPECT_EQ(bytes_of(gw.sent[0]), (Bytes{0x01, 0x02, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(bytes_of(gw.sent[2]), (Bytes{0x03, 0x5A, 0x23, 0, 0, 0, 0, 0}));  // 9050
  EXPECT_NE(o.out.find("POINT_COUNT"), std::string::npos) << o.out;
}

// ---- status ---------------------------------------------------------------------------------

/// Frames of a cyclic message with a valid E2E P11 protection, counter 0, 1, …
class E2ESender {
 public:
  explicit E2ESender(std::string message)
      : message_(std::move(message)), codec_(testing::codec_of(message_)) {
    binding_ = **protocol::bind_e2e(testing::gateway_dbc(), codec_);
    protector_.emplace(binding_.config);
  }
  /// corrupt_crc: the CRC byte is wrong; skip: one counter value is left out before this frame.
  protocol::CanFrame next(const std::vector<std::pair<std::string, double>>& values,
                          bool corrupt_crc = false, bool skip = false) {
    if (skip) (void)frame(values);
    auto f = frame(values);
    if (corrupt_crc) f.data[0] ^= 0x5A;
    return f;
  }

 private:
  protocol::CanFrame frame(const std::vector<std::pair<std::string, double>>& values) {
    auto f = testing::make_frame(message_, values);
    (void)protector_->protect(std::span(f.data.data(), f.len));
    return f;
  }
  std::string message_;
  protocol::MessageCodec codec_;
  protocol::E2EBinding binding_;
  std::optional<protocol::E2EProtector> protector_;
};

TEST(Status, CountsCrcErrorsAndSkippedCountersAsAnE2EReceiver) {
  FakeGateway gw;
  E2ESender angle("AngleData"), diagnostics("Diagnostics");
  // The DBC's E2EMaxDeltaCounter is 2 for AngleData: one frame lost is OKSOMELOST.
  gw.push(angle.next({{"Angle", 10.0}}));        // counter 0: synchronises
  gw.push(angle.next({{"Angle", 10.5}}));        // 1: OK
  gw.push(angle.next({{"Angle", 11.0}}, true));  // 2, corrupt: ERROR (CRC)
  gw.push(angle.next({{"Angle", 11.5}}));        // 3 after 1: OKSOMELOST, 1 lost
  const auto after_skip = angle.next({{"Angle", 11.75}}, false, true);
  gw.push(after_skip);                                     // 5 after 3: OKSOMELOST, 1 lost
  gw.push(after_skip);                                     // 5 again: REPEATED
  gw.push(angle.next({{"Angle", 12.25}, {"Turns", -2}}));  // 6: OK
  gw.push(diagnostics.next({{"Radius", 100}, {"OffsetDrift", 1}}));
  const Outcome o = run_ctl(gw, {"--json", "status", "--passive"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  EXPECT_TRUE(gw.sent.empty());  // --passive sends nothing
  const auto j = nlohmann::json::parse(o.out);
  const auto& a = j["messages"]["AngleData"];
  EXPECT_EQ(a["frames"], 7);
  EXPECT_EQ(a["signals"]["Angle"], 12.25);
  EXPECT_EQ(a["signals"]["Turns"], -2);
  EXPECT_EQ(a["choices"]["Status"], "OK");
  const auto& e = a["e2e"];
  EXPECT_EQ(e["initial"], 1) << e.dump();
  EXPECT_EQ(e["ok"], 2);
  EXPECT_EQ(e["wrong_crc"], 1);
  EXPECT_EQ(e["ok_some_lost"], 2);
  EXPECT_EQ(e["lost_frames"], 2);
  EXPECT_EQ(e["repeated"], 1);
  EXPECT_EQ(e["wrong_sequence"], 0);
  const auto& d = j["messages"]["Diagnostics"];
  EXPECT_EQ(d["e2e"]["initial"], 1);
  EXPECT_EQ(d["e2e"]["error"], 0);
  EXPECT_EQ(d["signals"]["Radius"], 100.0);
  EXPECT_EQ(d["flags"], nlohmann::json::array({"OffsetDrift"}));
  EXPECT_EQ(d["flag_counts"]["OffsetDrift"], 1);
}

TEST(Status, AskedForTheGatewayStateReadsDbcRevision) {
  FakeGateway gw;
  E2ESender angle("AngleData"), diagnostics("Diagnostics");
  gw.on_command = [&](const protocol::CanFrame&) -> std::vector<protocol::CanFrame> {
    return {response("READ_PARAMETER", "ACK", "SAVED", "LOCKED",
                     {{"ParameterIndex", 12}, {"ParameterInteger", 2}}),
            angle.next({{"Angle", 1}}), diagnostics.next({{"Radius", 99.8}})};
  };
  const Outcome o = run_ctl(gw, {"status"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  ASSERT_EQ(gw.sent.size(), 1u);
  EXPECT_EQ(bytes_of(gw.sent[0]), (Bytes{0x0A, 0x0C, 0, 0, 0, 0, 0, 0}));
  EXPECT_NE(o.out.find("CalState=SAVED SecurityState=LOCKED"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("Angle=1.00 deg"), std::string::npos) << o.out;
}

TEST(Status, WatchCountsTimeOutsAndSequenceErrorsAsFramesArrive) {
  FakeGateway gw;
  E2ESender angle("AngleData"), diagnostics("Diagnostics");
  const SteadyTime t0 = gw.now();
  const auto at = [&](int ms) { return t0 + std::chrono::milliseconds(ms); };
  // AngleData every 10 ms (its GenMsgCycleTime); a 40 ms gap (3 receive cycles without a
  // frame); then a jump of 3 counter values (more than E2EMaxDeltaCounter 2: WRONGSEQUENCE).
  gw.push_at(angle.next({{"Angle", 1}}), at(0));
  gw.push_at(diagnostics.next({{"Radius", 100}}), at(5));
  gw.push_at(angle.next({{"Angle", 2}}), at(10));
  gw.push_at(angle.next({{"Angle", 3}}), at(20));
  gw.push_at(angle.next({{"Angle", 4}}), at(60));
  (void)angle.next({{"Angle", 5}});
  (void)angle.next({{"Angle", 6}});
  gw.push_at(angle.next({{"Angle", 7}}), at(70));
  const Outcome o = run_ctl(
      gw, {"--json", "status", "--passive", "--watch", "--interval", "0.05", "--duration", "0.1"});
  EXPECT_EQ(o.status, kExitOk) << o.err;
  std::vector<nlohmann::json> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = o.out.find('\n', start)) != std::string::npos; start = nl + 1)
    lines.push_back(nlohmann::json::parse(o.out.substr(start, nl - start)));
  ASSERT_GE(lines.size(), 2u) << o.out;  // a reading every 50 ms, and the final one
  const auto& e = lines.back()["messages"]["AngleData"]["e2e"];
  EXPECT_EQ(lines.back()["messages"]["AngleData"]["frames"], 5) << e.dump();
  EXPECT_EQ(e["initial"], 1) << e.dump();
  EXPECT_EQ(e["ok"], 3) << e.dump();              // counters 1, 2, 3
  EXPECT_EQ(e["wrong_sequence"], 1) << e.dump();  // 6 after 3
  // 3 cycles in the 20→60 ms gap, and 2 in the 70→100 ms gap still open at the end.
  EXPECT_EQ(e["no_new_data"], 5) << e.dump();
  EXPECT_EQ(lines.back()["messages"]["AngleData"]["signals"]["Angle"], 7.0);
}

TEST(Status, NoFramesIsNoAnswerWithinTheTimeout) {
  FakeGateway gw;
  const auto before = gw.now();
  const Outcome o = run_ctl(gw, {"--timeout", "0.5", "status", "--passive"});
  EXPECT_EQ(o.status, kExitNoAnswer);
  EXPECT_NE(o.err.find("is angle-gateway running there?"), std::string::npos) << o.err;
  EXPECT_LE(gw.now() - before, 1s);
}

// ---- command line ---------------------------------------------------------------------------

TEST(CommandLine, BadUsageIsExitTwoAndSendsNothing) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{},
        {"calibrate"},
        {"calibrate", "-m", "spiral"},
        {"calibrate", "-m", "ellipse", "--orders", "1-3"},
        {"calibrate", "-m", "multipoint", "--revolutions", "2"},
        {"calibrate", "-m", "harmonic", "--orders", "0-3"},
        {"calibrate", "-m", "harmonic", "--save", "--no-save"},
        {"set-direction", "up"},
        {"add-point"},
        {"--json", "save"},
        {"status", "--duration", "1"},
        {"frobnicate"}}) {
    FakeGateway gw;
    const Outcome o = run_ctl(gw, args);
    EXPECT_EQ(o.status, kExitUsage) << ::testing::PrintToString(args);
    EXPECT_TRUE(gw.sent.empty());
  }
}

TEST(CommandLine, HelpDocumentsTheExitStatuses) {
  FakeGateway gw;
  const Outcome o = run_ctl(gw, {"--help"});
  EXPECT_EQ(o.status, kExitOk);
  EXPECT_NE(o.out.find("Exit status: 0 done; 1 refused by the gateway"), std::string::npos);
  EXPECT_NE(o.out.find("3 no answer"), std::string::npos);
  EXPECT_NE(o.out.find("4 CAN interface missing or down"), std::string::npos);
}

TEST(CommandLine, HarmonicOrders) {
  EXPECT_EQ(parse_orders("1-8"), 0x00FF);
  EXPECT_EQ(parse_orders("1,2,4"), 0x000B);
  EXPECT_EQ(parse_orders("2,3,5-7"), 0x0076);
  EXPECT_EQ(parse_orders("16"), 0x8000);
  EXPECT_EQ(parse_orders(""), std::nullopt);
  EXPECT_EQ(parse_orders("17"), std::nullopt);
  EXPECT_EQ(parse_orders("3-1"), std::nullopt);
  EXPECT_EQ(parse_orders("1,"), std::nullopt);
}

TEST(CommandLine, DefaultsAreTheGatewaysDefaults) {
  const app::GatewayConfig gateway;
  EXPECT_EQ(kInstalledDbcPath, gateway.dbc_path);
  EXPECT_EQ(kDefaultInterface, gateway.interface);
}

}  // namespace
}  // namespace agw::gateway::ctl
