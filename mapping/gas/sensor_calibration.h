// From a gas sensor's raw signal to a concentration, and back; fitting that
// conversion to reference gas; a sensor's response time from a step. After
// the second paper's measurement unit (../shared/seeds/, "Theoretical
// background chemical sensors"):
// - amperometric cells (a Clark electrode: current through a membrane by
//   Henry's law, so proportional to the partial pressure):
//     I = zero_signal + sensitivity * C                      (kLinear)
// - solid-electrolyte potentiometric cells (SO2, CH4, O2 through an
//   auxiliary electrode), whose voltage follows the Nernst equation
//   E = E0 + (R T / n F) ln p, i.e. a slope of ln(10) R T / (n F) per decade:
//   59.16 / n mV at 25 C:
//     E = e0_mv + slope_mv_per_decade * (T / T_ref) * log10(C)  (kNernst)
// - metal-oxide (MOX) resistors: Rs / R0 = a * C^b           (kMoxPowerLaw)
// - anything else (PID, NDIR linearised): C = sum c_k S^k    (kPolynomial)
// Temperature compensation about the reference temperature, for every kind:
// the zero moves by zero_tempco_per_k signal units per kelvin and the span
// by span_tempco_per_k per kelvin:
//   C = model^-1(S - zero_tempco dT) / (1 + span_tempco dT)
// (the Nernst slope's own T / T_ref is part of its model).
// Concentrations are in the calibration's unit (ppm, %vol, ...); signals in
// its signal_unit: "uA", "nA", "mV", "V", "ohm" or "kohm".
#ifndef CANARY_MAPPING_GAS_SENSOR_CALIBRATION_H_
#define CANARY_MAPPING_GAS_SENSOR_CALIBRATION_H_

#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

enum class CalibrationKind { kLinear, kNernst, kMoxPowerLaw, kPolynomial };
// "linear", "nernst", "mox_power_law", "polynomial".
std::string_view CalibrationKindName(CalibrationKind kind);
std::optional<CalibrationKind> ParseCalibrationKind(std::string_view name);
// The signal units a calibration may use.
bool IsSignalUnit(std::string_view unit);

// The most any reading may say in 'unit': 100 in %vol and %LEL, else 10^6
// (the robot link's limit for a value, and for a converted signal).
// Inline: the robot link's codec checks it without linking mapping.
inline double MaxConcentration(std::string_view unit) {
  return unit == "%vol" || unit == "%LEL" ? 100.0 : 1e6;
}

// ln(10) R T / (n F) in millivolts: 59.16 / n at 298.15 K.
double NernstSlopeMvPerDecade(double temperature_k, int electrons);

struct SensorCalibration {
  CalibrationKind kind = CalibrationKind::kLinear;
  std::string signal_unit = "uA";
  std::string unit = "ppm";  // Of the concentration.
  // kLinear: the signal at zero gas and its rise per concentration unit.
  double zero_signal = 0;
  double sensitivity = 0;  // > 0.
  // kNernst: the voltage at C = 1 (unit) and the slope, at T_ref.
  double e0_mv = 0;
  double slope_mv_per_decade = 0;  // > 0.
  // kMoxPowerLaw: clean-air resistance (ohm or kohm as signal_unit), a, b.
  double r0 = 0;  // > 0.
  double a = 0;   // > 0.
  double b = 0;   // != 0; negative for reducing gases (CO, CH4, H2).
  // kPolynomial: C = sum coefficients[k] * S^k, 1 to 6 of them.
  std::vector<double> coefficients;
  // Temperature compensation (all kinds).
  double reference_temperature_c = 25;
  double zero_tempco_per_k = 0;  // Signal units per kelvin.
  double span_tempco_per_k = 0;  // Fraction per kelvin.
  // The signal the electronics can produce; outside it the cell or its
  // wiring is faulty and the reading is refused.
  double signal_min = -std::numeric_limits<double>::infinity();
  double signal_max = std::numeric_limits<double>::infinity();
  // The concentration range the sensor is specified for (0: not given);
  // beyond it a reading is kept and flagged over_range.
  double range_max = 0;
};

// Fails (code "bad_calibration", saying which parameter) on a non-positive
// sensitivity, slope, r0 or a, a zero b, no or more than six polynomial
// coefficients, a polynomial falling anywhere in a finite signal range, a
// non-finite parameter, an unknown signal unit, an empty unit, or an
// inverted signal range.
Status ValidateCalibration(const SensorCalibration& calibration);

struct RawSignal {
  double value = 0;
  std::string unit;                     // One of IsSignalUnit's.
  std::optional<double> temperature_c;  // T_ref when absent.
};

struct Concentration {
  double value = 0;  // Never negative: a below-zero result reads 0.
  // Beyond range_max (the reading is a lower bound), or more than 5 % of
  // range_max below zero (the zero has drifted).
  bool over_range = false;
  bool below_zero = false;
};

