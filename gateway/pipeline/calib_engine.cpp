// CalibEngine: see calib_engine.hpp.
#include "gateway/pipeline/calib_engine.hpp"

#include <algorithm>
#include <cmath>
#include <new>
#include <numbers>
#include <thread>
#include <type_traits>

#include "calib/calibrate.hpp"

namespace agw::gateway {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double wrap180(double deg) noexcept {
  double w = std::fmod(deg + 180.0, 360.0);
  if (w < 0.0) w += 360.0;
  return w - 180.0;
}

double wrap360(double deg) noexcept {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  if (w >= 360.0) w = 0.0;
  return w;
}

FitFailure failure_of(calib::FitError e) noexcept {
  if (e == calib::FitError::kPointSpacing) return FitFailure::kPointSpacing;
  if (calib::is_insufficient_data(e)) return FitFailure::kInsufficientData;
  return FitFailure::kFitFailed;
}

void electrical_figures(FitFigures& f, const calib::ElectricalParams& p,
                        const calib::ElectricalFitQuality& q) noexcept {
  f.set(ResultIndex::kSampleCount, static_cast<double>(q.sample_count));
  f.set(ResultIndex::kArcCoverageDeg, q.arc_coverage_deg);
  f.set(ResultIndex::kRmsRadialResidualMv, q.rms_radial_residual_v * 1000.0);
  f.set(ResultIndex::kOffsetSinMv, p.offset_sin * 1000.0);
  f.set(ResultIndex::kOffsetCosMv, p.offset_cos * 1000.0);
  f.set(ResultIndex::kAmplitudeRatio, p.amplitude_sin > 0 ? p.amplitude_cos / p.amplitude_sin : 0);
  f.set(ResultIndex::kBetaDeg, p.beta_rad * kRadToDeg);
}

}  // namespace

CalibEngine::CalibEngine(const CalibEngineConfig& config)
    : config_(config),
      storage_(std::make_unique_for_overwrite<std::byte[]>(
          std::max<std::size_t>(config.max_samples, 16) * sizeof(calib::Sample))),
      capacity_(std::max<std::size_t>(config.max_samples, 16)) {}

static_assert(alignof(calib::Sample) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__);
static_assert(std::is_trivially_copyable_v<calib::Sample>);

const calib::Sample* CalibEngine::samples() const noexcept {
  return std::launder(reinterpret_cast<const calib::Sample*>(storage_.get()));
}

void CalibEngine::stop() noexcept {
  accepting_.store(false, std::memory_order_seq_cst);
  while (in_feed_.load(std::memory_order_seq_cst))
    std::this_thread::yield();
}

void CalibEngine::begin(const CollectionPlan& plan, const calib::Calibration& in_effect) noexcept {
  stop();
  plan_ = plan;
  in_effect_ = in_effect;
  correction_ = calib::is_valid(in_effect.electrical)
                    ? calib::ElectricalCorrection(in_effect.electrical)
                    : calib::ElectricalCorrection();
  point_count_ = 0;
  count_ = 0;
  dropped_ = 0;
  have_last_ = false;
  travel_deg_ = 0.0;
  revolutions_.store(0.0, std::memory_order_relaxed);
  points_published_.store(0, std::memory_order_relaxed);
  accepting_.store(true, std::memory_order_seq_cst);
}

void CalibEngine::feed(const calib::Sample& s) noexcept {
  in_feed_.store(true, std::memory_order_seq_cst);
  if (!accepting_.load(std::memory_order_seq_cst) || plan_.method == Method::kMultipoint) {
    in_feed_.store(false, std::memory_order_release);
    return;
  }
  const calib::CorrectedPoint p = correction_.apply(s);
  const double phi = std::atan2(p.s, p.c) * kRadToDeg;  // electrical angle
  bool keep = false;
  if (!std::isfinite(phi)) {
    keep = false;
  } else if (!have_last_) {
    have_last_ = true;
    last_phi_deg_ = kept_phi_deg_ = phi;
    keep = true;
  } else {
    travel_deg_ += wrap180(phi - last_phi_deg_);
    last_phi_deg_ = phi;
    if (std::abs(wrap180(phi - kept_phi_deg_)) >= config_.min_step_deg) keep = true;
  }
  if (keep) {
    if (count_ < capacity_) {
      ::new (storage_.get() + count_ * sizeof(calib::Sample)) calib::Sample(s);
      ++count_;
      kept_phi_deg_ = phi;
    } else {
      ++dropped_;
    }
  }
  revolutions_.store(std::abs(travel_deg_) / 720.0, std::memory_order_relaxed);
  in_feed_.store(false, std::memory_order_release);
}

