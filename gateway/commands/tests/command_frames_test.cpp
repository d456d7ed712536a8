// CommandFrameCodec on the project's DBC (dbc/angle_gateway.dbc): every wrong length for every
// command, unknown commands, out-of-range arguments → the NACK and no change; byte layouts of
// Seed/Key as the DBC comments state; responses round-trip through the codec; contract checks;
// every answer to every command code 0..255 and every NACK decodes (with the project's codec) as
// the multiplexer branch of what it answers.
#include "gateway/commands/command_frames.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <bit>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "gateway/commands/tests/commands_test_support.hpp"
#include "protocol/dbc/parser.hpp"

namespace agw::gateway::commands {
namespace {

std::string dbc_text() {
  std::ifstream in(std::string(AGW_SOURCE_DIR) + "/dbc/angle_gateway.dbc");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::expected<CommandFrameCodec, std::string> codec_from(
    const std::string& text, protocol::dbc::Mode mode = protocol::dbc::Mode::kStrict) {
  protocol::dbc::ParseOptions options;
  options.mode = mode;
  options.file_name = "angle_gateway.dbc";
  auto parsed = protocol::dbc::parse(text, options);
  if (!parsed.ok()) return std::unexpected(std::string("parse failed"));
  return CommandFrameCodec::create(*parsed.database);
}

const CommandFrameCodec& codec() {
  static const CommandFrameCodec c = [] {
    auto r = codec_from(dbc_text());
    if (!r) {
      ADD_FAILURE() << r.error();
      std::abort();
    }
    return std::move(*r);
  }();
  return c;
}

protocol::CanFrame frame(std::initializer_list<std::uint8_t> bytes, std::uint8_t len = 8) {
  protocol::CanFrame f;
  f.id = 0x6F0;
  f.len = len;
  std::size_t i = 0;
  for (const std::uint8_t b : bytes)
    f.data[i++] = b;
  return f;
}

TEST(CommandFrames, IdsFromTheDbc) {
  EXPECT_EQ(codec().command_id(), 1776u);
  EXPECT_FALSE(codec().command_extended());
  EXPECT_EQ(codec().response_id(), 1784u);
}

TEST(CommandFrames, DecodesEveryCommand) {
  const auto d = [](std::initializer_list<std::uint8_t> b) {
    auto c = codec().decode(frame(b));
    EXPECT_TRUE(c) << "command " << int(*b.begin());
    return c.value_or(Command{Abort{}});
  };
  const auto start = std::get<StartCalibration>(d({1, 1, 12, 0x03, 0x80}));
  EXPECT_EQ(start.method, Method::kHarmonicConstantSpeed);
  EXPECT_EQ(start.revolutions, 12);
  EXPECT_EQ(start.harmonic_orders, 0x8003);
  EXPECT_TRUE(std::holds_alternative<Abort>(d({2})));
  // ReferenceAngle 0.01 deg, Intel: 0x8CA0 = 36000 would be 360.00; 0x8C9F = 35999 → 359.99.
  EXPECT_NEAR(std::get<AddPoint>(d({3, 0x9F, 0x8C})).reference_deg, 359.99, 1e-9);
  EXPECT_TRUE(std::holds_alternative<Finish>(d({4})));
  EXPECT_TRUE(std::holds_alternative<Save>(d({5})));
  EXPECT_TRUE(std::holds_alternative<Load>(d({6})));
  EXPECT_TRUE(std::holds_alternative<ResetDefaults>(d({7})));
  EXPECT_NEAR(std::get<SetZero>(d({8, 0x10, 0x27})).zero_angle_deg, 100.0, 1e-9);
  EXPECT_EQ(std::get<SetDirection>(d({9, 1})).direction, Direction::kCw);
  EXPECT_EQ(std::get<ReadParameter>(d({10, 64})).index, 64);
  EXPECT_TRUE(std::holds_alternative<RequestSeed>(d({11})));
  // Key: big-endian in bytes 1..4 (DBC comment: byte 1 first).
  EXPECT_EQ(std::get<SendKey>(d({12, 0x8d, 0x49, 0xe5, 0xce})).key, 0x8d49e5ceu);
}

TEST(CommandFrames, EveryWrongLengthOfEveryCommand) {
  for (unsigned code = 1; code <= 12; ++code) {
    for (unsigned len = 0; len <= 15; ++len) {
      if (len == 8) continue;
      auto f = frame({static_cast<std::uint8_t>(code)}, static_cast<std::uint8_t>(len));
      const auto r = codec().decode(f);
      ASSERT_FALSE(r) << code << "/" << len;
      EXPECT_EQ(r.error(), (FrameRejection{true, static_cast<std::uint8_t>(len ? code : 0),
                                           Result::kNackBadLength}))
          << "command " << code << " length " << len;
    }
    for (const unsigned len : {12u, 16u, 20u, 24u, 32u, 48u, 64u}) {  // CAN FD lengths
      auto f = frame({static_cast<std::uint8_t>(code)}, static_cast<std::uint8_t>(len));
      f.fd = true;
      const auto r = codec().decode(f);
      ASSERT_FALSE(r);
      EXPECT_EQ(r.error().nack, Result::kNackBadLength) << "FD length " << len;
      EXPECT_EQ(r.error().command, code);
    }
    auto fd8 = frame({static_cast<std::uint8_t>(code)});
    fd8.fd = true;
    EXPECT_TRUE(codec().decode(fd8)) << "an 8-byte FD frame is 8 bytes";
  }
}

TEST(CommandFrames, UnknownCommands) {
  for (unsigned code = 0; code <= 255; ++code) {
    if (code >= 1 && code <= 12) continue;
    const auto r = codec().decode(frame({static_cast<std::uint8_t>(code)}));
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error(),
              (FrameRejection{true, static_cast<std::uint8_t>(code), Result::kNackUnknownCommand}))
        << code;
  }
}

TEST(CommandFrames, OutOfRangeAndUndefinedArguments) {
  const auto bad = [](std::initializer_list<std::uint8_t> b) {
    const auto r = codec().decode(frame(b));
    EXPECT_FALSE(r) << "command " << int(*b.begin()) << " arg " << int(*(b.begin() + 1));
    if (!r) {
      EXPECT_EQ(r.error().nack, Result::kNackBadArgument);
      EXPECT_EQ(r.error().command, *b.begin());
    }
  };
  for (unsigned m = 3; m <= 255; ++m)
    bad({1, static_cast<std::uint8_t>(m), 1});  // Method
  for (unsigned v = 101; v <= 255; ++v)
    bad({1, 0, static_cast<std::uint8_t>(v)});  // Revolutions
  bad({3, 0xA0, 0x8C});                         // ReferenceAngle 360.00
  bad({3, 0xFF, 0xFF});                         // 655.35
  bad({8, 0xA0, 0x8C});                         // ZeroAngle 360.00
  for (unsigned d = 2; d <= 255; ++d)
    bad({9, static_cast<std::uint8_t>(d)});  // Direction
  // READ_PARAMETER passes every index on: the machine refuses an unknown one, echoing it.
  for (unsigned i = 0; i <= 255; ++i) {
    const auto r = codec().decode(frame({10, static_cast<std::uint8_t>(i)}));
    ASSERT_TRUE(r) << i;
    EXPECT_EQ(std::get<ReadParameter>(*r).index, i);
  }
  // Limits themselves are fine.
  EXPECT_TRUE(codec().decode(frame({1, 2, 100})));
  EXPECT_TRUE(codec().decode(frame({1, 0, 0})));  // 0 is in the DBC range; the machine decides
}

TEST(CommandFrames, NotCommandsAreIgnored) {
  auto other = frame({1});
  other.id = 0x123;
  EXPECT_FALSE(codec().decode(other).error().answer);
  auto remote = frame({}, 8);
  remote.remote = true;
  EXPECT_FALSE(codec().decode(remote).error().answer);
  auto extended = frame({1});
  extended.extended = true;
  EXPECT_FALSE(codec().decode(extended).error().answer);
  auto error = frame({1});
  error.error = true;
  EXPECT_FALSE(codec().decode(error).error().answer);
}

TEST(CommandFrames, SeedIsBigEndianInBytes3To6) {
  Response r;
  r.command = 11;
  r.result = Result::kAck;
  r.cal_state = CalState::kFitted;
  r.security_state = security::SecurityState::kLocked;
  r.payload = SeedPayload{0x12345678u};
  const protocol::CanFrame f = codec().encode(r);
  EXPECT_EQ(f.id, 0x6F8u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 11);
  EXPECT_EQ(f.data[1], 0);
  EXPECT_EQ(f.data[2], 0x03);  // CalState 3 in bits 16..19, SecurityState 0 in 20..21
  EXPECT_EQ(f.data[3], 0x12);
  EXPECT_EQ(f.data[4], 0x34);
  EXPECT_EQ(f.data[5], 0x56);
  EXPECT_EQ(f.data[6], 0x78);
}

TEST(CommandFrames, ResponsesDecodeByNameAsSent) {
  protocol::dbc::ParseOptions options;
  auto parsed = protocol::dbc::parse(dbc_text(), options);
  ASSERT_TRUE(parsed.ok());
  const protocol::dbc::Message* m = nullptr;
  for (const auto& msg : parsed.database->messages)
    if (msg.name == "CalResponse") m = &msg;
  ASSERT_NE(m, nullptr);
  auto rc = protocol::MessageCodec::build(*m);
  ASSERT_TRUE(rc);
  const auto value = [&](const protocol::CanFrame& f, std::string_view name) {
    const auto h = rc->find_signal(name);
    EXPECT_TRUE(h) << name;
    const auto v = rc->decode_physical(*h, f.payload());
    EXPECT_TRUE(v) << name;
    return v.value_or(-1.0);
  };

  Response p;
  p.command = 240;
  p.cal_state = CalState::kCollecting;
  p.security_state = security::SecurityState::kUnlocked;
  p.payload = ProgressPayload{42, 1.2345, 7};
  auto f = codec().encode(p);
  EXPECT_EQ(value(f, "Command"), 240);
  EXPECT_EQ(value(f, "Result"), 0);
  EXPECT_EQ(value(f, "CalState"), 1);
  EXPECT_EQ(value(f, "SecurityState"), 1);
  EXPECT_EQ(value(f, "Progress"), 42);
  EXPECT_NEAR(value(f, "CollectedRevolutions"), 1.23, 0.0051);  // 0.01 rev steps
  EXPECT_EQ(value(f, "CollectedPoints"), 7);

  p.payload = ProgressPayload{100, 1000.0, 255};  // beyond 655.35 rev: clamped, not wrapped
  EXPECT_NEAR(value(codec().encode(p), "CollectedRevolutions"), 655.35, 1e-9);

  Response res;
  res.command = 241;
  res.result = Result::kAck;
  res.cal_state = CalState::kFitted;
  res.payload = ResultPayload{ResultIndex::kBetaDeg, 1.5f};
  f = codec().encode(res);
  EXPECT_EQ(value(f, "ResultIndex"), 7);
  EXPECT_EQ(value(f, "ResultValue"), 1.5);
  // Every figure decodes under the DBC name the gateway gives it (as dbc-tool decode prints it),
  // its value exact in float32 (a signed speed too).
  const auto result_index = rc->find_signal("ResultIndex");
  ASSERT_TRUE(result_index);
  for (unsigned i = 0; i < kResultIndexCount; ++i) {
    const auto index = static_cast<ResultIndex>(i);
    const float v = i % 2 ? -647.75f : 0.0012f * static_cast<float>(i);
    res.payload = ResultPayload{index, v};
    f = codec().encode(res);
    EXPECT_EQ(value(f, "ResultIndex"), i);
    EXPECT_EQ(value(f, "ResultValue"), static_cast<double>(v)) << to_string(index);
    const std::string* name = rc->choice_text(*result_index, i);
    ASSERT_NE(name, nullptr) << i;
    EXPECT_EQ(*name, to_string(index));
  }
  EXPECT_EQ(rc->choice_text(*result_index, kResultIndexCount), nullptr)
      << "a DBC figure the gateway never sends";

  res.payload = ResultsEndPayload{9};
  f = codec().encode(res);
  EXPECT_EQ(value(f, "ResultIndex"), 255);  // END_OF_RESULTS
  EXPECT_EQ(value(f, "ResultCount"), 9);
  EXPECT_EQ(f.data[4], 9);

  Response par;
  par.command = 10;
  par.result = Result::kAck;
  par.security_state = security::SecurityState::kDisabled;
  par.payload = ParameterPayload{5, -2.25f};  // BETA_DEG: float32
  f = codec().encode(par);
  EXPECT_EQ(value(f, "Result"), 0);
  EXPECT_EQ(value(f, "SecurityState"), 3);
  EXPECT_EQ(value(f, "ParameterIndex"), 5);
  EXPECT_EQ(value(f, "ParameterValue"), -2.25);
  par.payload = ParameterPayload{11, std::uint32_t{4000000001u}};  // STORE_GENERATION: integer
  f = codec().encode(par);
  EXPECT_EQ(value(f, "ParameterInteger"), 4000000001.0);
  par.result = Result::kNackBadArgument;
  par.payload = ParameterPayload{200, std::uint32_t{0}};  // unknown: only the index is sent
  f = codec().encode(par);
  EXPECT_EQ(value(f, "ParameterIndex"), 200);
  EXPECT_EQ(f.data[4] | f.data[5] | f.data[6] | f.data[7], 0);

  Response unknown;
  unknown.command = static_cast<std::uint8_t>(CommandCode::kInvalidCommand);
  unknown.result = Result::kNackUnknownCommand;
  unknown.payload = RejectedPayload{0xF1};
  f = codec().encode(unknown);
  EXPECT_EQ(f.data[0], 0);
  EXPECT_EQ(f.data[1], 1);
  EXPECT_EQ(value(f, "RejectedCommand"), 0xF1);
}

TEST(CommandFrames, ContractMismatchesStopStartUp) {
  const std::string good = dbc_text();
  ASSERT_TRUE(codec_from(good));
  const auto broken = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    // Tolerant: comments on the renamed objects are only warnings, so the codec sees the DBC.
    auto r = codec_from(text, protocol::dbc::Mode::kTolerant);
    EXPECT_FALSE(r) << "accepted a DBC with " << to;
    return r ? std::string() : r.error();
  };
  EXPECT_NE(broken(" SG_ Method m1", " SG_ Methode m1").find("no signal Method"),
            std::string::npos);
  EXPECT_NE(broken("1 \"START_CALIBRATION\" 2 \"ABORT\"", "1 \"START\" 2 \"ABORT\"")
                .find("no \"START_CALIBRATION\""),
            std::string::npos);
  EXPECT_NE(broken("13 \"NACK_NO_STORED_CALIBRATION\"", "14 \"NACK_NO_STORED_CALIBRATION\"")
                .find("is 14 in the DBC"),
            std::string::npos);
  EXPECT_NE(broken("BO_ 1784 CalResponse", "BO_ 1785 CalResponseX").find("no message CalResponse"),
            std::string::npos);
  // The contract revision.
  EXPECT_NE(broken("VERSION \"angle_gateway 3\"", "VERSION \"angle_gateway 1.0\"")
                .find("this build implements the contract \"angle_gateway 3\""),
            std::string::npos);
  EXPECT_NE(broken("VERSION \"angle_gateway 3\"", "VERSION \"angle_gateway 2\"")
                .find("DBC VERSION is \"angle_gateway 2\""),
            std::string::npos)
      << "the contract before the motion figures";
  // The self-calibration's figures, by name and value.
  EXPECT_NE(broken("29 \"LEAKAGE_ESTIMATE_DEG\"", "29 \"LEAKAGE_DEG\"")
                .find("no \"LEAKAGE_ESTIMATE_DEG\""),
            std::string::npos);
  EXPECT_NE(broken("11 \"QUALITY\"", "30 \"QUALITY\"").find("\"QUALITY\" is 30 in the DBC"),
            std::string::npos);
  EXPECT_NE(broken("ResultValue ResultIndex 0-254;", "ResultValue ResultIndex 0-20;")
                .find("ResultIndex 21 must select ResultValue"),
            std::string::npos);
  // The multiplexing must put every value where the gateway writes it.
  EXPECT_NE(broken("ParameterValue ParameterIndex 1-6, 48-79;",
                   "ParameterValue ParameterIndex 1-6, 11-11, 48-79;")
                .find("ParameterIndex 11 (STORE_GENERATION) must select ParameterInteger"),
            std::string::npos);
  EXPECT_NE(broken("ParameterInteger ParameterIndex 0-0, 7-12, 32-47;",
                   "ParameterInteger ParameterIndex 0-0, 7-11, 32-47;")
                .find("ParameterIndex 12 (DBC_REVISION) must select ParameterInteger"),
            std::string::npos);
  EXPECT_NE(broken("ResultCount ResultIndex 255-255;", "ResultCount ResultIndex 254-254;")
                .find("ResultIndex 255 must select ResultCount"),
            std::string::npos);
  EXPECT_NE(broken("RejectedCommand Command 0-0;", "RejectedCommand Command 1-1;")
                .find("INVALID_COMMAND must select RejectedCommand"),
            std::string::npos);
}

// ---- through the machine ---------------------------------------------------------------------

class FramesIntoMachine : public test::MachineFixture {};

TEST_F(FramesIntoMachine, MalformedFramesAnswerOnceAndChangeNothing) {
  reach(CalState::kCollecting, Method::kMultipoint);
  sample_tick();
  std::vector<protocol::CanFrame> malformed;
  for (unsigned code = 1; code <= 12; ++code)
    for (unsigned len = 0; len < 8; ++len)
      malformed.push_back(
          frame({static_cast<std::uint8_t>(code), 0, 1}, static_cast<std::uint8_t>(len)));
  for (const unsigned code : {0u, 13u, 240u, 241u, 255u})
    malformed.push_back(frame({static_cast<std::uint8_t>(code)}));
  malformed.push_back(frame({1, 7, 3}));        // Method 7
  malformed.push_back(frame({3, 0xA0, 0x8C}));  // ADD_POINT 360°
  malformed.push_back(frame({9, 2}));           // Direction 2
  malformed.push_back(frame({10, 20}));         // undefined parameter
  for (const protocol::CanFrame& f : malformed) {
    const MachineSnapshot before = machine_->snapshot();
    const test::EngineCalls calls = engine_.calls;
    const std::size_t count = sink_.responses.size();
    dispatch_frame(codec(), *machine_, f);
    ASSERT_EQ(sink_.responses.size(), count + 1) << "one response per frame";
    EXPECT_NE(sink_.responses.back().result, Result::kAck);
    EXPECT_EQ(sink_.responses.back().cal_state, CalState::kCollecting);
    EXPECT_EQ(machine_->snapshot(), before);
    EXPECT_EQ(engine_.calls, calls);
    EXPECT_EQ(machine_->take_calibration(), nullptr);
  }
  // A good frame still works afterwards.
  dispatch_frame(codec(), *machine_, frame({3, 0x10, 0x27}));
  EXPECT_EQ(sink_.responses.back().result, Result::kAck);
  ASSERT_EQ(engine_.points.size(), 1u);
  EXPECT_NEAR(engine_.points[0].first, 100.0, 1e-9);
}

TEST_F(FramesIntoMachine, SeedKeyExchangeOverFrames) {
  random_.queue = {0x12345678u};
  dispatch_frame(codec(), *machine_, frame({11}));
  const protocol::CanFrame seed = codec().encode(sink_.responses.back());
  EXPECT_EQ(seed.data[3], 0x12);
  EXPECT_EQ(seed.data[6], 0x78);
  // The tester's side: HMAC over the seed bytes as they are in the frame, key into bytes 1..4.
  const std::uint32_t key = security::compute_key(
      test::test_secret(), std::uint32_t{seed.data[3]} << 24 | std::uint32_t{seed.data[4]} << 16 |
                               std::uint32_t{seed.data[5]} << 8 | seed.data[6]);
  EXPECT_EQ(key, 0x8d49e5ceu);
  dispatch_frame(
      codec(), *machine_,
      frame({12, static_cast<std::uint8_t>(key >> 24), static_cast<std::uint8_t>(key >> 16),
             static_cast<std::uint8_t>(key >> 8), static_cast<std::uint8_t>(key)}));
  EXPECT_EQ(sink_.responses.back().result, Result::kAck);
  EXPECT_EQ(machine_->security_state(), security::SecurityState::kUnlocked);
}

// ---- every answer is told apart by its multiplexer value ---------------------------------------

/// CalResponse through the project's codec, whole-frame decode: what a client sorting answers by
/// their mux value sees.
class ResponseBranches {
 public:
  ResponseBranches() {
    auto parsed = protocol::dbc::parse(dbc_text(), protocol::dbc::ParseOptions{});
    EXPECT_TRUE(parsed.ok());
    db_ = std::move(*parsed.database);
    codec_ = protocol::DatabaseCodec::build(db_);
  }

