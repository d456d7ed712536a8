#include "calib/src/ripple_search.hpp"

#include <kissfft/kiss_fftr.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/src/motion_basis.hpp"

namespace agw::calib::detail {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr std::size_t kFftSize = 2 * BinnedResidual::kBins;  // zero-padded ×2
constexpr std::size_t kSpectrumSize = kFftSize / 2 + 1;

/// The ×2 padded amplitude spectrum of the binned residual: |X_k|, f_k = k/(2T).
/// kissfft works in float (enough for finding peaks; the refinement is in double).
class Spectrum {
 public:
  Spectrum(const BinnedResidual& res, FftWorkspace& fft) noexcept {
    for (std::size_t b = 0; b < BinnedResidual::kBins; ++b)
      in_[b] = static_cast<float>(res.r(b));
    std::fill(in_.begin() + BinnedResidual::kBins, in_.end(), 0.0f);
    ok_ = fft.magnitudes(in_.data(), mag_.data());
    occupied_ = static_cast<double>(std::max<std::size_t>(res.occupied(), 1));
    duration_ = res.duration_s();
  }
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] double mag(std::size_t k) const noexcept { return mag_[k]; }
  /// Tone amplitude (degrees) that gives |X| = m.
  [[nodiscard]] double amplitude(double m) const noexcept { return 2.0 * m / occupied_; }
  [[nodiscard]] double frequency(double k) const noexcept { return k / (2.0 * duration_); }
  [[nodiscard]] double index_of(double f_hz) const noexcept { return f_hz * 2.0 * duration_; }
  /// Median of |X|² over [lo, hi).
  [[nodiscard]] double median_power(std::size_t lo, std::size_t hi) noexcept {
    std::size_t n = 0;
    for (std::size_t k = lo; k < hi; ++k)
      scratch_[n++] = mag_[k] * mag_[k];
    if (n == 0) return 0.0;
    std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(n / 2),
                     scratch_.begin() + static_cast<std::ptrdiff_t>(n));
    return scratch_[n / 2];
  }

 private:
  std::array<float, kFftSize> in_{};
  std::array<double, kSpectrumSize> mag_{};
  std::array<double, kSpectrumSize> scratch_{};
  double occupied_ = 1.0, duration_ = 1.0;
  bool ok_ = false;
};

/// cos, sin of ω·t over the bins in time order: rotation by e^{iω·Δt} (Taylor for small
/// steps), re-anchored exactly every 128 bins — the bins' tone evaluations without a sincos
/// each.
class Rotor {
 public:
  explicit Rotor(double omega) noexcept : omega_(omega) {}
  void at(double t) noexcept {
    if (since_ >= 128 || !(t >= last_)) {
      c_ = std::cos(omega_ * t);
      s_ = std::sin(omega_ * t);
      since_ = 0;
    } else {
      double sc, ss;
      unit_rotation(omega_ * (t - last_), sc, ss);
      const double c = c_ * sc - s_ * ss;
      s_ = s_ * sc + c_ * ss;
      c_ = c;
      ++since_;
    }
    last_ = t;
  }
  [[nodiscard]] double c() const noexcept { return c_; }
  [[nodiscard]] double s() const noexcept { return s_; }

 private:
  double omega_;
  double c_ = 1.0, s_ = 0.0, last_ = -INFINITY;
  int since_ = 128;
};

constexpr int kMaxParams = static_cast<int>(kMaxRippleTones * 5);
using ParamMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;
using ParamVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxParams, 1>;