// Signal to concentration. Fails with "bad_signal" (not finite, or a
// temperature outside -60..150 C), "signal_unit_mismatch" or
// "signal_out_of_range" (outside signal_min..signal_max, or converting to
// more than MaxConcentration: an open range, a power law far out), and
// "bad_calibration" as ValidateCalibration. O(1).
Result<Concentration> ConvertSignal(const SensorCalibration& calibration,
                                    const RawSignal& signal);
// The signal a sensor with this calibration gives at a concentration (for
// the simulator and tests); fails for C <= 0 with kNernst or kMoxPowerLaw,
// and for kPolynomial (not inverted here).
Result<double> ExpectedSignal(const SensorCalibration& calibration,
                              double concentration,
                              std::optional<double> temperature_c = {});

// Cross-sensitivity of a unit's sensors: k[i][j] is what sensor i reads per
// unit of gas j (i != j; e.g. a CO cell reading 0.2 ppm per ppm of H2), in
// i's unit per j's unit. The apparent readings are a = (I + K) c, so the
// true concentrations are c = (I + K)^-1 a.
struct CrossSensitivity {
  std::vector<std::string> gases;
  std::vector<std::vector<double>> k;  // gases.size() squared; diagonal 0.
};
// Fails ("bad_cross_sensitivity") on a non-square or non-finite matrix, a
// non-zero diagonal, a repeated gas, or an I + K that cannot be inverted
// stably (condition number above 1e6).
Status ValidateCrossSensitivity(const CrossSensitivity& cross);
// The true concentration of 'gas' from the apparent readings of the gases
// given (those missing are taken as absent: only the given ones' block of
// the matrix is solved). Results below zero read 0. O(n^3), n <= 16.
Result<double> CorrectCrossSensitivity(
    const CrossSensitivity& cross, const std::string& gas,
    const std::vector<std::pair<std::string, double>>& apparent);

// A calibration point: the sensor's signal in reference gas of a known
// concentration, at a temperature.
struct CalibrationPoint {
  double signal = 0;
  double concentration = 0;
  std::optional<double> temperature_c;
};

struct FitOptions {
  CalibrationKind kind = CalibrationKind::kLinear;
  std::string signal_unit = "uA";
  std::string unit = "ppm";
  int polynomial_degree = 2;  // 1 to 5.
  double reference_temperature_c = 25;
  // kMoxPowerLaw: the clean-air resistance; 0 takes the mean of the points
  // at zero concentration (which are then not fitted), or 1 without any
  // (a then carries R0).
  double r0 = 0;
  // kLinear: also fit the zero and span temperature coefficients when the
  // points hold at least two temperatures this many kelvin apart with two
  // concentrations at each (a rig in a climate chamber), the span
  // coefficient comes out within 1 %/K and the fit is clearly better
  // (residual under 90 %); 0 never.
  double min_temperature_span_k = 5;
  // Copied into the fitted calibration.
  double signal_min = -std::numeric_limits<double>::infinity();
  double signal_max = std::numeric_limits<double>::infinity();
  double range_max = 0;
};

struct CalibrationFit {
  SensorCalibration calibration;
  bool temperature_fitted = false;  // The tempcos came from the data.
  // Per point used, in concentration units: the fitted calibration's
  // reading minus the reference.
  std::vector<double> residuals;
  double rms_residual = 0;
  double max_abs_residual = 0;
  double r_squared = 0;  // Of the readings against the references.
  std::size_t points = 0;
};

// Least squares: kLinear fits the signal against C (and, over a span of
// temperatures, S = z + zt dT + s C + s st C dT for the zero and span
// tempcos zt, st); kNernst the voltage
// against log10(C) (C > 0) scaled by T / T_ref; kMoxPowerLaw ln(Rs / R0)
// against ln(C) (C > 0); kPolynomial C against powers of S. Fails
// ("bad_calibration_data") on too few points (two, or the degree plus
// one), a non-finite value, a single concentration, or a fit that is not a
// valid calibration (a non-positive slope: signal falling with gas).
// O(points * degree^2).
Result<CalibrationFit> FitCalibration(
    const std::vector<CalibrationPoint>& points, const FitOptions& options);

// A sensor's response to a step of gas at step_time_s: the baseline (mean
// before the step), the final value (mean over the last fifth of the
// samples after it), and when the signal first got 10 %, 63 % and 90 % of
// the way (t90 is what detector standards quote; tau, the first-order time
// constant, is t63).
struct StepResponse {
  double baseline = 0;
  double final_value = 0;
  double t10_s = 0, t63_s = 0, t90_s = 0;  // After the step.
  std::size_t samples_after = 0;
};
// Fails ("bad_step_data") on unequal or unsorted series, non-finite
// values, fewer than 2 samples before or 10 after the step, or a change of
// less than 10 times the baseline's noise (standard deviation).
Result<StepResponse> MeasureStepResponse(const std::vector<double>& t_s,
                                         const std::vector<double>& signal,
                                         double step_time_s);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_SENSOR_CALIBRATION_H_
