// decide_status: the priority of the rules in angle_status.hpp, one case per rule and the
// combinations that decide between them.
#include "gateway/pipeline/angle_status.hpp"

#include <gtest/gtest.h>

namespace agw::gateway::pipeline {
namespace {

namespace h = calib::health;

StatusInputs healthy() {
  StatusInputs in;
  in.have_sample = true;
  in.valid = true;
  return in;
}

TEST(AngleStatus, EachRule) {
  EXPECT_EQ(decide_status(healthy()), AngleStatus::kOk);
  StatusInputs in = healthy();
  in.not_calibrated = true;
  EXPECT_EQ(decide_status(in), AngleStatus::kNotCalibrated);
  in = healthy();
  in.calibrating = true;
  EXPECT_EQ(decide_status(in), AngleStatus::kCalibrating);
  in = healthy();
  in.flags = h::kHallMismatch;
  EXPECT_EQ(decide_status(in), AngleStatus::kDegraded);
  in = healthy();
  in.stale = true;
  EXPECT_EQ(decide_status(in), AngleStatus::kFault);
  in = healthy();
  in.valid = false;
  EXPECT_EQ(decide_status(in), AngleStatus::kFault);
  EXPECT_EQ(decide_status(StatusInputs{}), AngleStatus::kFault);  // no sample yet
}

TEST(AngleStatus, Priorities) {
  StatusInputs in = healthy();
  in.not_calibrated = true;
  in.calibrating = true;
  EXPECT_EQ(decide_status(in), AngleStatus::kCalibrating);  // calibrating beats not calibrated
  in.flags = h::kOffsetDrift;
  EXPECT_EQ(decide_status(in), AngleStatus::kDegraded);  // a health flag beats both
  in.stale = true;
  EXPECT_EQ(decide_status(in), AngleStatus::kFault);  // stale beats everything
}

TEST(AngleStatus, EveryHealthFlagButNotCalibratedDegrades) {
  for (std::uint32_t bit : {h::kRadiusOutOfRange, h::kOffsetDrift, h::kHallMismatch, h::kSaturated,
                            h::kDiagnosticBand, h::kSignalStuck}) {
    StatusInputs in = healthy();
    in.flags = bit;
    EXPECT_EQ(decide_status(in), AngleStatus::kDegraded) << bit;
  }
  StatusInputs in = healthy();
  in.flags = h::kNotCalibrated;
  EXPECT_EQ(decide_status(in), AngleStatus::kOk);  // the flag alone: not_calibrated decides
}

TEST(AngleStatus, NamesAreTheDbcValueTable) {
  EXPECT_EQ(to_string(AngleStatus::kOk), "OK");
  EXPECT_EQ(to_string(AngleStatus::kNotCalibrated), "NOT_CALIBRATED");
  EXPECT_EQ(to_string(AngleStatus::kCalibrating), "CALIBRATING");
  EXPECT_EQ(to_string(AngleStatus::kDegraded), "DEGRADED");
  EXPECT_EQ(to_string(AngleStatus::kFault), "FAULT");
}

}  // namespace
}  // namespace agw::gateway::pipeline
