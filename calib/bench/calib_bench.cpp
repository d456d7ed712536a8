// agw_calib_bench — Google Benchmarks of agw_calib against their speed targets, each next to a
// naive baseline in the same run:
//   per-sample run-time path, 8 harmonics   (target ≤ 50 ns)  vs  libm atan2 + sin/cos per order
//   ellipse fit of 20 000 samples           (target ≤ 2 ms)   vs  design matrix + 6×6 eigen
//   harmonic fit of 20 000 samples, 8 orders (target ≤ 5 ms)  vs  design matrix + libm + QR
//   self-calibration with the motion model, 20 000 samples of a ramp + ripple drive (target
//   ≤ 10 ms), beside the harmonic fit with the constant-speed model (θ0 + ω·t, no tones)
// Run: agw_calib_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "calib/angle_processor.hpp"
#include "calib/bench/accuracy.hpp"
#include "calib/calibrate.hpp"
#include "calib/ellipse_fit.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/harmonic_fit.hpp"

namespace {

using namespace agw::calib;

constexpr std::size_t kFitSamples = 20000;

struct Data {
  std::vector<Sample> fit;    // 20 000 samples of the app-note calibration run (2 turns)
  std::vector<Sample> drive;  // 20 000 samples of drive-ramp-ripple (4 turns, ramp + ripple)
  std::vector<Sample> eval;   // reversing sweeps, for the per-sample path
  Calibration harmonic;       // ellipse + 8 harmonics
  Calibration table;          // ellipse + 36-point table
};

const Data& data() {
  static const Data d = [] {
    Data x;
    const bench::Record cal = bench::simulate_named("app-note");
    x.fit.assign(cal.samples.begin(), cal.samples.begin() + kFitSamples);
    const bench::Record drive = bench::simulate_named("drive-ramp-ripple");
    x.drive.assign(drive.samples.begin(), drive.samples.begin() + kFitSamples);
    x.eval = bench::simulate_named("app-note-eval").samples;
    CalibrationRequest req;
    req.mechanical = MechanicalCorrection::kHarmonic;
    x.harmonic = calibrate(cal.samples, req)->calibration;
    req.mechanical = MechanicalCorrection::kTable;
    x.table = calibrate(cal.samples, req)->calibration;
    return x;
  }();
  return d;
}

// ---- per-sample path ---------------------------------------------------------------------

template <bool kReference>
void process_loop(benchmark::State& state, const Calibration& cal) {
  const auto& s = data().eval;
  AngleProcessor p(cal);
  std::size_t i = 0;
  for (auto _ : state) {
    AngleOutput o = kReference ? p.process_reference(s[i]) : p.process(s[i]);
    benchmark::DoNotOptimize(o);
    if (++i == s.size()) {
      i = 0;
      state.PauseTiming();
      p.reset();  // the record restarts at t = 0
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ProcessSample_8Harmonics(benchmark::State& st) {
  process_loop<false>(st, data().harmonic);
}
void BM_ProcessSample_8Harmonics_NaiveLibm(benchmark::State& st) {
  process_loop<true>(st, data().harmonic);
}
void BM_ProcessSample_Table36(benchmark::State& st) {
  process_loop<false>(st, data().table);
}
BENCHMARK(BM_ProcessSample_8Harmonics);
BENCHMARK(BM_ProcessSample_8Harmonics_NaiveLibm);
BENCHMARK(BM_ProcessSample_Table36);

// ---- ellipse fit ---------------------------------------------------------------------------

void BM_EllipseFit_20k(benchmark::State& state) {
  const auto& s = data().fit;
  for (auto _ : state) {
    auto r = EllipseFit().fit(s);
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_EllipseFit_20k)->Unit(benchmark::kMicrosecond);

// Naive baseline: Fitzgibbon's original formulation on raw data — an n×6 design matrix,
// S = DᵀD, eigenvectors of S⁻¹C (6×6, dynamic), then libm atan2 for the coverage.
double naive_ellipse_fit(const std::vector<Sample>& s) {
  const Eigen::Index n = static_cast<Eigen::Index>(s.size());
  Eigen::MatrixXd d(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = s[static_cast<std::size_t>(i)].sin_diff();
    const double y = s[static_cast<std::size_t>(i)].cos_diff();
    d.row(i) << x * x, x * y, y * y, x, y, 1.0;
  }
  const Eigen::MatrixXd S = d.transpose() * d;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(6, 6);
  C(0, 2) = C(2, 0) = 2.0;
  C(1, 1) = -1.0;
  const Eigen::EigenSolver<Eigen::MatrixXd> es(S.inverse() * C);
  Eigen::VectorXd a = es.eigenvectors().col(0).real();
  for (int i = 0; i < 6; ++i) {
    const Eigen::VectorXd v = es.eigenvectors().col(i).real();
    if (es.eigenvalues()(i).real() > 0 && 4 * v(0) * v(2) - v(1) * v(1) > 0) a = v;
  }
  const double det = 4 * a(0) * a(2) - a(1) * a(1);
  const double x0 = (a(1) * a(4) - 2 * a(2) * a(3)) / det;
  const double y0 = (a(1) * a(3) - 2 * a(0) * a(4)) / det;
  double cov = 0.0;
  for (const Sample& p : s)
    cov += std::atan2(p.cos_diff() - y0, p.sin_diff() - x0);
  return x0 + y0 + cov;
}

void BM_EllipseFit_20k_Naive(benchmark::State& state) {
  const auto& s = data().fit;
  for (auto _ : state)
    benchmark::DoNotOptimize(naive_ellipse_fit(s));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_EllipseFit_20k_Naive)->Unit(benchmark::kMicrosecond);

// ---- harmonic fit --------------------------------------------------------------------------

// Today's fit: θ0 + ω·t + harmonics (MotionModelOptions::constant_speed()), on the app-note
// record (2 turns at constant speed).
void BM_HarmonicFit_20k_8Orders(benchmark::State& state) {
  const auto& s = data().fit;
  const ElectricalParams e = data().harmonic.electrical;
  HarmonicFitOptions o;
  o.motion = MotionModelOptions::constant_speed();
  for (auto _ : state) {
    auto r = HarmonicFit(o).fit(s, e, AngleReference::constant_speed());
    if (!r) state.SkipWithError("the fit was refused");
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_HarmonicFit_20k_8Orders)->Unit(benchmark::kMicrosecond);

// The motion model on a drive that needs it: trend + one ripple tone found and refined.
void BM_SelfCalibration_20k_RampRipple(benchmark::State& state) {
  const auto& s = data().drive;
  const ElectricalParams e = data().harmonic.electrical;
  for (auto _ : state) {
    auto r = HarmonicFit().fit(s, e, AngleReference::constant_speed());
    if (!r || r->quality.motion.tone_count == 0) state.SkipWithError("the fit found no ripple");
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_SelfCalibration_20k_RampRipple)->Unit(benchmark::kMicrosecond);

// Naive baseline: the measured angles into a vector (libm atan2), an n×18 design matrix with
// one std::cos/std::sin per order and sample, Householder QR.
double naive_harmonic_fit(const std::vector<Sample>& s, const ElectricalParams& e) {
  const std::size_t n = s.size();
  std::vector<double> theta(n);
  const ElectricalCorrection corr(e);
  double prev = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const CorrectedPoint p = corr.apply(s[i]);
    double h = 0.5 * std::atan2(p.s, p.c) * 57.29577951308232;
    if (h < 0) h += 180.0;
    const double t =
        i == 0 ? h + 180.0 * (s[i].q0 ? 1 : 0) : h + 180.0 * std::round((prev - h) / 180.0);
    theta[i] = prev = t;
  }
  Eigen::MatrixXd a(static_cast<Eigen::Index>(n), 18);
  Eigen::VectorXd b(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    a(r, 0) = 1.0;
    a(r, 1) = s[i].t_s;
    for (int k = 1; k <= 8; ++k) {
      a(r, 2 * k) = std::cos(k * theta[i] * 0.017453292519943295);
      a(r, 2 * k + 1) = std::sin(k * theta[i] * 0.017453292519943295);
    }
    b(r) = theta[i];
  }
  const Eigen::VectorXd x = a.householderQr().solve(b);
  return x.sum();
}

void BM_HarmonicFit_20k_8Orders_Naive(benchmark::State& state) {
  const auto& s = data().fit;
  const ElectricalParams e = data().harmonic.electrical;
  for (auto _ : state)
    benchmark::DoNotOptimize(naive_harmonic_fit(s, e));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.size()));
}
BENCHMARK(BM_HarmonicFit_20k_8Orders_Naive)->Unit(benchmark::kMicrosecond);

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return "unknown";
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("cpu_model", cpu_model());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  (void)data();  // simulate and calibrate before timing
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
