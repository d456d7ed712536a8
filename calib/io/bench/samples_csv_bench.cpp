// Reading the samples CSV: std::from_chars over the file in memory vs the naive baseline of an
// istringstream with getline + std::stod per field, on the same 100 000 simulated rows (with
// truth columns, as `angle-calib simulate` writes them).
#include <benchmark/benchmark.h>

#include <sstream>
#include <string>

#include "calib/io/samples_csv.hpp"
#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

#include "common/text_file.hpp"

namespace {

using namespace agw::calib;

const std::string& csv_text() {
  static const std::string text = [] {
    auto sc = *sim::named_scenario("app-note-eval");
    sc.motion.segments = {sim::ConstantSpeed{10.0, 360.0}};  // 100 000 rows
    std::vector<sim::Truth> truth;
    const auto samples = *sim::simulate(sc, &truth);
    const auto path = std::filesystem::temp_directory_path() / "agw-io-bench.csv";
    auto w = *io::SamplesCsvWriter::create(path, {false, {"shaft_deg", "field_deg"}});
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const double extra[] = {truth[i].shaft_deg, truth[i].field_deg};
      w.write(samples[i], extra);
    }
    (void)w.commit();
    std::string t = *agw::common::read_text_file(path);
    std::filesystem::remove(path);
    return t;
  }();
  return text;
}

void BM_ParseSamplesCsv(benchmark::State& state) {
  const std::string& text = csv_text();
  for (auto _ : state) {
    auto table = io::parse_samples_csv(text, "bench.csv");
    benchmark::DoNotOptimize(table);
  }
  state.SetItemsProcessed(state.iterations() * 100000);
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}

void BM_Baseline_IstreamStod(benchmark::State& state) {
  const std::string& text = csv_text();
  for (auto _ : state) {
    std::istringstream in(text);
    std::string line, field;
    std::getline(in, line);  // header
    std::vector<Sample> samples;
    while (std::getline(in, line)) {
      std::istringstream row(line);
      double v[9];
      for (double& x : v) {
        std::getline(row, field, ',');
        x = std::stod(field);
      }
      Sample s;
      s.t_s = v[0];
      s.sin_p = v[1];
      s.sin_n = v[2];
      s.cos_p = v[3];
      s.cos_n = v[4];
      s.q0 = v[5] != 0;
      s.q1 = v[6] != 0;
      samples.push_back(s);
    }
    benchmark::DoNotOptimize(samples);
  }
  state.SetItemsProcessed(state.iterations() * 100000);
}

}  // namespace

BENCHMARK(BM_ParseSamplesCsv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_IstreamStod)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