  /// The response `r` answers a frame whose byte 0 was `sent` (nullopt: unasked). Checks that it
  /// decodes as that branch: Command = `sent` for a command code, else INVALID_COMMAND with
  /// RejectedCommand = `sent`; no signal of another branch is active.
  void expect_answers(std::optional<std::uint8_t> sent, const Response& r,
                      const std::string& what) {
    const protocol::CanFrame f = codec().encode(r);
    const protocol::MessageCodec* m = codec_.find(f.id, f.extended);
    ASSERT_NE(m, nullptr);
    const auto decoded = m->decode(f.payload());
    ASSERT_TRUE(decoded) << what;
    std::map<std::string, std::uint64_t> signals;
    for (const protocol::DecodedSignal& s : decoded->signals)
      signals[s.signal->name] = s.raw;
    std::set<std::string> allowed = {"Command", "Result", "CalState", "SecurityState"};
    std::uint64_t command = 0;
    if (!sent) {
      command = r.command;  // 240 / 241
      EXPECT_TRUE(command == 240 || command == 241) << what;
      allowed.insert({"Progress", "CollectedRevolutions", "CollectedPoints", "ResultIndex",
                      "ResultValue", "ResultCount"});
    } else if (is_command_code(*sent)) {
      command = *sent;
      if (command == 10) allowed.insert({"ParameterIndex", "ParameterValue", "ParameterInteger"});
      if (command == 11) allowed.insert("Seed");
    } else {
      command = 0;  // INVALID_COMMAND
      allowed.insert("RejectedCommand");
      EXPECT_EQ(signals["RejectedCommand"], *sent) << what;
    }
    EXPECT_EQ(signals["Command"], command) << what;
    for (const auto& [name, raw] : signals)
      EXPECT_TRUE(allowed.contains(name))
          << what << ": " << name << " = " << raw << " belongs to another branch";
    ++checked_;
    results_.insert(r.result);
  }