/// Joint Gauss–Newton on the tones against target_b = r_b (+ Σ tones when add_back). The model
/// here has constant amplitudes: an amplitude changing linearly in time and a frequency error
/// both look like τ·(quadrature) to first order, so with the amplitude terms in the model the
/// frequency would hardly be determined. A linear amplitude change does not bias the frequency
/// of a constant-amplitude fit (it is odd in τ); the joint least squares adds it afterwards.
void gauss_newton(const BinnedResidual& res, std::span<ToneEstimate> tones, bool add_back,
                  const ToneSearchParams& p, int iterations) noexcept {
  const std::size_t nt = tones.size();
  if (nt == 0) return;
  constexpr int lin = 2;
  const int per = lin + 1;
  const int np = static_cast<int>(nt) * per;
  std::array<ToneEstimate, kMaxRippleTones> initial{};
  std::copy(tones.begin(), tones.end(), initial.begin());
  for (ToneEstimate& e : tones) {
    e.c = 0.0;
    e.d = 0.0;
  }
  const double max_step = std::numbers::pi / std::max(res.duration_s(), 1e-9);  // half a bin
  for (int it = 0; it < iterations; ++it) {
    ParamMatrix jtj = ParamMatrix::Zero(np, np);
    ParamVector jtr = ParamVector::Zero(np);
    ParamVector row(np);
    std::array<Rotor, kMaxRippleTones> now{Rotor(0.0), Rotor(0.0), Rotor(0.0)};
    std::array<Rotor, kMaxRippleTones> old{Rotor(0.0), Rotor(0.0), Rotor(0.0)};
    for (std::size_t j = 0; j < nt; ++j) {
      now[j] = Rotor(tones[j].omega_rad_s);
      old[j] = Rotor(initial[j].omega_rad_s);
    }
    for (std::size_t b = 0; b < BinnedResidual::kBins; ++b) {
      const double w = res.n(b);
      if (w == 0.0) continue;
      const double t = res.t(b), tau = t * p.inv_half;
      double target = res.r(b), model = 0.0;
      for (std::size_t j = 0; j < nt; ++j) {
        const ToneEstimate& e = tones[j];
        now[j].at(t);
        const double c = now[j].c(), s = now[j].s();
        const double ca = e.a + e.c * tau, sb = e.b + e.d * tau;
        if (add_back) {
          old[j].at(t);
          const ToneEstimate& i0 = initial[j];
          target += (i0.a + i0.c * tau) * old[j].c() + (i0.b + i0.d * tau) * old[j].s();
        }
        model += ca * c + sb * s;
        const int o = static_cast<int>(j) * per;
        row(o) = c;
        row(o + 1) = s;
        row(o + lin) = t * (-ca * s + sb * c);
      }
      jtj.selfadjointView<Eigen::Lower>().rankUpdate(row, w);
      jtr.noalias() += (w * (target - model)) * row;
    }
    ParamMatrix full = jtj.selfadjointView<Eigen::Lower>();
    ParamVector scale(np);
    for (int k = 0; k < np; ++k)
      scale(k) = full(k, k) > 0.0 ? 1.0 / std::sqrt(full(k, k)) : 0.0;
    full = scale.asDiagonal() * full * scale.asDiagonal();
    full.diagonal().array() += 1e-12;
    const Eigen::LDLT<ParamMatrix> ldlt(full);
    if (ldlt.info() != Eigen::Success) return;
    const ParamVector step = scale.asDiagonal() * ldlt.solve(scale.asDiagonal() * jtr);
    if (!step.allFinite()) return;
    double largest = 0.0;
    for (std::size_t j = 0; j < nt; ++j) {
      ToneEstimate& e = tones[j];
      const int o = static_cast<int>(j) * per;
      e.a += step(o);
      e.b += step(o + 1);
      const double dw = std::clamp(step(o + lin), -max_step, max_step);
      e.omega_rad_s += dw;
      largest = std::max(largest, std::fabs(dw) * res.duration_s());
    }
    if (largest < 1e-7) return;  // phase change over the run below 0.1 µrad
  }
}

/// Amplitudes of one tone at a fixed frequency (weighted least squares on the bins).
void linear_fit(const BinnedResidual& res, ToneEstimate& e) noexcept {
  Eigen::Matrix2d m = Eigen::Matrix2d::Zero();
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  Rotor rot(e.omega_rad_s);
  for (std::size_t b = 0; b < BinnedResidual::kBins; ++b) {
    const double w = res.n(b);
    if (w == 0.0) continue;
    rot.at(res.t(b));
    const Eigen::Vector2d row(rot.c(), rot.s());
    m.noalias() += w * row * row.transpose();
    v.noalias() += (w * res.r(b)) * row;
  }
  const Eigen::Vector2d x = m.ldlt().solve(v);
  if (!x.allFinite()) return;
  e.a = x(0);
  e.b = x(1);
  e.c = e.d = 0.0;
}

