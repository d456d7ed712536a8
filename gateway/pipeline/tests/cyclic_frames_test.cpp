// CyclicFrameEncoder on the project's DBC: frames decode back through the codec to the values
// written, E2E (alive counter, CRC) checks with the receiver side, SNA, clamping; and every
// start-up refusal (missing message/signal, wrong length, too narrow, overlap, E2E layout,
// value tables, cycle time, data id) names the message and signal.
#include "gateway/pipeline/cyclic_frames.hpp"

#include <gtest/gtest.h>

#include <initializer_list>

#include "gateway/pipeline/tests/pipeline_test_support.hpp"
#include "protocol/e2e.hpp"

namespace agw::gateway::pipeline {
namespace {

using test::decoded;
using test::decoded_raw;

TEST(CyclicFrames, BindsTheProjectDbc) {
  CyclicFrameEncoder e = test::project_encoder();
  EXPECT_EQ(e.angle_data_id(), 0x190u);
  EXPECT_EQ(e.diagnostics_id(), 0x191u);
  EXPECT_EQ(e.angle_data_period(), std::chrono::milliseconds(10));
  EXPECT_EQ(e.diagnostics_period(), std::chrono::milliseconds(100));
  EXPECT_EQ(e.angle_data_e2e().data_id, 2576);
  EXPECT_EQ(e.diagnostics_e2e().data_id, 2577);
  // AUTOSAR E2E Profile 11 as the DBC declares it: DataIDMode BOTH, CRC byte 0, counter in the
  // low nibble of byte 1, 8 bytes, MaxDeltaCounter 2.
  const protocol::E2EConfig expected{.data_id = 2576,
                                     .data_id_mode = protocol::E2EDataIdMode::kBoth,
                                     .data_length = 64,
                                     .crc_offset = 0,
                                     .counter_offset = 8,
                                     .max_delta_counter = 2};
  EXPECT_EQ(e.angle_data_e2e(), expected);
  EXPECT_EQ(e.angle_sna_raw(), 65535u);
}

TEST(CyclicFrames, ConfigurationOverridesTheCycleTimes) {
  CyclicFrameOptions o;
  o.angle_data_cycle = std::chrono::milliseconds(1);
  o.diagnostics_cycle = std::chrono::milliseconds(20);
  CyclicFrameEncoder e = test::project_encoder(o);
  EXPECT_EQ(e.angle_data_period(), std::chrono::milliseconds(1));
  EXPECT_EQ(e.diagnostics_period(), std::chrono::milliseconds(20));
}

TEST(CyclicFrames, AngleDataDecodesToTheValuesWritten) {
  CyclicFrameEncoder e = test::project_encoder();
  AngleDataValues v;
  v.status = AngleStatus::kDegraded;
  v.security_disabled = true;
  v.angle_valid = true;
  v.angle_deg = 123.456;
  v.turns = -17;
  v.velocity_dps = -1234.5;
  protocol::CanFrame f;
  e.encode(v, f);
  const auto& c = e.angle_data_codec();
  EXPECT_EQ(f.id, 0x190u);
  EXPECT_EQ(f.len, 8);
  EXPECT_FALSE(f.fd);
  EXPECT_EQ(decoded_raw(c, f, "Status"), 3u);
  EXPECT_EQ(decoded_raw(c, f, "SecurityDisabled"), 1u);
  EXPECT_NEAR(decoded(c, f, "Angle"), 123.46, 1e-9);  // 0.01° steps, rounded to nearest
  EXPECT_EQ(decoded(c, f, "Turns"), -17.0);
  EXPECT_EQ(decoded(c, f, "Velocity"), -1234.5);
  EXPECT_EQ(decoded_raw(c, f, "AliveCounter"), 0u);
}

TEST(CyclicFrames, InvalidAngleIsSnaAndRoundingTo360IsZeroOfTheNextTurn) {
  CyclicFrameEncoder e = test::project_encoder();
  const auto& c = e.angle_data_codec();
  protocol::CanFrame f;
  AngleDataValues v;
  v.angle_valid = false;
  v.angle_deg = 42.0;
  e.encode(v, f);
  EXPECT_EQ(decoded_raw(c, f, "Angle"), 65535u);
  v.angle_valid = true;
  v.angle_deg = 359.996;
  v.turns = 4;
  e.encode(v, f);
  EXPECT_EQ(decoded_raw(c, f, "Angle"), 0u);
  EXPECT_EQ(decoded(c, f, "Turns"), 5.0) << "360·Turns + Angle must stay the position";
  v.turns = -1;
  e.encode(v, f);
  EXPECT_EQ(decoded(c, f, "Turns"), 0.0);
  v.angle_deg = 359.994;
  v.turns = 4;
  e.encode(v, f);
  EXPECT_NEAR(decoded(c, f, "Angle"), 359.99, 1e-9);
  EXPECT_EQ(decoded(c, f, "Turns"), 4.0);
}

TEST(CyclicFrames, OutOfRangeValuesAreClampedAndCounted) {
  CyclicFrameEncoder e = test::project_encoder();
  const auto& c = e.angle_data_codec();
  protocol::CanFrame f;
  AngleDataValues v;
  v.angle_valid = true;
  v.turns = 100000;
  v.velocity_dps = -1e9;
  e.encode(v, f);
  EXPECT_EQ(decoded(c, f, "Turns"), 8191.0);
  EXPECT_EQ(decoded(c, f, "Velocity"), -65535.0);
  EXPECT_EQ(e.counters().clamped, 2u);
  EXPECT_EQ(e.counters().encode_errors, 0u);
}

TEST(CyclicFrames, DiagnosticsDecodeToTheValuesWritten) {
  namespace h = calib::health;
  CyclicFrameEncoder e = test::project_encoder();
  const auto& c = e.diagnostics_codec();
  DiagnosticsValues v;
  v.health = h::kRadiusOutOfRange | h::kHallMismatch | h::kSignalStuck;
  v.sensor_stale = true;
  v.tx_overflow = true;
  v.can_state = can::CanErrorState::kErrorPassive;
  v.radius_percent = 97.35;
  v.offset_drift_sin_mv = -12.3;
  v.offset_drift_cos_mv = 4.5;
  protocol::CanFrame f;
  e.encode(v, f);
  EXPECT_EQ(f.id, 0x191u);
  EXPECT_EQ(decoded_raw(c, f, "RadiusOutOfRange"), 1u);
  EXPECT_EQ(decoded_raw(c, f, "OffsetDrift"), 0u);
  EXPECT_EQ(decoded_raw(c, f, "HallMismatch"), 1u);
  EXPECT_EQ(decoded_raw(c, f, "Saturated"), 0u);
  EXPECT_EQ(decoded_raw(c, f, "SensorStale"), 1u);
  EXPECT_EQ(decoded_raw(c, f, "CalibrationInvalid"), 0u);
  EXPECT_EQ(decoded_raw(c, f, "TxOverflow"), 1u);
  EXPECT_EQ(decoded_raw(c, f, "DiagnosticBand"), 0u);
  EXPECT_EQ(decoded_raw(c, f, "SignalStuck"), 1u);
  EXPECT_EQ(decoded_raw(c, f, "CanErrorState"), 2u);
  EXPECT_NEAR(decoded(c, f, "Radius"), 97.4, 1e-9);  // 0.2 % steps: 97.35 → 97.4
  EXPECT_NEAR(decoded(c, f, "OffsetDriftSin"), -12.3, 1e-9);
  EXPECT_NEAR(decoded(c, f, "OffsetDriftCos"), 4.5, 1e-9);
}

TEST(CyclicFrames, AliveCounterAndCrcPassTheReceiverCheck) {
  CyclicFrameEncoder e = test::project_encoder();
  protocol::E2EChecker checker(e.angle_data_e2e());
  protocol::CanFrame f;
  AngleDataValues v;
  v.angle_valid = true;
  for (int i = 0; i < 40; ++i) {
    v.angle_deg = i * 7.0;
    const std::uint8_t alive = e.encode(v, f);
    EXPECT_EQ(alive, i % 15);
    const auto r = checker.check(f.payload());
    EXPECT_EQ(r.status, protocol::E2EStatus::kOk) << "frame " << i;  // the first too (14 → 0)
  }
  // A corrupted byte is caught by the receiver.
  f.data[3] ^= 0x01;
  EXPECT_EQ(checker.check(f.payload()).error, protocol::E2EErrc::kWrongCrc);
  // The Diagnostics data id differs: an AngleData checker refuses a Diagnostics frame.
  DiagnosticsValues d;
  protocol::CanFrame g;
  e.encode(d, g);
  protocol::E2EChecker angle_checker(e.angle_data_e2e());
  EXPECT_EQ(angle_checker.check(g.payload()).error, protocol::E2EErrc::kWrongCrc);
  protocol::E2EChecker diag_checker(e.diagnostics_e2e());
  EXPECT_EQ(diag_checker.check(g.payload()).status, protocol::E2EStatus::kOk);
}

TEST(CyclicFrames, CanFdFramesWhenConfigured) {
  CyclicFrameOptions o;
  o.fd = true;
  o.brs = true;
  CyclicFrameEncoder e = test::project_encoder(o);
  protocol::CanFrame f;
  e.encode(AngleDataValues{}, f);
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.fd_flags, protocol::kFdFlagBrs);
  EXPECT_EQ(f.len, 8);
}

// ---- start-up refusals -------------------------------------------------------------------

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << from << "' not in the DBC";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

/// The error of binding `text` (tolerant parse: the binder must catch it by itself).
std::string bind_error(const std::string& text, CyclicFrameOptions o = {}) {
  auto e = CyclicFrameEncoder::create(test::parse_dbc(text, protocol::dbc::Mode::kTolerant), o);
  if (e) return "(bound without error)";
  return e.error();
}

/// The error must contain each of `parts`, in this order.
void expect_error(const std::string& text, std::initializer_list<std::string_view> parts,
                  CyclicFrameOptions o = {}) {
  const std::string error = bind_error(text, o);
  std::size_t at = 0;
  for (const std::string_view part : parts) {
    const std::size_t found = error.find(part, at);
    EXPECT_NE(found, std::string::npos) << "error: " << error << "\nexpected: " << part;
    if (found == std::string::npos) return;
    at = found + part.size();
  }
}

TEST(CyclicFrames, NibbleModeWritesTheDataIdNibble) {
  // DataIDMode NIBBLE from the DBC: Velocity gives up 4 bits for a DataIdNibble signal.
  std::string text = test::project_dbc_text();
  text = replace(text, " SG_ Velocity : 46|18@1- (0.5,0) [-65535|65535] \"deg/s\" Tester\n",
                 " SG_ Velocity : 46|14@1- (0.5,0) [-4096|4095.5] \"deg/s\" Tester\n"
                 " SG_ DataIdNibble : 60|4@1+ (1,0) [0|15] \"\" Tester\n");
  text = replace(text, "BA_ \"E2EDataIdMode\" BO_ 400 0;", "BA_ \"E2EDataIdMode\" BO_ 400 1;");
  const auto db = test::parse_dbc(text);
  auto e = CyclicFrameEncoder::create(db, {});
  ASSERT_TRUE(e) << e.error();
  EXPECT_EQ(e->angle_data_e2e().data_id_mode, protocol::E2EDataIdMode::kNibble);
  EXPECT_EQ(e->angle_data_e2e().data_id_nibble_offset, 60);
  protocol::E2EChecker checker(e->angle_data_e2e());
  protocol::CanFrame f;
  AngleDataValues v;
  v.angle_valid = true;
  v.velocity_dps = -100.0;
  for (int i = 0; i < 20; ++i) {
    e->encode(v, f);
    EXPECT_EQ(f.data[7] >> 4, 0x0A) << "frame " << i;  // high nibble of data id 0x0A10
    EXPECT_EQ(checker.check(f.payload()).status, protocol::E2EStatus::kOk) << "frame " << i;
    EXPECT_NEAR(decoded(e->angle_data_codec(), f, "Velocity"), -100.0, 1e-9);
  }
  // A data ID above 0x0FFF cannot be sent in NIBBLE mode.
  text = replace(text, "BA_ \"E2EDataId\" BO_ 400 2576;", "BA_ \"E2EDataId\" BO_ 400 4096;");
  expect_error(text, {"message 'AngleData': E2E P11: DataIDMode NIBBLE needs a data ID"});
  // NIBBLE mode needs the DataIdNibble signal.
  expect_error(replace(test::project_dbc_text(), "BA_ \"E2EDataIdMode\" BO_ 400 0;",
                       "BA_ \"E2EDataIdMode\" BO_ 400 1;"),
               {"message 'AngleData' has no signal 'DataIdNibble'"});
}

TEST(CyclicFrameRefusals, MissingMessage) {
  const std::string text =
      replace(test::project_dbc_text(), "BO_ 401 Diagnostics: 8", "BO_ 401 Diagnostix: 8");
  expect_error(text, {"no message 'Diagnostics'"});
}

TEST(CyclicFrameRefusals, MissingSignal) {
  const std::string text = replace(test::project_dbc_text(), " SG_ Velocity :", " SG_ Speed :");
  expect_error(text, {"message 'AngleData' has no signal 'Velocity'"});
}

TEST(CyclicFrameRefusals, MessageTooLongForClassicCan) {
  const std::string text =
      replace(test::project_dbc_text(), "BO_ 400 AngleData: 8", "BO_ 400 AngleData: 12");
  expect_error(text, {"message 'AngleData' is 12 bytes long"});
}

TEST(CyclicFrameRefusals, SignalOutsideAShortMessage) {
  const std::string text =
      replace(test::project_dbc_text(), "BO_ 400 AngleData: 8", "BO_ 400 AngleData: 6");
  expect_error(text, {"message 'AngleData', signal 'Velocity'", "beyond the 6 bytes"});
}

TEST(CyclicFrameRefusals, SignalTooNarrowForItsRange) {
  // 10 bits cannot hold the declared ±8191.
  const std::string text =
      replace(test::project_dbc_text(), "SG_ Turns : 32|14@1- (1,0) [-8191|8191]",
              "SG_ Turns : 32|10@1- (1,0) [-8191|8191]");
  expect_error(text, {"signal 'Turns': its range [-8191, 8191] does not fit its 10 bits"});
}

TEST(CyclicFrameRefusals, SignalTooNarrowForWhatTheGatewaySends) {
  // An unsigned Turns cannot hold negative turns; a 0.1 deg Angle only up to 25.5 deg.
  expect_error(replace(test::project_dbc_text(), "SG_ Turns : 32|14@1- (1,0) [-8191|8191]",
                       "SG_ Turns : 32|14@1+ (1,0) [0|16383]"),
               {"signal 'Turns': too narrow"});
  expect_error(replace(test::project_dbc_text(), "SG_ Angle : 16|16@1+ (0.01,0) [0|359.99]",
                       "SG_ Angle : 16|8@1+ (0.1,0) [0|25.5]"),
               {"signal 'Angle': too narrow"});
  expect_error(replace(test::project_dbc_text(), "SG_ Status : 12|3@1+", "SG_ Status : 12|2@1+"),
               {"signal 'Status'"});
}

TEST(CyclicFrameRefusals, OverlappingSignals) {
  const std::string text =
      replace(test::project_dbc_text(), "SG_ Status : 12|3@1+", "SG_ Status : 10|3@1+");
  expect_error(text, {"signals 'AliveCounter' and 'Status' overlap (bit 11)"});
}

TEST(CyclicFrameRefusals, CrcMustBeOneByteAndCounterOneNibble) {
  expect_error(replace(test::project_dbc_text(),
                       "SG_ Crc : 0|8@1+ (1,0) [0|255] \"\" Tester\n SG_ AliveCounter : 8|4@1+ "
                       "(1,0) [0|14] \"\" Tester\n SG_ Status",
                       "SG_ Crc : 0|7@1+ (1,0) [0|127] \"\" Tester\n SG_ AliveCounter : 8|4@1+ "
                       "(1,0) [0|14] \"\" Tester\n SG_ Status"),
               {"message 'AngleData': signal 'Crc' must be one whole byte"});
  expect_error(replace(test::project_dbc_text(),
                       "SG_ AliveCounter : 8|4@1+ (1,0) [0|14] \"\" Tester\n SG_ Status",
                       "SG_ AliveCounter : 9|4@1+ (1,0) [0|14] \"\" Tester\n SG_ Status"),
               {"signal 'AliveCounter' must be one nibble"});
}

TEST(CyclicFrameRefusals, ValueTableMustAgree) {
  const std::string text =
      replace(test::project_dbc_text(), "3 \"DEGRADED\" 4 \"FAULT\"", "3 \"FAULT\" 4 \"DEGRADED\"");
  expect_error(text, {"signal 'Status': value table must map \"DEGRADED\" to 3"});
}

TEST(CyclicFrameRefusals, CycleTimeFromDbcOrConfiguration) {
  const std::string text =
      replace(test::project_dbc_text(), "BA_ \"GenMsgCycleTime\" BO_ 401 100;\n", "");
  expect_error(text,
               {"message 'Diagnostics' has no GenMsgCycleTime", "frames.diagnostics_cycle_ms"});
  CyclicFrameOptions o;
  o.diagnostics_cycle = std::chrono::milliseconds(50);
  EXPECT_EQ(bind_error(text, o), "(bound without error)");
}

TEST(CyclicFrameRefusals, DataIdMustBeDefined) {
  std::string text = replace(test::project_dbc_text(), "BA_ \"E2EDataId\" BO_ 400 2576;\n", "");
  text = replace(text, "BA_DEF_DEF_ \"E2EDataId\" 0;\n", "");
  text = replace(text, "BA_DEF_ BO_ \"E2EDataId\" INT 0 65535;\n", "");
  text = replace(text, "BA_ \"E2EDataId\" BO_ 401 2577;\n", "");
  expect_error(text, {"message 'AngleData' has no E2EDataId"});
}

TEST(CyclicFrameRefusals, MessagesMustBeE2EP11Protected) {
  expect_error(replace(test::project_dbc_text(), "BA_ \"E2EProfile\" BO_ 401 1;\n", ""),
               {"message 'Diagnostics' is not E2E protected", "E2EProfile \"P11\""});
  expect_error(replace(test::project_dbc_text(), "BA_ \"E2EMaxDeltaCounter\" BO_ 400 2;",
                       "BA_ \"E2EMaxDeltaCounter\" BO_ 400 15;"),
               {"message 'AngleData': E2EMaxDeltaCounter 15 is outside 1..14"});
}

}  // namespace
}  // namespace agw::gateway::pipeline
