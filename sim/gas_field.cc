#include "sim/gas_field.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace canary::sim {
namespace {

constexpr double kStillAirMps = 0.05;

// Volume fraction (0..1) of a concentration in `unit`; 0 for unknown units.
double VolumeFraction(double concentration, std::string_view unit) {
  if (unit == "%vol") return concentration / 100.0;
  if (unit == "ppm") return concentration / 1e6;
  return 0;
}

}  // namespace

GasField::GasField(const Scenario& scenario)
    : sources_(scenario.gas_sources),
      background_(scenario.background),
      ventilation_(scenario.ventilation) {
  auto add = [this](const std::string& gas, const std::string& unit) {
    for (const GasSpecies& s : species_) {
      if (s.gas == gas) return;
    }
    species_.push_back(GasSpecies{gas, unit});
  };
  for (const BackgroundGas& b : background_) add(b.gas, b.unit);
  for (const GasSource& s : sources_) add(s.gas, s.unit);
}

double GasField::PlumeExcess(const GasSource& source,
                             const Ventilation& ventilation, double x_m,
                             double y_m, double t_s) {
  const PlumeParameters& p = source.plume;
  const double dx = x_m - source.x_m, dy = y_m - source.y_m;
  if (ventilation.speed_mps <= kStillAirMps) {
    return source.peak_concentration *
           std::exp(-std::hypot(dx, dy) / p.upwind_decay_m);
  }
  double theta = ventilation.direction_rad;
  if (p.meander_amplitude_rad != 0 && p.meander_period_s > 0) {
    const double d0 = dx * std::cos(theta) + dy * std::sin(theta);
    const double emitted_s = t_s - std::max(d0, 0.0) / ventilation.speed_mps;
    theta += p.meander_amplitude_rad *
             std::sin(2 * std::numbers::pi * emitted_s / p.meander_period_s +
                      p.meander_phase_rad);
  }
  const double ct = std::cos(theta), st = std::sin(theta);
  const double d = dx * ct + dy * st;   // Downwind.
  const double c = -dx * st + dy * ct;  // Crosswind.
  double sigma = p.source_width_m;
  double along;
  if (d >= 0) {
    sigma += p.spread_per_m * d;
    along = (p.source_width_m / sigma) * std::exp(-d / p.downwind_decay_m);
  } else {
    along = std::exp(d / p.upwind_decay_m);
  }
  return source.peak_concentration * along *
         std::exp(-c * c / (2 * sigma * sigma));
}

double GasField::SumExcess(std::string_view gas, double x_m, double y_m,
                           double t_s) const {
  double total = 0;
  for (const GasSource& s : sources_) {
    if (s.gas == gas) total += PlumeExcess(s, ventilation_, x_m, y_m, t_s);
  }
  return total;
}

std::optional<double> GasField::Concentration(std::string_view gas, double x_m,
                                              double y_m, double t_s) const {
  const BackgroundGas* background = nullptr;
  for (const BackgroundGas& b : background_) {
    if (b.gas == gas) background = &b;
  }
  bool has_source = false;
  for (const GasSource& s : sources_) has_source |= s.gas == gas;
  if (background == nullptr && !has_source) return std::nullopt;

  const double base = background != nullptr ? background->concentration : 0;
  if (gas == "O2") {
    // Displacement by every other gas's excess over its background.
    double displaced = 0;
    for (const GasSpecies& other : species_) {
      if (other.gas == "O2") continue;
      displaced +=
          VolumeFraction(SumExcess(other.gas, x_m, y_m, t_s), other.unit);
    }
    return base * std::max(0.0, 1.0 - displaced) +
           SumExcess(gas, x_m, y_m, t_s);
  }
  return base + SumExcess(gas, x_m, y_m, t_s);
}

}  // namespace canary::sim