void subtract(BinnedResidual& res, const ToneEstimate& e, double inv_half) noexcept {
  Rotor rot(e.omega_rad_s);
  for (std::size_t b = 0; b < BinnedResidual::kBins; ++b) {
    if (res.n(b) == 0) continue;
    const double t = res.t(b), tau = t * inv_half;
    rot.at(t);
    res.set_r(b, res.r(b) - (e.a + e.c * tau) * rot.c() - (e.b + e.d * tau) * rot.s());
  }
}

}  // namespace

static_assert(FftWorkspace::kSize == kFftSize);

FftWorkspace::FftWorkspace() noexcept {
  // kiss_fftr's state (header, complex sub-FFT of kSize/2, twiddles, buffer) in mem_.
  std::size_t len = sizeof mem_;
  cfg_ = kiss_fftr_alloc(static_cast<int>(kSize), 0, mem_, &len);
}

bool FftWorkspace::magnitudes(const float* in, double* out) noexcept {
  if (cfg_ == nullptr) return false;
  auto* x = reinterpret_cast<kiss_fft_cpx*>(cpx_);
  kiss_fftr(cfg_, in, x);
  for (std::size_t k = 0; k < kSize / 2 + 1; ++k)
    out[k] = std::hypot(static_cast<double>(x[k].r), static_cast<double>(x[k].i));
  return true;
}

void BinnedResidual::reset(double t0_s, double t1_s, double t_mid_s) noexcept {
  t0_ = t0_s;
  t_mid_ = t_mid_s;
  duration_ = t1_s - t0_s;
  inv_dt_ = duration_ > 0.0 ? static_cast<double>(kBins) / duration_ : 0.0;
  sum_.fill(0.0);
  t_sum_.fill(0.0);
  n_.fill(0);
  occupied_ = 0;
  samples_ = 0.0;
}

void BinnedResidual::finish() noexcept {
  occupied_ = 0;
  samples_ = 0.0;
  for (std::size_t b = 0; b < kBins; ++b) {
    if (n_[b] == 0) continue;
    sum_[b] /= n_[b];
    t_sum_[b] /= n_[b];
    ++occupied_;
    samples_ += n_[b];
  }
}

double BinnedResidual::weighted_square_sum() const noexcept {
  double s = 0.0;
  for (std::size_t b = 0; b < kBins; ++b)
    s += n_[b] * sum_[b] * sum_[b];
  return s;
}

double ToneEstimate::value(double t_rel, double tau) const noexcept {
  const double ph = omega_rad_s * t_rel;
  return (a + c * tau) * std::cos(ph) + (b + d * tau) * std::sin(ph);
}

double ToneEstimate::amplitude() const noexcept {
  return std::hypot(a, b);
}

