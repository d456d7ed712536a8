// Cost of one simulated sample (the gateway's `sim` source calls next() up to 20 kHz in real
// time). Baseline in the same run: the same four noise draws with <random>
// (std::mt19937_64 + std::normal_distribution), which a naive model would use.
#include <benchmark/benchmark.h>

#include <random>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

namespace {

using agw::calib::Sample;
using namespace agw::calib::sim;

void next_of(benchmark::State& state, const char* name) {
  auto sim = Simulator::create(*named_scenario(name));
  Sample s;
  Truth t;
  for (auto _ : state) {
    sim->next(s, t);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(t);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Next_AppNote(benchmark::State& state) {
  next_of(state, "app-note");
}
void BM_Next_Fast6000rpmCounter(benchmark::State& state) {
  next_of(state, "fast-6000rpm-tmag6181");
}
void BM_Next_Random(benchmark::State& state) {
  next_of(state, "random");
}
void BM_Next_Ideal(benchmark::State& state) {
  next_of(state, "ideal");
}

void BM_Baseline_StdNormalFourDraws(benchmark::State& state) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> normal(0.0, 0.5e-3);
  double v[4];
  for (auto _ : state) {
    for (double& x : v)
      x = normal(rng);
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_OwnNormalFourDraws(benchmark::State& state) {
  RandomStream rng(1);
  double v[4];
  for (auto _ : state) {
    for (double& x : v)
      x = 0.5e-3 * rng.normal();
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK(BM_Next_Ideal);
BENCHMARK(BM_Next_AppNote);
BENCHMARK(BM_Next_Fast6000rpmCounter);
BENCHMARK(BM_Next_Random);
BENCHMARK(BM_Baseline_StdNormalFourDraws);
BENCHMARK(BM_OwnNormalFourDraws);
BENCHMARK_MAIN();
