// Conformance with cantools: our decode of every frame in ${AGW_SHARED_DIR}/dbc-corpus/
// cantools-expected/*.json equals cantools' — the same signals, integer results exactly, other
// results within 1e-9 relative, non-finite floats alike, and the same frames refused.
//
// cantools refuses a frame when a multiplexor value selects no signal *and* is not named in the
// switch's VAL_ table (a named value is a valid empty branch for cantools). Our decode reports
// such values in DecodedFrame::unused_mux_values; the test applies cantools' rule to them.
// cantools also refuses a frame whose decoded signals of one byte order share bits (its bitstruct
// format cannot be unpacked: issue_63.dbc); we decode each of them from its own bits, and the
// test applies that rule too and counts those frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "protocol/codec.hpp"
#include "protocol/dbc/parser.hpp"
#include "protocol/tests/shared_corpus.hpp"

namespace agw::protocol {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kCorpus = fs::path(AGW_SHARED_DIR) / "dbc-corpus";

std::vector<std::uint8_t> from_hex(const std::string& hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  return out;
}

bool cantools_refuses(const MessageCodec& codec, const DecodedFrame& frame) {
  for (const UnusedMuxValue& u : frame.unused_mux_values)
    if (!codec.choice_text(u.switch_signal, static_cast<std::uint64_t>(u.value))) return true;
  return false;
}

/// Two decoded signals of the same byte order that share a bit.
bool cantools_cannot_unpack(const MessageCodec& codec, const DecodedFrame& frame) {
  for (std::size_t a = 0; a < frame.signals.size(); ++a) {
    const auto bits_a = codec.signal_bits(frame.signals[a].handle);
    for (std::size_t b = a + 1; b < frame.signals.size(); ++b) {
      if (frame.signals[a].signal->byte_order != frame.signals[b].signal->byte_order) continue;
      for (const std::uint32_t bit : codec.signal_bits(frame.signals[b].handle))
        if (std::find(bits_a.begin(), bits_a.end(), bit) != bits_a.end()) return true;
    }
  }
  return false;
}

struct Tally {
  int files = 0;
  int frames = 0;
  int refused = 0;
  int values = 0;
  int shared_bits = 0;  ///< refused by cantools for signals sharing bits, decoded by us
};

void check_file(const fs::path& expected_path, Tally& tally) {
  std::ifstream in(expected_path);
  const json expected = json::parse(in);
  const std::string file = expected.at("file");
  const bool strict = expected.at("strict");
  SCOPED_TRACE(file);

  const auto parsed = dbc::parse_file(kCorpus / "cantools" / file,
                                      strict ? dbc::Mode::kStrict : dbc::Mode::kTolerant);
  if (!parsed.ok()) {
    std::string why;
    for (const auto& d : parsed.diagnostics)
      why += dbc::format(d) + "\n";
    ADD_FAILURE() << file << " does not parse:\n" << why;
    return;
  }
  const DatabaseCodec db = DatabaseCodec::build(*parsed.database);
  ++tally.files;

  for (const json& m : expected.at("messages")) {
    const std::string name = m.at("name");
    SCOPED_TRACE(name);
    const MessageCodec* codec = db.find(m.at("id").get<std::uint32_t>(), m.at("extended"));
    const auto* broken = db.find_broken(m.at("id").get<std::uint32_t>(), m.at("extended"));
    if (!codec && !broken) {
      ADD_FAILURE() << "message " << name << " missing from our model";
      continue;
    }
    for (const json& f : m.at("frames")) {
      ++tally.frames;
      const std::string hex = f.at("data");
      SCOPED_TRACE(hex);
      const auto payload = from_hex(hex);
      const bool they_refuse = f.contains("error");
      if (!codec) {
        EXPECT_TRUE(they_refuse) << "we cannot build the codec: " << to_string(broken->error.code);
        continue;
      }
      const auto decoded = codec->decode(payload);
      const bool we_refuse = !decoded || cantools_refuses(*codec, *decoded);
      if (they_refuse) {
        ++tally.refused;
        if (!we_refuse && cantools_cannot_unpack(*codec, *decoded)) {
          // Every signal of the message is there, each from its own bits.
          EXPECT_EQ(decoded->signals.size(), codec->signal_count());
          ++tally.shared_bits;
          continue;
        }
        EXPECT_TRUE(we_refuse) << "cantools refuses (" << f.at("error").get<std::string>()
                               << "), we decode it";
        continue;
      }
      if (!we_refuse) {
        EXPECT_FALSE(cantools_cannot_unpack(*codec, *decoded)) << "cantools decodes it";
      }
      if (we_refuse) {
        ADD_FAILURE() << "we refuse: "
                      << (decoded ? std::string("mux value without signals")
                                  : codec->describe(decoded.error()));
        continue;
      }
      std::map<std::string, const DecodedSignal*> ours;
      for (const DecodedSignal& s : decoded->signals)
        ours[std::string(display_name(*s.signal))] = &s;  // cantools uses the long names
      std::set<std::string> their_names;
      for (const auto& [sig, value] : f.at("signals").items()) {
        their_names.insert(sig);
        const auto it = ours.find(sig);
        if (it == ours.end()) {
          ADD_FAILURE() << "cantools decodes " << sig << ", we do not";
          continue;
        }
        ++tally.values;
        const double mine = it->second->physical;
        const dbc::Signal& s = *it->second->signal;
        if (value.is_string()) {  // non-finite: 'nan', 'inf', '-inf'
          const std::string v = value;
          if (v == "nan")
            EXPECT_TRUE(std::isnan(mine)) << sig << " = " << mine;
          else
            EXPECT_EQ(mine, v == "-inf" ? -INFINITY : INFINITY) << sig;
          continue;
        }
        const double theirs = value.get<double>();
        const bool integer_result = s.value_type == dbc::ValueType::kInteger &&
                                    s.factor == std::floor(s.factor) &&
                                    s.offset == std::floor(s.offset);
        if (integer_result) {
          // raw · integer factor + integer offset: an integer, exactly (both sides round the
          // same integer to the nearest double).
          EXPECT_EQ(mine, theirs) << sig;
        } else {
          // raw · factor + offset in double on both sides; 1e-9 relative allows for the order
          // of operations (cantools may compute a LinearConversion differently).
          EXPECT_LE(std::abs(mine - theirs), 1e-9 * std::max(std::abs(mine), std::abs(theirs)))
              << sig << ": ours " << mine << ", cantools " << theirs;
        }
      }
      for (const auto& [n, s] : ours)
        EXPECT_TRUE(their_names.contains(n)) << "we decode " << n << ", cantools does not";
    }
  }
}

TEST(CodecCorpus, DecodeEqualsCantools) {
  AGW_SKIP_WITHOUT_SHARED_DIR();
  const fs::path dir = kCorpus / "cantools-expected";
  ASSERT_TRUE(fs::is_directory(dir)) << "the shared DBC corpus is missing: expected " << dir
                                     << " (AGW_SHARED_DIR). This test cannot run without it.";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 80u) << "corpus incomplete in " << dir;
  Tally tally;
  for (const fs::path& p : files)
    check_file(p, tally);
  std::printf(
      "corpus: %d files, %d frames (%d refused by cantools, of which %d for signals sharing "
      "bits, decoded by us), %d signal values compared\n",
      tally.files, tally.frames, tally.refused, tally.shared_bits, tally.values);
  EXPECT_EQ(tally.files, static_cast<int>(files.size()));
  EXPECT_EQ(tally.shared_bits, 20);  // the 20 frames of issue_63.dbc
  EXPECT_GT(tally.values, 10000);    // the corpus holds ~15 500 values: a near-empty run is a bug
}

}  // namespace
}  // namespace agw::protocol
