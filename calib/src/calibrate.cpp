#include "calib/calibrate.hpp"

namespace agw::calib {

std::expected<CalibrationResult, FitError> calibrate(std::span<const Sample> samples,
                                                     const CalibrationRequest& request) noexcept {
  auto electrical = request.electrical == ElectricalMethod::kMinMax
                        ? MinMaxEstimator(request.minmax).fit(samples)
                        : EllipseFit(request.ellipse).fit(samples);
  if (!electrical) return std::unexpected(electrical.error());

  CalibrationResult out;
  out.calibration.calibrated = true;
  out.calibration.electrical = electrical->params;
  out.electrical = electrical->quality;

  switch (request.mechanical) {
    case MechanicalCorrection::kNone:
      break;
    case MechanicalCorrection::kHarmonic: {
      HarmonicFitOptions opt;
      opt.orders = request.orders;
      opt.motion = request.motion;
      auto h = HarmonicFit(opt).fit(samples, electrical->params, request.reference);
      if (!h) return std::unexpected(h.error());
      out.calibration.mechanical = MechanicalCorrection::kHarmonic;
      out.calibration.harmonics = h->correction;
      out.calibration.zero_offset_deg = h->zero_offset_deg;
      out.mechanical = h->quality;
      break;
    }
    case MechanicalCorrection::kTable: {
      MultipointTableOptions topt;
      topt.motion = request.motion;
      auto t = MultipointTableBuilder(topt).fit(samples, electrical->params, request.reference,
                                                request.table_points);
      if (!t) return std::unexpected(t.error());
      out.calibration.mechanical = MechanicalCorrection::kTable;
      out.calibration.table = t->table;
      out.calibration.zero_offset_deg = t->zero_offset_deg;
      out.mechanical = t->quality;
      break;
    }
  }
  return out;
}

}  // namespace agw::calib