CollectionProgress CalibEngine::progress() const noexcept {
  CollectionProgress p;
  p.points = points_published_.load(std::memory_order_relaxed);
  if (plan_.method == Method::kMultipoint) return p;
  p.revolutions = revolutions_.load(std::memory_order_relaxed);
  const double want = plan_.revolutions > 0 ? static_cast<double>(plan_.revolutions) : 1.0;
  const double share = std::min(1.0, p.revolutions / want);
  p.percent = static_cast<std::uint8_t>(std::floor(share * 100.0));
  p.complete = p.revolutions >= want;
  return p;
}

std::expected<void, PointError> CalibEngine::add_point(double reference_deg,
                                                       const SampleObservation& at) noexcept {
  if (point_count_ >= points_.size()) return std::unexpected(PointError::kTableFull);
  const double measured = wrap360(at.measured_deg);
  for (std::size_t i = 0; i < point_count_; ++i)
    if (std::abs(wrap180(points_[i].measured_deg - measured)) < 1e-3)
      return std::unexpected(PointError::kDuplicate);
  // The reference is in the user frame (direction applied); the table works on θ.
  const double d = in_effect_.direction < 0 ? -1.0 : 1.0;
  points_[point_count_++] = calib::ReferencePoint{measured, wrap360(d * reference_deg)};
  points_published_.store(static_cast<std::uint16_t>(point_count_), std::memory_order_relaxed);
  return {};
}

std::expected<FitOutcome, FitFailure> CalibEngine::fit() {
  FitOutcome out;
  out.figures.set(ResultIndex::kMethod, static_cast<double>(plan_.method));
  if (plan_.method == Method::kMultipoint) {
    const auto r = calib::MultipointTableBuilder().build(
        std::span<const calib::ReferencePoint>(points_.data(), point_count_));
    if (!r) return std::unexpected(failure_of(r.error()));
    out.calibration = in_effect_;
    out.calibration.calibrated = true;
    out.calibration.mechanical = calib::MechanicalCorrection::kTable;
    out.calibration.table = r->table;
    out.calibration.harmonics = {};
    const double d = in_effect_.direction < 0 ? -1.0 : 1.0;
    out.calibration.zero_offset_deg = wrap360(d * r->zero_offset_deg);
    out.figures.set(ResultIndex::kPointCount, static_cast<double>(point_count_));
    out.figures.set(ResultIndex::kRmsAngleResidualDeg, r->quality.rms_residual_deg);
    out.figures.set(ResultIndex::kPeakAngleResidualDeg, r->quality.peak_residual_deg);
    return out;
  }

  calib::CalibrationRequest request;
  request.electrical = calib::ElectricalMethod::kEllipse;
  if (plan_.method == Method::kHarmonicConstantSpeed) {
    request.mechanical = calib::MechanicalCorrection::kHarmonic;
    request.orders = calib::HarmonicOrders::from_mask(plan_.harmonic_mask);
    request.reference = calib::AngleReference::constant_speed();
  }
  const auto r = calib::calibrate(std::span<const calib::Sample>(samples(), count_), request);
  if (!r) return std::unexpected(failure_of(r.error()));
  out.calibration = r->calibration;
  out.calibration.zero_offset_deg = in_effect_.zero_offset_deg;
  out.calibration.direction = in_effect_.direction;
  electrical_figures(out.figures, r->calibration.electrical, r->electrical);
  if (plan_.method == Method::kHarmonicConstantSpeed) {
    out.figures.set(ResultIndex::kRmsAngleResidualDeg, r->mechanical.rms_residual_deg);
    out.figures.set(ResultIndex::kPeakAngleResidualDeg, r->mechanical.peak_residual_deg);
  }
  return out;
}

}  // namespace agw::gateway
