// The true gas concentrations of a scenario at any point and time.
//
// Model, per source, in the source's plume coordinates: the plume axis points
// along the airflow, swung by a slow meander,
//   theta(t, d) = ventilation.direction_rad
//                 + A sin(2 pi (t - d / u) / T + phase),
// (A, T, phase from PlumeParameters; u = air speed; d/u delays the swing so
// the plume snakes downwind). With d the downwind and c the crosswind
// distance of the point from the source along theta:
//   sigma(d) = w0 + k max(d, 0)                          crosswind width
//   g(d)     = (w0 / sigma(d)) exp(-d / L_down)          for d >= 0
//            = exp(d / L_up)                             for d <  0
//   C        = peak g(d) exp(-c^2 / (2 sigma(d)^2))      excess concentration
// (w0 = source_width_m, k = spread_per_m, L_down = downwind_decay_m,
// L_up = upwind_decay_m). So C = peak at the source, the centreline decays
// downwind by widening and by loss (mixing into the airflow), and decays
// fast upwind. In still air (u <= 0.05 m/s) C = peak exp(-r / L_up) with r
// the distance to the source. Walls do not block gas (a deliberate
// simplification; the robot only samples the roadways).
//
// Per gas: background + the sum over that gas's sources. O2 is displaced by
// the other gases: O2 = O2_background (1 - sum of the other gases' excess as
// a volume fraction), e.g. 3 %vol excess CH4 gives 20.9 * 0.97 = 20.27 %vol.
//
// With the default PlumeParameters a 3 %vol CH4 source exceeds 1 %vol only
// (over a 0.05 %vol background) within about 3.0 m crosswind, 2.9 m upwind
// and 5.2 m downwind (0.43 %vol 10 m downwind), and a 40 ppm
// H2S source (L_down 6 m) exceeds 10 ppm within about 3.3 m crosswind,
// 3.5 m upwind and 5.3 m downwind (3.4 ppm 10 m downwind).
#ifndef CANARY_SIM_GAS_FIELD_H_
#define CANARY_SIM_GAS_FIELD_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/scenario.h"

namespace canary::sim {

struct GasSpecies {
  std::string gas;   // "O2", "CH4", "H2S"
  std::string unit;  // "%vol", "ppm"
};

class GasField {
 public:
  // Copies what it needs from `scenario`.
  explicit GasField(const Scenario& scenario);

  // Concentration of `gas` (in its unit) at site point (x_m, y_m) at time
  // t_s seconds since the scenario start; nullopt if the scenario has no
  // background and no source for that gas.
  std::optional<double> Concentration(std::string_view gas, double x_m,
                                      double y_m, double t_s) const;

  // The gases the scenario knows: backgrounds first, then source-only gases.
  const std::vector<GasSpecies>& species() const { return species_; }

  // The excess concentration from one source (see the model above).
  static double PlumeExcess(const GasSource& source,
                            const Ventilation& ventilation, double x_m,
                            double y_m, double t_s);

 private:
  double SumExcess(std::string_view gas, double x_m, double y_m,
                   double t_s) const;

  std::vector<GasSource> sources_;
  std::vector<BackgroundGas> background_;
  std::vector<GasSpecies> species_;
  Ventilation ventilation_;
};

}  // namespace canary::sim

#endif  // CANARY_SIM_GAS_FIELD_H_
