#include "sim/gas_cell.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace canary::sim {

std::vector<std::string> SimulatedCellGases() {
  return {"CH4", "H2S", "O2", "CO"};
}

GasCellSpec SimulatedCell(const std::string& gas, double variation) {
  variation = std::clamp(variation, -1.0, 1.0);
  const double span = 1 + 0.04 * variation;
  GasCellSpec c;
  c.gas = gas;
  mapping::SensorCalibration& t = c.truth;
  t.reference_temperature_c = 20;
  if (gas == "CH4") {
    // A LaGaO3 solid-electrolyte cell: n = 2, E0 at 1 %vol.
    t.kind = mapping::CalibrationKind::kNernst;
    t.signal_unit = "mV";
    t.unit = "%vol";
    t.e0_mv = 160 + 3 * variation;
    t.slope_mv_per_decade = mapping::NernstSlopeMvPerDecade(293.15, 2) * span;
    t.signal_min = -200;
    t.signal_max = 400;
    t.range_max = 5;
    c.signal_noise = 0.15;
    c.zero_drift_per_h = 0.4;
    c.floor = 0.002;
  } else if (gas == "O2") {
    // A Clark cell: current proportional to the partial pressure.
    t.kind = mapping::CalibrationKind::kLinear;
    t.signal_unit = "uA";
    t.unit = "%vol";
    t.zero_signal = 0.2 + 0.1 * variation;
    t.sensitivity = 4.5 * span;
    t.signal_min = -2;
    t.signal_max = 150;
    t.range_max = 25;
    c.signal_noise = 0.05;
    c.zero_drift_per_h = 0.05;
  } else if (gas == "CO") {
    t.kind = mapping::CalibrationKind::kLinear;
    t.signal_unit = "uA";
    t.unit = "ppm";
    t.zero_signal = 0.05 + 0.02 * variation;
    t.sensitivity = 0.07 * span;
    t.signal_min = -5;
    t.signal_max = 100;
    t.range_max = 500;
    c.signal_noise = 0.01;
    c.zero_drift_per_h = 0.005;
    c.cross = {{"H2S", 0.25}};
  } else {  // H2S and anything else: amperometric, ppm.
    t.kind = mapping::CalibrationKind::kLinear;
    t.signal_unit = "uA";
    t.unit = "ppm";
    t.zero_signal = 0.03 + 0.02 * variation;
    t.sensitivity = 1.6 * span;
    t.signal_min = -5;
    t.signal_max = 250;
    t.range_max = 100;
    c.signal_noise = 0.1;
    c.zero_drift_per_h = 0.02;
  }
  return c;
}

GasCell::GasCell(GasCellSpec spec, std::uint64_t seed)
    : spec_(std::move(spec)), noise_(seed) {}

CellSignal GasCell::Signal(double concentration,
                           const std::map<std::string, double>& others,
                           double uptime_s, double temperature_c) {
  double c = concentration;
  for (const auto& [gas, k] : spec_.cross) {
    if (const auto it = others.find(gas); it != others.end()) {
      c += k * it->second;
    }
  }
  c = std::max(c, spec_.floor);
  if (c <= 0 && (spec_.truth.kind == mapping::CalibrationKind::kNernst ||
                 spec_.truth.kind == mapping::CalibrationKind::kMoxPowerLaw)) {
    c = 1e-6;
  }
  const auto ideal = mapping::ExpectedSignal(spec_.truth, c, temperature_c);
  double s = ideal ? *ideal : 0;
  s += spec_.zero_drift_per_h * uptime_s / 3600 +
       noise_.Gaussian(spec_.signal_noise);
  s = std::clamp(s, spec_.truth.signal_min, spec_.truth.signal_max);
  return {s, spec_.truth.signal_unit, temperature_c};
}

std::string CalibrationRigCsv(const GasCellSpec& cell,
                              const std::vector<double>& span_gases,
                              double dwell_s, double tau_s,
                              double temperature_c, std::uint64_t seed) {
  GasCellSpec no_drift = cell;
  no_drift.zero_drift_per_h = 0;  // A fresh cell on the bench.
  GasCell bench(no_drift, seed);
  std::vector<double> steps = {0};
  steps.insert(steps.end(), span_gases.begin(), span_gases.end());
  for (auto it = span_gases.rbegin(); it != span_gases.rend(); ++it) {
    steps.push_back(*it);
  }
  steps.push_back(0);
  std::ostringstream out;
  out.precision(8);
  out << "time_s,signal,reference,temperature_c\n";
  double t = 0, lagged = steps[0];
  for (double reference : steps) {
    for (double s = 0; s < dwell_s; s += 1, t += 1) {
      lagged += (1 - std::exp(-1 / tau_s)) * (reference - lagged);
      const CellSignal sig = bench.Signal(lagged, {}, 0, temperature_c);
      if (s >= dwell_s * 2 / 3) {
        out << t << ',' << sig.value << ',' << reference << ',' << temperature_c
            << '\n';
      }
    }
  }
  return out.str();
}

}  // namespace canary::sim
