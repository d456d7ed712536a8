// ANGLES.csv: the header of the contract, exact round trip, refusals.
#include "calib/io/angles_csv.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "common/tests/temp_dir.hpp"
#include "common/text_file.hpp"

namespace agw::calib::io {
namespace {

using common::test::TempDir;

TEST(AnglesCsv, HeaderIsTheContractAndRowsRoundTrip) {
  TempDir dir;
  auto w = AnglesCsvWriter::create(dir / "a.csv");
  ASSERT_TRUE(w);
  std::vector<calib::AngleOutput> rows;
  for (int i = 0; i < 1000; ++i) {
    calib::AngleOutput o;
    o.t_s = i * 1e-4;
    o.angle_deg = std::fmod(i * 0.7313, 360.0);
    o.position_deg = -400.0 + i * 0.7313;
    o.turns = static_cast<std::int32_t>(std::floor(o.position_deg / 360.0));
    o.velocity_dps = 7313.0 + 1.0 / (i + 3);
    o.radius = 1.0 + 1e-3 / (i + 1);
    o.flags = static_cast<std::uint32_t>(i % 128);
    rows.push_back(o);
    w->write(o);
  }
  ASSERT_TRUE(w->commit());
  const auto text = common::read_text_file(dir / "a.csv");
  ASSERT_TRUE(text);
  EXPECT_TRUE(text->starts_with("t_s,angle_deg,position_deg,turns,velocity_dps,radius,flags\n"));
  const auto back = read_angles_csv(dir / "a.csv");
  ASSERT_TRUE(back) << back.error().to_string();
  ASSERT_EQ(back->size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ((*back)[i].t_s, rows[i].t_s);
    ASSERT_EQ((*back)[i].angle_deg, rows[i].angle_deg);
    ASSERT_EQ((*back)[i].position_deg, rows[i].position_deg);
    ASSERT_EQ((*back)[i].turns, rows[i].turns);
    ASSERT_EQ((*back)[i].velocity_dps, rows[i].velocity_dps);
    ASSERT_EQ((*back)[i].radius, rows[i].radius);
    ASSERT_EQ((*back)[i].flags, rows[i].flags);
  }
}

TEST(AnglesCsv, RefusesBadRows) {
  TempDir dir;
  const std::string h = "t_s,angle_deg,position_deg,turns,velocity_dps,radius,flags\n";
  const std::pair<std::string, IoErrc> cases[] = {
      {"", IoErrc::kEmptyFile},
      {h, IoErrc::kEmptyFile},
      {"t_s,angle_deg\n0,1\n", IoErrc::kMissingColumn},
      {h + "0,1,2,0.5,4,5,0\n", IoErrc::kNotANumber},
      {h + "0,1,2,0,4,5,-1\n", IoErrc::kOutOfRange},
      {h + "0,nan,2,0,4,5,0\n", IoErrc::kNotFinite},
      {h + "1,1,2,0,4,5,0\n1,1,2,0,4,5,0\n", IoErrc::kTimeNotIncreasing},
      {h + "1,1,2,0,4,5\n", IoErrc::kFieldCount},
  };
  for (const auto& [text, code] : cases) {
    const auto r = read_angles_csv(dir.write("a.csv", text));
    ASSERT_FALSE(r) << text;
    EXPECT_EQ(r.error().code, make_error_code(code)) << text << " → " << r.error().to_string();
  }
}

}  // namespace
}  // namespace agw::calib::io
