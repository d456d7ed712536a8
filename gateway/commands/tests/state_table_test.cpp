// Every command in every state, locked and unlocked: the expected Result and next state from the
// table in DESIGN.md; a refused command changes nothing (machine snapshot, engine calls, store
// file, and the sampling side sees no new calibration).
#include <gtest/gtest.h>

#include <array>

#include "gateway/commands/tests/commands_test_support.hpp"

namespace agw::gateway::commands {
namespace {

enum class Column { kIdle, kCollecting, kCollectingMultipoint, kFitting, kFitted, kSaved };
constexpr std::array<const char*, 6> kColumnNames = {
    "Idle", "Collecting", "CollectingMultipoint", "Fitting", "Fitted", "Saved"};
constexpr std::array<CalState, 6> kColumnState = {CalState::kIdle,       CalState::kCollecting,
                                                  CalState::kCollecting, CalState::kFitting,
                                                  CalState::kFitted,     CalState::kSaved};

// Valid arguments; SetDirection flips the direction of every calibration used here (−1).
const std::array<Command, 12> kCommands = {
    StartCalibration{Method::kEllipse, 3, 0},
    Abort{},
    AddPoint{45.0},
    Finish{},
    Save{},
    Load{},
    ResetDefaults{},
    SetZero{0.0},
    SetDirection{Direction::kCcw},
    ReadParameter{0},
    RequestSeed{},
    SendKey{1234},
};
constexpr std::array<const char*, 12> kCommandNames = {
    "Start", "Abort",   "AddPoint",     "Finish",    "Save",        "Load",
    "Reset", "SetZero", "SetDirection", "ReadParam", "RequestSeed", "SendKey"};

struct Cell {
  Result result;
  CalState next;
};
constexpr auto A = Result::kAck;
constexpr auto W = Result::kNackWrongState;
constexpr auto B = Result::kNackBusy;
constexpr auto I = CalState::kIdle;
constexpr auto C = CalState::kCollecting;
constexpr auto F = CalState::kFitting;
constexpr auto D = CalState::kFitted;
constexpr auto S = CalState::kSaved;

// Unlocked. Columns: Idle, Collecting (ellipse), Collecting (multipoint), Fitting, Fitted, Saved.
constexpr Cell kUnlocked[12][6] = {
    /* START     */ {{A, C}, {W, C}, {W, C}, {B, F}, {A, C}, {A, C}},
    /* ABORT     */ {{A, I}, {A, I}, {A, I}, {A, I}, {A, I}, {A, S}},
    /* ADD_POINT */ {{W, I}, {W, C}, {A, C}, {B, F}, {W, D}, {W, S}},
    /* FINISH    */ {{W, I}, {A, F}, {A, F}, {B, F}, {W, D}, {W, S}},
    /* SAVE      */ {{A, S}, {W, C}, {W, C}, {B, F}, {A, S}, {A, S}},
    /* LOAD      */ {{A, S}, {W, C}, {W, C}, {B, F}, {A, S}, {A, S}},
    /* RESET     */ {{A, I}, {W, C}, {W, C}, {B, F}, {A, I}, {A, I}},
    /* SET_ZERO  */ {{A, I}, {W, C}, {W, C}, {B, F}, {A, D}, {A, I}},
    /* SET_DIR   */ {{A, I}, {W, C}, {W, C}, {B, F}, {A, D}, {A, I}},
    /* READ_PAR  */ {{A, I}, {A, C}, {A, C}, {A, F}, {A, D}, {A, S}},
    /* REQ_SEED  */ {{A, I}, {A, C}, {A, C}, {A, F}, {A, D}, {A, S}},
    /* SEND_KEY  */ {{W, I}, {W, C}, {W, C}, {W, F}, {W, D}, {W, S}},
};

/// Commands refused with NACK_LOCKED while not unlocked.
constexpr bool kGuarded[12] = {true, false, true, true,  true,  true,
                               true, true,  true, false, false, false};

struct Param {
  int command;
  Column column;
  bool locked;
};

class StateTable : public test::MachineFixture, public ::testing::WithParamInterface<Param> {};

TEST_P(StateTable, CommandInState) {
  const Param p = GetParam();
  const auto col = static_cast<int>(p.column);
  const Command& command = kCommands[p.command];
  reach(kColumnState[col],
        p.column == Column::kCollectingMultipoint ? Method::kMultipoint : Method::kEllipse);
  if (p.locked) {
    clock_.advance(security::kUnlockTimeout);  // the unlock expires
    ASSERT_EQ(machine_->security_state(), security::SecurityState::kLocked);
  }
  ASSERT_EQ(machine_->state(), kColumnState[col]);
  sample_tick();  // the sampling side is up to date with the calibration in effect

  Cell expected = kUnlocked[p.command][col];
  if (p.locked && kGuarded[p.command]) expected = {Result::kNackLocked, kColumnState[col]};

  const MachineSnapshot before = machine_->snapshot();
  const test::EngineCalls calls_before = engine_.calls;
  const std::string file_before = test::read_bytes((dir_ / "cal.json").string());

  const Response r = send(command);
  EXPECT_EQ(r.command, static_cast<std::uint8_t>(code_of(command)));
  EXPECT_EQ(r.result, expected.result)
      << "got " << to_string(r.result) << ", expected " << to_string(expected.result);
  EXPECT_EQ(machine_->state(), expected.next)
      << "now " << to_string(machine_->state()) << ", expected " << to_string(expected.next);
  EXPECT_EQ(r.cal_state, machine_->state()) << "the response carries the state after it";
  EXPECT_EQ(r.security_state, machine_->security_state());
  EXPECT_EQ(machine_->published_state(), machine_->state());

  if (r.result != Result::kAck) {
    EXPECT_EQ(machine_->snapshot(), before) << "a refused command changed the machine";
    EXPECT_EQ(engine_.calls, calls_before) << "a refused command reached the engine";
    EXPECT_EQ(test::read_bytes((dir_ / "cal.json").string()), file_before);
    EXPECT_EQ(machine_->take_calibration(), nullptr) << "a refused command changed the angle";
  }
  EXPECT_TRUE(jobs_.jobs.size() <= 1u);
}

std::vector<Param> all_cells() {
  std::vector<Param> cells;
  for (int c = 0; c < 12; ++c)
    for (int col = 0; col < 6; ++col)
      for (const bool locked : {false, true})
        cells.push_back({c, static_cast<Column>(col), locked});
  return cells;
}

std::string cell_name(const ::testing::TestParamInfo<Param>& info) {
  return std::string(kCommandNames[info.param.command]) + "_in_" +
         kColumnNames[static_cast<int>(info.param.column)] +
         (info.param.locked ? "_locked" : "_unlocked");
}

void PrintTo(const Param& p, std::ostream* os) {
  *os << cell_name({p, 0});
}

INSTANTIATE_TEST_SUITE_P(EveryCommandEveryState, StateTable, ::testing::ValuesIn(all_cells()),
                         cell_name);

}  // namespace
}  // namespace agw::gateway::commands
