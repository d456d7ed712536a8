// Sampling-thread cost of the calibration hand-over: TripleBuffer (take + observe per sample, as
// CommandStateMachine does) against a naive baseline that copies the calibration under a mutex
// every sample. Single-threaded here: the uncontended cost per sample.
#include <benchmark/benchmark.h>

#include <memory>
#include <mutex>

#include "calib/types.hpp"
#include "gateway/commands/calibration_engine.hpp"
#include "gateway/commands/triple_buffer.hpp"

namespace {

using agw::gateway::commands::SampleObservation;
using agw::gateway::commands::TripleBuffer;

struct Published {
  agw::calib::Calibration calibration{};
  std::uint64_t sequence = 0;
};

void BM_TripleBufferPerSample(benchmark::State& state) {
  auto to_sampling = std::make_unique<TripleBuffer<Published>>();
  auto from_sampling = std::make_unique<TripleBuffer<SampleObservation>>();
  double angle = 0.0;
  for (auto _ : state) {
    if (to_sampling->refresh()) benchmark::DoNotOptimize(&to_sampling->front());
    SampleObservation& o = from_sampling->back();
    o.angle_deg = angle;
    o.valid = true;
    from_sampling->publish();
    angle += 0.01;
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_TripleBufferPerSample);

void BM_MutexCopyPerSampleBaseline(benchmark::State& state) {
  std::mutex mutex;
  auto shared = std::make_unique<agw::calib::Calibration>();
  auto local = std::make_unique<agw::calib::Calibration>();
  SampleObservation observation;
  double angle = 0.0;
  for (auto _ : state) {
    {
      std::lock_guard lock(mutex);
      *local = *shared;
      observation.angle_deg = angle;
    }
    benchmark::DoNotOptimize(local.get());
    angle += 0.01;
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_MutexCopyPerSampleBaseline);

}  // namespace

BENCHMARK_MAIN();