ToneSearchResult search_tones(const BinnedResidual& residual, const ToneSearchParams& p,
                              std::span<const ToneEstimate> existing, FftWorkspace& fft) noexcept {
  ToneSearchResult out;
  if (residual.occupied() < 16 || !(residual.duration_s() > 0.0) || !(p.rotation_hz > 0.0)) {
    return out;
  }
  BinnedResidual res = residual;                  // found peaks are subtracted from the copy
  const double period_cycles = res.duration_s();  // cycles over the run = f·T
  for (std::size_t attempt = 0; attempt < p.max_tones + 4; ++attempt) {
    Spectrum sp(res, fft);
    if (!sp.ok()) break;
    const std::size_t lo = 3, hi = kSpectrumSize - 1;  // f ≥ 1.5/T, below the bins' Nyquist
    const double noise = sp.median_power(lo, hi);
    std::size_t best = 0;
    double best_mag = 0.0;
    for (std::size_t k = lo; k < hi; ++k) {
      if (sp.mag(k) > best_mag) {
        best_mag = sp.mag(k);
        best = k;
      }
    }
    if (best == 0 || best_mag * best_mag < p.detection_ratio * noise) break;
    const double amp = sp.amplitude(best_mag);
    if (amp < p.min_amplitude_deg) break;
    // Parabolic interpolation of the peak, then Gauss–Newton on the bins.
    const double m0 = sp.mag(best - 1), m1 = sp.mag(best), m2 = sp.mag(best + 1);
    const double den = m0 - 2.0 * m1 + m2;
    const double frac = den < 0.0 ? std::clamp(0.5 * (m0 - m2) / den, -0.5, 0.5) : 0.0;
    ToneEstimate e;
    e.omega_rad_s = kTwoPi * sp.frequency(static_cast<double>(best) + frac);
    linear_fit(res, e);
    gauss_newton(res, std::span(&e, 1), false, p, 6);
    const double f = e.omega_rad_s / kTwoPi;
    subtract(res, e, p.inv_half);  // always, so that its side lobes are gone for the next peak

    const double order = f / p.rotation_hz;
    const double whole = std::round(order);
    const double cycles_off = std::fabs(f - whole * p.rotation_hz) * period_cycles;
    const bool synchronous = whole >= 1.0 && cycles_off < p.min_cycles_from_harmonic;
    bool near_tone = false;
    for (std::size_t j = 0; j < out.count; ++j)
      near_tone |=
          std::fabs(out.tones[j].omega_rad_s - e.omega_rad_s) / kTwoPi * period_cycles < 1.0;
    for (const ToneEstimate& x : existing)
      near_tone |= std::fabs(x.omega_rad_s - e.omega_rad_s) / kTwoPi * period_cycles < 1.0;
    const double a = e.amplitude();
    if (synchronous || near_tone || out.count >= p.max_tones) {
      if (synchronous && a > out.synchronous_peak_deg) {
        out.synchronous_peak_deg = a;
        out.synchronous_peak_hz = f;
      }
      const auto k = static_cast<unsigned>(whole);
      if (synchronous && k <= 64 && ((p.fitted_orders_mask >> (k - 1)) & 1u) != 0 &&
          a > out.fitted_order_peak_deg) {
        out.fitted_order_peak_deg = a;
        out.fitted_order_peak_hz = f;
      }
      if (out.count >= p.max_tones && !synchronous && !near_tone) out.limit_reached = true;
      if (a > out.unmodelled_peak_deg) {
        out.unmodelled_peak_deg = a;
        out.unmodelled_peak_hz = f;
      }
      if (out.count >= p.max_tones) break;
      continue;
    }
    out.tones[out.count++] = e;
  }
  // Joint refinement of all tones found (each was found with the later ones still in).
  if (out.count > 1) gauss_newton(res, std::span(out.tones.data(), out.count), true, p, 4);
  return out;
}

void refine_tones(const BinnedResidual& res, std::span<ToneEstimate> tones,
                  const ToneSearchParams& p, int iterations) noexcept {
  gauss_newton(res, tones, true, p, iterations);
}

double leakage_estimate_deg(const BinnedResidual& res, double rotation_hz,
                            std::uint64_t fitted_orders_mask, FftWorkspace& fft) noexcept {
  if (res.occupied() < 16 || !(rotation_hz > 0.0)) return 0.0;
  Spectrum sp(res, fft);
  if (!sp.ok()) return 0.0;
  double total = 0.0;
  for (unsigned k = 1; k <= 64; ++k) {
    if (((fitted_orders_mask >> (k - 1)) & 1u) == 0) continue;
    const double centre = sp.index_of(k * rotation_hz);
    double power = 0.0;
    int n = 0;
    for (int side = -1; side <= 1; side += 2) {
      for (int off = 2; off <= 4; ++off) {
        const double idx = std::round(centre) + side * off;
        if (idx < 1.0 || idx >= static_cast<double>(kSpectrumSize)) continue;
        const double m = sp.mag(static_cast<std::size_t>(idx));
        power += m * m;
        ++n;
      }
    }
    if (n > 0) total += sp.amplitude(std::sqrt(power / n));
  }
  return total;
}

}  // namespace agw::calib::detail
