// The raw signal of a simulated gas cell, with the physics of the second
// paper's measurement unit: an amperometric (Clark) cell's current linear
// in the gas, a solid-electrolyte cell's Nernstian voltage (its slope
// proportional to the absolute temperature), a first-order response (the
// robot model's lag), a zero that drifts over the run, cross-sensitivity to
// other gases, and noise. The cell's true transfer is a
// mapping::SensorCalibration, so the station's fitted calibration can be
// compared with the truth. Deterministic: noise from a seeded stream.
#ifndef CANARY_SIM_GAS_CELL_H_
#define CANARY_SIM_GAS_CELL_H_

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "mapping/gas/sensor_calibration.h"
#include "sim/robot_model.h"

namespace canary::sim {

struct GasCellSpec {
  std::string gas;
  mapping::SensorCalibration truth;  // Concentration to signal.
  double signal_noise = 0;           // 1 sigma, signal units.
  double zero_drift_per_h = 0;       // Signal units per hour of uptime.
  // What it reads per unit of another gas (true, lagged), in its unit.
  std::vector<std::pair<std::string, double>> cross;
  // The lowest concentration a logarithmic cell sees (its background).
  double floor = 0;
};

// The cells of Canary's simulated robots, by gas: "CH4" (potentiometric,
// mV), "H2S", "O2", "CO" (amperometric, uA; CO also answers H2S at 0.25).
// 'variation' in [-1, 1] moves each cell's sensitivity by up to 4 % and its
// zero by a little, so no two robots' cells are alike.
GasCellSpec SimulatedCell(const std::string& gas, double variation);
// The gases SimulatedCell knows.
std::vector<std::string> SimulatedCellGases();

struct CellSignal {
  double value = 0;
  std::string unit;
  double temperature_c = 0;
};

class GasCell {
 public:
  GasCell(GasCellSpec spec, std::uint64_t seed);
  // The signal at 'concentration' (the lagged truth, in the cell's unit)
  // with the other gases' lagged truth 'others', after uptime_s of running,
  // at the cell's temperature. Draws noise.
  CellSignal Signal(double concentration,
                    const std::map<std::string, double>& others,
                    double uptime_s, double temperature_c);
  const GasCellSpec& spec() const { return spec_; }

 private:
  GasCellSpec spec_;
  NoiseSource noise_;
};

// A calibration rig's session with this cell at temperature_c: zero gas,
// then span gases stepped up and back down, 'dwell_s' each, sampled every
// second with the cell's first-order response (time constant tau_s). CSV
// columns time_s, signal, reference, temperature_c; only the settled last
// third of each step, as a rig records. Deterministic for a seed.
std::string CalibrationRigCsv(const GasCellSpec& cell,
                              const std::vector<double>& span_gases,
                              double dwell_s, double tau_s,
                              double temperature_c, std::uint64_t seed);

}  // namespace canary::sim

#endif  // CANARY_SIM_GAS_CELL_H_