  std::size_t checked_ = 0;
  std::set<Result> results_;

 private:
  protocol::dbc::Database db_;
  protocol::DatabaseCodec codec_;
};

TEST_F(FramesIntoMachine, EveryAnswerToEveryCodeDecodesAsItsOwnBranch) {
  ResponseBranches branches;
  // Every code 0..255, as an 8-byte frame with zero arguments and with wrong lengths, in states
  // that give ACKs, LOCKED, BUSY, WRONG_STATE, NO_VALID_POSITION, BAD_ARGUMENT, … answers.
  struct Setup {
    const char* name;
    std::function<void()> reach_it;
  };
  const std::vector<Setup> setups = {
      {"locked", [] {}},
      {"unlocked idle", [this] { unlock(); }},
      {"unlocked idle, no position",
       [this] {
         unlock();
         sample_tick(0.0, 0.0, false);
       }},
      {"collecting", [this] { reach(CalState::kCollecting, Method::kMultipoint); }},
      {"fitting", [this] { reach(CalState::kFitting); }},
      {"fitted", [this] { reach(CalState::kFitted); }},
  };
  for (const Setup& setup : setups) {
    for (unsigned code = 0; code <= 255; ++code) {
      for (const std::uint8_t len : {8, 0, 1, 7}) {
        make_machine();
        setup.reach_it();
        const std::size_t mark = sink_.responses.size();
        const auto byte0 = static_cast<std::uint8_t>(code);
        dispatch_frame(codec(), *machine_, frame({byte0}, len));
        // A SAVE answers when its write is done (while fitting it is refused at once).
        if (code == 5 && machine_->state() != CalState::kFitting) finish_jobs();
        const std::string what =
            fmt::format("{}: code {} length {}", setup.name, code, static_cast<int>(len));
        std::size_t answers = 0;
        for (std::size_t i = mark; i < sink_.responses.size(); ++i) {
          const Response& r = sink_.responses[i];
          const bool unasked = r.command == 240 || r.command == 241;
          // FINISH sends the final counts (an unasked progress frame) before its answer.
          if (unasked && code == 4) {
            branches.expect_answers(std::nullopt, r, what);
            continue;
          }
          ++answers;
          branches.expect_answers(len == 0 ? std::uint8_t{0} : byte0, r, what);
        }
        EXPECT_EQ(answers, 1u) << what;
      }
    }
  }
  // Every NACK the frame layer can give, for every code.
  for (unsigned code = 0; code <= 255; ++code) {
    for (unsigned result = 0; result <= static_cast<unsigned>(Result::kNackNoValidPosition);
         ++result) {
      const std::size_t mark = sink_.responses.size();
      machine_->reject(static_cast<std::uint8_t>(code), static_cast<Result>(result));
      ASSERT_EQ(sink_.responses.size(), mark + 1);
      branches.expect_answers(static_cast<std::uint8_t>(code), sink_.responses.back(),
                              fmt::format("reject({}, {})", code, result));
    }
  }
  EXPECT_EQ(branches.results_.size(), static_cast<std::size_t>(Result::kNackNoValidPosition) + 1)
      << "every Result value was checked";
  EXPECT_GT(branches.checked_, 6u * 256u * 4u);
}

}  // namespace
}  // namespace agw::gateway::commands
