// angle-calib — simulate a sensor, fit a calibration, apply it, report on it
// (calib/tools/DESIGN.md).
//   angle-calib simulate --scenario FILE.toml|NAME --out SAMPLES.csv [--seed N]
//   angle-calib fit --in SAMPLES.csv --out PARAMS.json [--method ellipse|minmax]
//                   [--harmonics LIST] [--reference none|constant-speed|column:NAME] [--table N]
//   angle-calib apply --in SAMPLES.csv --params PARAMS.json --out ANGLES.csv
//   angle-calib report --in SAMPLES.csv --params PARAMS.json --out REPORT.svg
// Usage errors and bad input exit with status 2 (commands.hpp).
// CLI11 2.1 inlined into main() trips GCC 12's -Wnull-dereference (a false positive inside
// std::string's copy); the warning is turned off for this file only.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <CLI/CLI.hpp>
#include <cstdio>

#include "calib/tools/src/commands.hpp"

int main(int argc, char** argv) {
  using namespace agw::calib::tools;
  CLI::App app{"angle-calib: simulate, calibrate and check a TMAG6180/6181 angle sensor"};
  app.require_subcommand(1);

  SimulateOptions sim;
  bool list = false, print = false;
  auto* simulate = app.add_subcommand("simulate", "write the samples of a simulated scenario");
  simulate->add_option("--scenario", sim.scenario, "built-in scenario name or scenario TOML file");
  simulate->add_option("--out", sim.out, "samples CSV to write");
  simulate->add_option("--seed", sim.seed, "override the scenario's seed");
  simulate->add_flag(
      "!--no-truth", sim.truth,
      "leave out the truth columns shaft_deg, field_deg, shaft_velocity_dps, faults");
  simulate->add_flag("--list", list, "list the built-in scenarios and exit");
  simulate->add_flag("--print-scenario", print,
                     "print the scenario as a complete TOML file and exit");

  FitOptions fit;
  std::size_t table_points = 0;
  auto* fitc = app.add_subcommand("fit", "fit a calibration to a samples CSV");
  fitc->add_option("--in", fit.in, "samples CSV")->required();
  fitc->add_option("--out", fit.out, "PARAMS.json to write")->required();
  fitc->add_option("--method", fit.method, "electrical method: ellipse (default) or minmax");
  fitc->add_option("--harmonics", fit.harmonics, "harmonic orders, e.g. 1-8 (default) or 1,2,4,8");
  fitc->add_option("--reference", fit.reference,
                   "none (electrical only, default), constant-speed or column:NAME");
  auto* table = fitc->add_option("--table", table_points, "build an N-point table, not harmonics");
  fitc->add_option("--motion", fit.motion,
                   "constant-speed reference: the drive's motion model — spline:K (cubic spline "
                   "trend, knots K >= 1 revolutions apart; default spline:1), polynomial:D "
                   "(degree 1..8) or line (the old constant-speed model, no refusals)");
  fitc->add_option("--ripple-tones", fit.ripple_tones,
                   "non-synchronous speed-ripple tones to find and model, 0..3 (default 3)");
  fitc->add_option("--max-unexplained", fit.max_unexplained_deg,
                   "refuse when the residual motion no model explains exceeds this RMS, deg "
                   "(default 0.004; inf: report only)");
  fitc->footer(
      "Self-calibration (--reference constant-speed) needs no encoder: the measured angle is\n"
      "split into the sensor error (periodic in the angle) and the shaft's motion — a smooth\n"
      "speed trend and up to 3 ripple tones whose frequency is not a multiple of the rotation.\n"
      "It needs >= 2 revolutions (3-5 recommended), no stop, no reversal, and ripple at least\n"
      "half a cycle over the run away from every whole multiple of the rotation frequency;\n"
      "below that it refuses and says why.\n"
      "Physical limit: speed ripple synchronous with the shaft (cogging, an eccentric pulley,\n"
      "a speed that repeats every revolution) is a function of the angle exactly like the\n"
      "sensor error; no self-calibration can tell them apart, it ends up in the correction.\n"
      "For such a drive calibrate against an end-of-line encoder: --reference column:NAME.\n");

  ApplyOptions apply;
  auto* applyc = app.add_subcommand("apply", "compute the angles of a samples CSV");
  applyc->add_option("--in", apply.in, "samples CSV")->required();
  applyc->add_option("--params", apply.params, "PARAMS.json")->required();
  applyc->add_option("--out", apply.out, "ANGLES.csv to write")->required();
  applyc->add_option("--vcc", apply.vcc_v, "supply voltage of the sensor (default 3.3)");

  ReportOptions report;
  auto* reportc = app.add_subcommand("report", "draw the calibration report as SVG");
  reportc->add_option("--in", report.in, "samples CSV")->required();
  reportc->add_option("--params", report.params, "PARAMS.json")->required();
  reportc->add_option("--out", report.out, "REPORT.svg to write")->required();
  reportc->add_option("--reference", report.reference,
                      "true angle: auto (column shaft_deg if present, else constant speed), "
                      "none, constant-speed or column:NAME");
  reportc->add_option("--vcc", report.vcc_v, "supply voltage of the sensor (default 3.3)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int status = app.exit(e);
    return status == 0 ? kExitOk : kExitBadInput;
  }

  if (simulate->parsed()) {
    if (list) {
      list_scenarios();
      return kExitOk;
    }
    if (sim.scenario.empty()) {
      std::fprintf(stderr, "angle-calib simulate: --scenario is required\n");
      return kExitBadInput;
    }
    if (print) return print_scenario(sim.scenario);
    if (sim.out.empty()) {
      std::fprintf(stderr, "angle-calib simulate: --out is required\n");
      return kExitBadInput;
    }
    return run_simulate(sim);
  }
  if (fitc->parsed()) {
    if (table->count() > 0) fit.table = table_points;
    return run_fit(fit);
  }
  if (applyc->parsed()) return run_apply(apply);
  if (reportc->parsed()) return run_report(report);
  return kExitBadInput;
}
