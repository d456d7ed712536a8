// calib/src/ripple_search.hpp — INTERNAL to agw_calib: speed-ripple tones in the residual of the
// self-calibration fit. The residual is averaged into kBins time bins (fixed storage); the
// periodogram is a real FFT (kissfft, caller-provided memory: no allocation) zero-padded ×2;
// tones are taken one at a time (strongest admissible peak, Gauss–Newton on its frequency,
// subtracted, again — so that the side lobes of a strong tone are not taken for tones), then
// refined jointly.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "calib/motion_model.hpp"

struct kiss_fftr_state;

namespace agw::calib::detail {

/// kissfft's tables for the padded real FFT, in memory of its own (no allocation); one per fit
/// (the FFT uses the state as scratch, so it is not shared between threads).
class FftWorkspace {
 public:
  static constexpr std::size_t kSize = 4096;  ///< 2 × BinnedResidual::kBins
  FftWorkspace() noexcept;
  FftWorkspace(const FftWorkspace&) = delete;
  FftWorkspace& operator=(const FftWorkspace&) = delete;
  /// |X_k|, k = 0..kSize/2, of `in` (kSize values); false if the tables could not be set up.
  bool magnitudes(const float* in, double* out) noexcept;

 private:
  alignas(16) unsigned char mem_[16 * 1024 + 16 * kSize]{};
  kiss_fftr_state* cfg_ = nullptr;
  alignas(16) float cpx_[2 * (kSize / 2 + 1)]{};
};

/// The residual averaged over equal time bins of the record.
class BinnedResidual {
 public:
  static constexpr std::size_t kBins = 2048;

  void reset(double t0_s, double t1_s, double t_mid_s) noexcept;
  void add(double t_s, double r_deg) noexcept {
    double x = (t_s - t0_) * inv_dt_;
    auto b = static_cast<std::size_t>(x < 0.0 ? 0.0 : x);
    if (b >= kBins) b = kBins - 1;
    sum_[b] += r_deg;
    t_sum_[b] += t_s - t_mid_;
    ++n_[b];
  }
  /// Bin means (call once after the last add()).
  void finish() noexcept;

  [[nodiscard]] std::size_t occupied() const noexcept { return occupied_; }
  [[nodiscard]] double duration_s() const noexcept { return duration_; }
  /// Mean residual, mean time (relative to t_mid) and sample count of bin b.
  [[nodiscard]] double r(std::size_t b) const noexcept { return sum_[b]; }
  [[nodiscard]] double t(std::size_t b) const noexcept { return t_sum_[b]; }
  [[nodiscard]] std::uint32_t n(std::size_t b) const noexcept { return n_[b]; }
  void set_r(std::size_t b, double v) noexcept { sum_[b] = v; }
  /// Σ n_b·r_b² (after finish()).
  [[nodiscard]] double weighted_square_sum() const noexcept;
  [[nodiscard]] double sample_count() const noexcept { return samples_; }

 private:
  double t0_ = 0.0, t_mid_ = 0.0, inv_dt_ = 0.0, duration_ = 0.0, samples_ = 0.0;
  std::size_t occupied_ = 0;
  std::array<double, kBins> sum_{}, t_sum_{};
  std::array<std::uint32_t, kBins> n_{};
};

/// One tone: (a + c·τ)·cos(ω·t') + (b + d·τ)·sin(ω·t'), t' = t − t_mid, τ = t'·inv_half.
struct ToneEstimate {
  double omega_rad_s = 0.0;
  double a = 0.0, b = 0.0, c = 0.0, d = 0.0;
  [[nodiscard]] double value(double t_rel, double tau) const noexcept;
  [[nodiscard]] double amplitude() const noexcept;
};

struct ToneSearchParams {
  double rotation_hz = 0.0;  ///< mean rotation frequency (positive)
  double inv_half = 0.0;     ///< 2/T of the record
  bool amplitude_trend = true;
  std::size_t max_tones = kMaxRippleTones;
  double detection_ratio = 25.0;
  double min_amplitude_deg = 0.001;
  double min_cycles_from_harmonic = 0.5;
  std::uint64_t fitted_orders_mask = 0;  ///< bit k−1: order k is fitted (k ≤ 64)
};

struct ToneSearchResult {
  std::size_t count = 0;
  std::array<ToneEstimate, kMaxRippleTones> tones{};
  bool limit_reached = false;  ///< an admissible peak was left because max_tones were found
  /// Largest significant peak at a whole order (synchronous: not a tone), and the largest at
  /// one of the fitted orders.
  double synchronous_peak_hz = 0.0;
  double synchronous_peak_deg = 0.0;
  double fitted_order_peak_hz = 0.0;
  double fitted_order_peak_deg = 0.0;
  /// Largest significant peak left unmodelled (synchronous or beyond max_tones).
  double unmodelled_peak_hz = 0.0;
  double unmodelled_peak_deg = 0.0;
};

/// Searches the residual for up to p.max_tones new tones (not within one cycle over the run
/// of an `existing` one); peaks at whole orders are recorded, not returned as tones.
[[nodiscard]] ToneSearchResult search_tones(const BinnedResidual& res, const ToneSearchParams& p,
                                            std::span<const ToneEstimate> existing,
                                            FftWorkspace& fft) noexcept;

/// Gauss–Newton on the frequencies (and linear coefficients) of `tones` jointly, against the
/// binned residual `res` to which the tones' own contribution has been added back.
void refine_tones(const BinnedResidual& res, std::span<ToneEstimate> tones,
                  const ToneSearchParams& p, int iterations) noexcept;

/// What the residual spectrum puts next to each fitted order k (frequency k·rotation_hz; the
/// padded bins 2–4 away on either side, power averaged, as an amplitude), summed over the
/// orders: an estimate of the error that unexplained motion leaves in the correction (the
/// least-squares residual itself is orthogonal to the fitted orders, its neighbourhood is not).
[[nodiscard]] double leakage_estimate_deg(const BinnedResidual& res, double rotation_hz,
                                          std::uint64_t fitted_orders_mask,
                                          FftWorkspace& fft) noexcept;

}  // namespace agw::calib::detail
