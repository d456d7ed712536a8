// CalibCoreEngine: see the header.
//
// stop() ↔ feed() hand-shake without a lock (Dekker style, all seq_cst): feed() announces itself
// in in_feed_ and then checks accepting_; stop() clears accepting_ and then waits for in_feed_
// to drain. Either feed() sees accepting_ == false, or stop() sees it inside and waits for it:
// after stop() returns, feed() no longer touches the buffer. The wait is at most one feed().
#include "gateway/commands/calib_core_engine.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include "calib/calibrate.hpp"

namespace agw::gateway::commands {
namespace {

double wrap360(double deg) noexcept {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  return w >= 360.0 ? 0.0 : w;
}

double circular_distance(double a, double b) noexcept {
  const double d = wrap360(a - b);
  return std::min(d, 360.0 - d);
}

bool finite(const calib::Sample& s) noexcept {
  return std::isfinite(s.t_s) && std::isfinite(s.sin_p) && std::isfinite(s.sin_n) &&
         std::isfinite(s.cos_p) && std::isfinite(s.cos_n);
}

FitFailure failure_of(calib::FitError e) noexcept {
  if (e == calib::FitError::kPointSpacing) return FitFailure::kPointSpacing;
  if (calib::is_insufficient_data(e)) return FitFailure::kInsufficientData;
  return FitFailure::kFitFailed;
}

// The CAN contract carries these numbers (REFUSAL_REASON, MOTION_WARNINGS; listed in the DBC
// comment of ResultIndex and in README §4): a change here is a new contract revision.
static_assert(static_cast<int>(calib::FitError::kTooFewSamples) == 1 &&
              static_cast<int>(calib::FitError::kPointSpacing) == 13 &&
              static_cast<int>(calib::FitError::kTooFewRevolutions) == 16 &&
              static_cast<int>(calib::FitError::kShaftStopped) == 17 &&
              static_cast<int>(calib::FitError::kDirectionReversal) == 18 &&
              static_cast<int>(calib::FitError::kRippleNotSeparable) == 19 &&
              static_cast<int>(calib::FitError::kMotionNotExplained) == 20 &&
              static_cast<int>(calib::FitError::kInvalidOptions) == 21);
static_assert(calib::motion_warning::kUnexplainedResidual == 1 &&
              calib::motion_warning::kToneLimitReached == 2 &&
              calib::motion_warning::kSynchronousResidual == 4 &&
              calib::motion_warning::kFewRevolutions == 8);
static_assert(kRippleFigureTones == calib::kMaxRippleTones);
static_assert(kMinSelfCalibrationRevolutions >= calib::MotionModelOptions{}.min_revolutions,
              "START_CALIBRATION must refuse what the fit would refuse");

/// The refusals of the motion model (calib/motion_model.hpp): figures say what the run was.
bool is_motion_refusal(calib::FitError e) noexcept {
  return e == calib::FitError::kTooFewRevolutions || e == calib::FitError::kShaftStopped ||
         e == calib::FitError::kDirectionReversal || e == calib::FitError::kRippleNotSeparable ||
         e == calib::FitError::kMotionNotExplained;
}

/// The drive's motion as CALIBRATION_RESULT figures; speeds in the user's direction.
void motion_figures(FitFigures& f, const calib::MotionFitQuality& m, double direction) {
  f.set(ResultIndex::kMotionWarnings, static_cast<double>(m.warnings));
  f.set(ResultIndex::kRevolutions, m.revolutions);
  f.set(ResultIndex::kMeanSpeedDps, direction * m.mean_speed_dps);
  f.set(ResultIndex::kStartSpeedDps, direction * m.start_speed_dps);
  f.set(ResultIndex::kEndSpeedDps, direction * m.end_speed_dps);
  f.set(ResultIndex::kMinSpeedDps, direction * m.min_speed_dps);
  f.set(ResultIndex::kMaxSpeedDps, direction * m.max_speed_dps);
  f.set(ResultIndex::kRippleToneCount, static_cast<double>(m.tone_count));
  for (std::size_t j = 0; j < std::min<std::size_t>(m.tone_count, kRippleFigureTones); ++j) {
    const auto base = static_cast<unsigned>(ResultIndex::kRipple1FrequencyHz) + 2 * j;
    f.set(static_cast<ResultIndex>(base), m.tones[j].frequency_hz);
    f.set(static_cast<ResultIndex>(base + 1), 100.0 * m.tones[j].speed_fraction);
  }
  f.set(ResultIndex::kNoiseRmsDeg, m.noise_rms_deg);
  f.set(ResultIndex::kUnexplainedRmsDeg, m.unexplained_rms_deg);
  f.set(ResultIndex::kLeakageEstimateDeg, m.leakage_estimate_deg);
}

/// A refused run's first look (coarse: the speeds include the sensor error's slope).
void scan_figures(FitFigures& f, const calib::MotionScan& s, double direction) {
  f.set(ResultIndex::kRevolutions, s.revolutions);
  f.set(ResultIndex::kMeanSpeedDps, direction * s.mean_speed_dps);
  f.set(ResultIndex::kMinSpeedDps, direction * s.min_speed_dps);
  f.set(ResultIndex::kMaxSpeedDps, direction * s.max_speed_dps);
}

void electrical_figures(FitFigures& f, const calib::ElectricalParams& p,
                        const calib::ElectricalFitQuality& q) {
  constexpr double kMv = 1000.0;
  f.set(ResultIndex::kSampleCount, static_cast<double>(q.sample_count));
  f.set(ResultIndex::kArcCoverageDeg, q.arc_coverage_deg);
  f.set(ResultIndex::kRmsRadialResidualMv, q.rms_radial_residual_v * kMv);
  f.set(ResultIndex::kOffsetSinMv, p.offset_sin * kMv);
  f.set(ResultIndex::kOffsetCosMv, p.offset_cos * kMv);
  f.set(ResultIndex::kAmplitudeRatio, p.amplitude_sin / p.amplitude_cos);
  f.set(ResultIndex::kBetaDeg, p.beta_rad * 180.0 / 3.14159265358979323846);
}

}  // namespace

FitRefusal refusal_of(calib::FitError e) noexcept {
  FitRefusal r;
  r.failure = failure_of(e);
  r.reason = static_cast<std::uint8_t>(e);
  r.text = calib::to_string(e);
  return r;
}

CalibCoreEngine::CalibCoreEngine(const CalibCoreEngineConfig& config)
    : config_(config), entries_(std::max<std::size_t>(config.capacity, 16)) {
  ordered_.reserve(entries_.size());
}

void CalibCoreEngine::begin(const CollectionPlan& plan,
                            const calib::Calibration& in_effect) noexcept {
  stop();  // feed() is out; the fields below are ours
  plan_ = plan;
  // Self-calibration: a little beyond the requested revolutions, so that the fit, which
  // measures the travel with its own electrical correction, sees at least that many.
  target_revolutions_ =
      plan.revolutions +
      (plan.method == Method::kHarmonicConstantSpeed ? kSelfCalibrationRevolutionMargin : 0.0);
  in_effect_ = in_effect;
  correction_ = calib::ElectricalCorrection(
      calib::is_valid(in_effect.electrical) ? in_effect.electrical : calib::ElectricalParams{});
  kept_ = 0;
  seen_ = 0;
  stride_ = 1;
  cursor_ = 0;
  tracker_.reset();
  has_span_ = false;
  point_count_ = 0;
  revolutions_ = 0.0;
  percent_ = 0;
  complete_ = false;
  points_published_ = 0;
  accepting_ = true;
}

void CalibCoreEngine::stop() noexcept {
  accepting_ = false;
  while (in_feed_.load() != 0)
    std::this_thread::yield();
}

void CalibCoreEngine::store(const calib::Sample& s) noexcept {
  const std::uint64_t k = seen_++;
  if (k % stride_ != 0) return;
  const std::size_t capacity = entries_.size();
  if (kept_ < capacity) {
    entries_[kept_++] = {k, s};
    return;
  }
  // Full: keep a uniform grid by doubling the stride; the slots of samples off the new grid are
  // reused in turn (the fit sorts by index again).
  for (;;) {
    while (cursor_ < capacity && entries_[cursor_].index % stride_ == 0)
      ++cursor_;
    if (cursor_ < capacity) {
      entries_[cursor_++] = {k, s};
      return;
    }
    stride_ *= 2;
    cursor_ = 0;
    if (k % stride_ != 0) return;
  }
}

void CalibCoreEngine::feed(const calib::Sample& s) noexcept {
  in_feed_.fetch_add(1);
  if (!accepting_.load() || !finite(s)) {
    in_feed_.fetch_sub(1);
    return;
  }
  if (plan_.method != Method::kMultipoint) {
    store(s);
    const double pos = tracker_.update(calib::half_angle_deg(correction_.apply(s)), s).position_deg;
    if (!has_span_) {
      min_deg_ = max_deg_ = pos;
      has_span_ = true;
    }
    min_deg_ = std::min(min_deg_, pos);
    max_deg_ = std::max(max_deg_, pos);
    const double revolutions = (max_deg_ - min_deg_) / 360.0;
    revolutions_.store(revolutions);
    const double share = target_revolutions_ > 0.0 ? revolutions / target_revolutions_ : 0.0;
    percent_.store(static_cast<std::uint8_t>(std::clamp(std::floor(share * 100.0), 0.0, 100.0)));
    if (share >= 1.0) complete_.store(true);
  }
  in_feed_.fetch_sub(1);
}

CollectionProgress CalibCoreEngine::progress() const noexcept {
  CollectionProgress p;
  p.revolutions = revolutions_.load();
  p.points = points_published_.load();
  p.complete = complete_.load();
  p.percent = percent_.load();
  return p;
}

std::expected<void, PointError> CalibCoreEngine::add_point(double reference_deg,
                                                           const SampleObservation& at) noexcept {
  if (point_count_ >= kMaxSessionPoints) return std::unexpected(PointError::kTableFull);
  const double measured = wrap360(at.measured_deg);
  for (std::size_t i = 0; i < point_count_; ++i) {
    if (circular_distance(points_[i].measured_deg, measured) < kMinPointSeparationDeg)
      return std::unexpected(PointError::kDuplicate);
  }
  // The reference is a user angle; the table wants it in the θ convention (direction applied;
  // any zero — the builder returns the constant).
  points_[point_count_++] = {measured, wrap360(in_effect_.direction * reference_deg)};
  points_published_ = static_cast<std::uint16_t>(point_count_);
  percent_ =
      static_cast<std::uint8_t>(std::min<std::size_t>(100, point_count_ * 100 / kFullTablePoints));
  return {};
}

std::expected<FitOutcome, FitRefusal> CalibCoreEngine::fit() {
  FitOutcome out;
  out.figures.set(ResultIndex::kMethod, static_cast<double>(plan_.method));
  if (plan_.method == Method::kMultipoint) {
    const calib::MultipointTableBuilder builder;
    auto built =
        builder.build(std::span<const calib::ReferencePoint>(points_.data(), point_count_));
    if (!built) return std::unexpected(refusal_of(built.error()));
    out.calibration = in_effect_;
    out.calibration.calibrated = true;
    out.calibration.mechanical = calib::MechanicalCorrection::kTable;
    out.calibration.table = built->table;
    out.calibration.harmonics = {};
    // The output reads the reference: user = d·θc − zero with θc = θref + z0 → zero = d·z0.
    out.calibration.zero_offset_deg = wrap360(in_effect_.direction * built->zero_offset_deg);
    out.figures.set(ResultIndex::kPointCount, static_cast<double>(built->quality.point_count));
    out.figures.set(ResultIndex::kRmsAngleResidualDeg, built->quality.rms_residual_deg);
    out.figures.set(ResultIndex::kPeakAngleResidualDeg, built->quality.peak_residual_deg);
    out.figures.set(ResultIndex::kQuality, static_cast<double>(FitQuality::kGood));
    return out;
  }

  // Time order again (the decimation reuses slots out of order), and only the samples on the
  // final grid: older ones of the previous, finer grid not yet overwritten would make it uneven.
  std::sort(entries_.begin(), entries_.begin() + static_cast<std::ptrdiff_t>(kept_),
            [](const Entry& a, const Entry& b) { return a.index < b.index; });
  ordered_.clear();
  for (std::size_t i = 0; i < kept_; ++i)
    if (entries_[i].index % stride_ == 0) ordered_.push_back(entries_[i].sample);

  calib::CalibrationRequest request;
  request.electrical = calib::ElectricalMethod::kEllipse;
  if (plan_.method == Method::kHarmonicConstantSpeed) {
    request.mechanical = calib::MechanicalCorrection::kHarmonic;
    request.orders = calib::HarmonicOrders::from_mask(plan_.harmonic_mask);
    request.reference = calib::AngleReference::constant_speed();
  }
  auto result = calib::calibrate(ordered_, request);
  const double direction = in_effect_.direction < 0 ? -1.0 : 1.0;
  if (!result) {
    FitRefusal refusal = refusal_of(result.error());
    if (plan_.method == Method::kHarmonicConstantSpeed && is_motion_refusal(result.error()))
      explain_refusal(request, result.error(), direction, refusal.figures);
    return std::unexpected(refusal);
  }
  out.calibration = result->calibration;
  out.calibration.calibrated = true;
  // Constant speed has no zero: the user's zero and direction stay as they were.
  out.calibration.zero_offset_deg = in_effect_.zero_offset_deg;
  out.calibration.direction = in_effect_.direction;
  electrical_figures(out.figures, out.calibration.electrical, result->electrical);
  if (plan_.method == Method::kHarmonicConstantSpeed) {
    out.figures.set(ResultIndex::kRmsAngleResidualDeg, result->mechanical.rms_residual_deg);
    out.figures.set(ResultIndex::kPeakAngleResidualDeg, result->mechanical.peak_residual_deg);
    const calib::MotionFitQuality& motion = result->mechanical.motion;
    out.figures.set(
        ResultIndex::kQuality,
        static_cast<double>(motion.warnings != 0 ? FitQuality::kWarning : FitQuality::kGood));
    motion_figures(out.figures, motion, direction);
  } else {
    out.figures.set(ResultIndex::kQuality, static_cast<double>(FitQuality::kGood));
  }
  return out;
}

void CalibCoreEngine::explain_refusal(const calib::CalibrationRequest& request,
                                      calib::FitError error, double direction,
                                      FitFigures& figures) const {
  // A residual refusal: the fit with those limits off has every figure (as angle-calib fit
  // prints them). The other refusals come from the first look at the run: its figures.
  if (error == calib::FitError::kRippleNotSeparable ||
      error == calib::FitError::kMotionNotExplained) {
    calib::CalibrationRequest relaxed = request;
    relaxed.motion = request.motion.without_residual_limits();
    if (const auto again = calib::calibrate(ordered_, relaxed);
        again && again->mechanical.motion.modelled) {
      motion_figures(figures, again->mechanical.motion, direction);
      return;
    }
  }
  calib::CalibrationRequest electrical_only = request;
  electrical_only.mechanical = calib::MechanicalCorrection::kNone;
  if (const auto electrical = calib::calibrate(ordered_, electrical_only)) {
    if (const auto scan = calib::assess_motion(ordered_, electrical->calibration.electrical))
      scan_figures(figures, *scan, direction);
  }
}

}  // namespace agw::gateway::commands
