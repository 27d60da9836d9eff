#include "mapping/gas/sensor_calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <string>

namespace canary::mapping {
namespace {

constexpr double kKelvin = 273.15;
// Boltzmann-free constants of the Nernst slope: R / F in volts per kelvin.
constexpr double kGasConstant = 8.314462618;  // J / (mol K).
constexpr double kFaraday = 96485.33212;      // C / mol.
constexpr double kMinTemperatureC = -60, kMaxTemperatureC = 150;

Unexpected Bad(const std::string& what) {
  return MakeError("bad_calibration", what);
}

Unexpected BadData(const std::string& what) {
  return MakeError("bad_calibration_data", what);
}

std::string Num(double v) {
  std::string s = std::to_string(v);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

double Polynomial(const std::vector<double>& c, double s) {
  double v = 0;
  for (auto it = c.rbegin(); it != c.rend(); ++it) v = v * s + *it;
  return v;
}

double PolynomialSlope(const std::vector<double>& c, double s) {
  double v = 0;
  for (size_t k = c.size() - 1; k >= 1; --k) {
    v = v * s + static_cast<double>(k) * c[k];
  }
  return v;
}

// T / T_ref in kelvin, and T - T_ref.
struct Temperatures {
  double ratio = 1, delta_k = 0;
};
Temperatures TemperaturesOf(const SensorCalibration& cal,
                            std::optional<double> temperature_c) {
  const double t = temperature_c.value_or(cal.reference_temperature_c);
  return {(t + kKelvin) / (cal.reference_temperature_c + kKelvin),
          t - cal.reference_temperature_c};
}

// The concentration before clamping; nullopt where the model has none.
std::optional<double> Invert(const SensorCalibration& cal, double signal,
                             std::optional<double> temperature_c) {
  const Temperatures t = TemperaturesOf(cal, temperature_c);
  const double s = signal - cal.zero_tempco_per_k * t.delta_k;
  double c = 0;
  switch (cal.kind) {
    case CalibrationKind::kLinear:
      c = (s - cal.zero_signal) / cal.sensitivity;
      break;
    case CalibrationKind::kNernst: {
      const double decades =
          (s - cal.e0_mv) / (cal.slope_mv_per_decade * t.ratio);
      if (decades > 12) return std::nullopt;  // 10^12 units: not a gas.
      c = std::pow(10.0, decades);
      break;
    }
    case CalibrationKind::kMoxPowerLaw:
      if (!(s > 0)) return std::nullopt;
      c = std::pow(s / (cal.r0 * cal.a), 1 / cal.b);
      break;
    case CalibrationKind::kPolynomial:
      c = Polynomial(cal.coefficients, s);
      break;
  }
  const double span = 1 + cal.span_tempco_per_k * t.delta_k;
  if (!(span > 0.05) || !std::isfinite(c)) return std::nullopt;
  return c / span;
}

// Least squares y = intercept + slope x.
struct Line {
  double intercept = 0, slope = 0;
};
std::optional<Line> FitLine(const std::vector<double>& x,
                            const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  if (!(sxx > 0)) return std::nullopt;
  const double slope = sxy / sxx;
  return Line{my - slope * mx, slope};
}

}  // namespace

std::string_view CalibrationKindName(CalibrationKind kind) {
  switch (kind) {
    case CalibrationKind::kLinear:
      return "linear";
    case CalibrationKind::kNernst:
      return "nernst";
    case CalibrationKind::kMoxPowerLaw:
      return "mox_power_law";
    case CalibrationKind::kPolynomial:
      return "polynomial";
  }
  return "linear";
}

std::optional<CalibrationKind> ParseCalibrationKind(std::string_view name) {
  for (CalibrationKind k :
       {CalibrationKind::kLinear, CalibrationKind::kNernst,
        CalibrationKind::kMoxPowerLaw, CalibrationKind::kPolynomial}) {
    if (CalibrationKindName(k) == name) return k;
  }
  return std::nullopt;
}

bool IsSignalUnit(std::string_view unit) {
  for (std::string_view u : {"uA", "nA", "mV", "V", "ohm", "kohm"}) {
    if (u == unit) return true;
  }
  return false;
}

double NernstSlopeMvPerDecade(double temperature_k, int electrons) {
  return 1000 * std::log(10.0) * kGasConstant * temperature_k /
         (electrons * kFaraday);
}

Status ValidateCalibration(const SensorCalibration& c) {
  for (double v : {c.zero_signal, c.sensitivity, c.e0_mv, c.slope_mv_per_decade,
                   c.r0, c.a, c.b, c.reference_temperature_c,
                   c.zero_tempco_per_k, c.span_tempco_per_k, c.range_max}) {
    if (!std::isfinite(v)) return Bad("a parameter is not a finite number");
  }
  for (double v : c.coefficients) {
    if (!std::isfinite(v)) return Bad("a polynomial coefficient is not finite");
  }
  if (std::isnan(c.signal_min) || std::isnan(c.signal_max) ||
      !(c.signal_min < c.signal_max)) {
    return Bad("signal_min must be below signal_max");
  }
  if (!IsSignalUnit(c.signal_unit)) {
    return Bad("signal unit '" + c.signal_unit +
               "' is none of uA, nA, mV, V, ohm, kohm");
  }
  if (c.unit.empty()) return Bad("the concentration unit is empty");
  if (c.range_max < 0) return Bad("range_max must be >= 0");
  if (c.reference_temperature_c < kMinTemperatureC ||
      c.reference_temperature_c > kMaxTemperatureC) {
    return Bad("the reference temperature is outside -60..150 C");
  }
  switch (c.kind) {
    case CalibrationKind::kLinear:
      if (!(c.sensitivity > 0)) {
        return Bad("the sensitivity must be positive (signal per " + c.unit +
                   "), not " + Num(c.sensitivity));
      }
      break;
    case CalibrationKind::kNernst:
      if (!(c.slope_mv_per_decade > 0)) {
        return Bad("the Nernst slope must be positive (mV per decade), not " +
                   Num(c.slope_mv_per_decade));
      }
      break;
    case CalibrationKind::kMoxPowerLaw:
      if (!(c.r0 > 0)) return Bad("r0 must be positive");
      if (!(c.a > 0)) return Bad("a must be positive");
      if (c.b == 0) return Bad("b must not be zero");
      break;
    case CalibrationKind::kPolynomial: {
      if (c.coefficients.size() < 2 || c.coefficients.size() > 6) {
        return Bad("a polynomial needs 2 to 6 coefficients");
      }
      // Rising over the signal range (where it is finite): a reading that
      // falls as the signal rises is a wiring or fitting mistake.
      const bool bounded =
          std::isfinite(c.signal_min) && std::isfinite(c.signal_max);
      const double lo = bounded ? c.signal_min : 0;
      const double hi = bounded ? c.signal_max : 0;
      const int steps = bounded ? 64 : 0;
      for (int i = 0; i <= steps; ++i) {
        const double s = lo + (hi - lo) * i / std::max(steps, 1);
        if (!(PolynomialSlope(c.coefficients, s) > 0)) {
          return Bad("the polynomial's slope is not positive at signal " +
                     Num(s));
        }
      }
      break;
    }
  }
  return OkStatus();
}

Result<Concentration> ConvertSignal(const SensorCalibration& cal,
                                    const RawSignal& signal) {
  if (auto st = ValidateCalibration(cal); !st) return Unexpected{st.error()};
  if (!std::isfinite(signal.value)) {
    return MakeError("bad_signal", "the raw signal is not a finite number");
  }
  if (signal.temperature_c && (!std::isfinite(*signal.temperature_c) ||
                               *signal.temperature_c < kMinTemperatureC ||
                               *signal.temperature_c > kMaxTemperatureC)) {
    return MakeError("bad_signal",
                     "the sensor temperature is not within -60..150 C");
  }
  if (signal.unit != cal.signal_unit) {
    return MakeError("signal_unit_mismatch",
                     "the signal is in '" + signal.unit +
                         "'; the calibration expects '" + cal.signal_unit +
                         "'");
  }
  if (signal.value < cal.signal_min || signal.value > cal.signal_max) {
    return MakeError("signal_out_of_range",
                     "a signal of " + Num(signal.value) + " " + signal.unit +
                         " is outside the sensor's " + Num(cal.signal_min) +
                         ".." + Num(cal.signal_max) +
                         ": the cell or its wiring is faulty");
  }
  const auto c = Invert(cal, signal.value, signal.temperature_c);
  if (!c) {
    return MakeError("signal_out_of_range",
                     "the calibration gives no concentration for a signal of " +
                         Num(signal.value) + " " + signal.unit);
  }
  if (!(*c <= MaxConcentration(cal.unit))) {
    // An open-ended signal range, a power law far out: the signal or its
    // calibration is absurd.
    return MakeError("signal_out_of_range",
                     "a signal of " + Num(signal.value) + " " + signal.unit +
                         " converts to " + Num(*c) + " " + cal.unit +
                         ", more than any gas reads");
  }
  Concentration out;
  out.value = std::max(0.0, *c);
  out.over_range = cal.range_max > 0 && *c > cal.range_max;
  out.below_zero = cal.range_max > 0 && *c < -0.05 * cal.range_max;
  return out;
}

Result<double> ExpectedSignal(const SensorCalibration& cal,
                              double concentration,
                              std::optional<double> temperature_c) {
  if (auto st = ValidateCalibration(cal); !st) return Unexpected{st.error()};
  if (!std::isfinite(concentration)) {
    return MakeError("bad_signal", "the concentration is not finite");
  }
  const Temperatures t = TemperaturesOf(cal, temperature_c);
  const double c = concentration * (1 + cal.span_tempco_per_k * t.delta_k);
  double s = 0;
  switch (cal.kind) {
    case CalibrationKind::kLinear:
      s = cal.zero_signal + cal.sensitivity * c;
      break;
    case CalibrationKind::kNernst:
      if (!(c > 0)) {
        return MakeError("bad_signal", "a Nernst cell has no signal at zero");
      }
      s = cal.e0_mv + cal.slope_mv_per_decade * t.ratio * std::log10(c);
      break;
    case CalibrationKind::kMoxPowerLaw:
      if (!(c > 0)) {
        return MakeError("bad_signal",
                         "the power law has no resistance at zero gas");
      }
      s = cal.r0 * cal.a * std::pow(c, cal.b);
      break;
    case CalibrationKind::kPolynomial:
      return MakeError("bad_calibration",
                       "a polynomial calibration is not inverted");
  }
  return s + cal.zero_tempco_per_k * t.delta_k;
}

Status ValidateCrossSensitivity(const CrossSensitivity& cross) {
  const size_t n = cross.gases.size();
  if (n > 16) {
    return MakeError("bad_cross_sensitivity", "at most 16 gases");
  }
  if (std::set<std::string>(cross.gases.begin(), cross.gases.end()).size() !=
      n) {
    return MakeError("bad_cross_sensitivity", "a gas is listed twice");
  }
  if (cross.k.size() != n) {
    return MakeError("bad_cross_sensitivity", "the matrix needs a row per gas");
  }
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(n, n);
  for (size_t i = 0; i < n; ++i) {
    if (cross.k[i].size() != n) {
      return MakeError("bad_cross_sensitivity",
                       "row " + cross.gases[i] + " needs a column per gas");
    }
    for (size_t j = 0; j < n; ++j) {
      const double v = cross.k[i][j];
      if (!std::isfinite(v)) {
        return MakeError("bad_cross_sensitivity", "a factor is not finite");
      }
      if (i == j && v != 0) {
        return MakeError("bad_cross_sensitivity",
                         "the diagonal (a gas on its own sensor) must be 0");
      }
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) += v;
    }
  }
  if (n > 0) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(m);
    const auto& sv = svd.singularValues();
    if (!(sv(sv.size() - 1) > 0) || sv(0) / sv(sv.size() - 1) > 1e6) {
      return MakeError("bad_cross_sensitivity",
                       "the sensors cannot be told apart: I + K is "
                       "(nearly) singular");
    }
  }
  return OkStatus();
}

Result<double> CorrectCrossSensitivity(
    const CrossSensitivity& cross, const std::string& gas,
    const std::vector<std::pair<std::string, double>>& apparent) {
  if (auto st = ValidateCrossSensitivity(cross); !st) {
    return Unexpected{st.error()};
  }
  auto index_of = [&](const std::string& g) -> std::optional<size_t> {
    const auto it = std::find(cross.gases.begin(), cross.gases.end(), g);
    if (it == cross.gases.end()) return std::nullopt;
    return static_cast<size_t>(it - cross.gases.begin());
  };
  std::vector<size_t> rows;
  std::vector<double> values;
  std::optional<double> own;
  for (const auto& [g, v] : apparent) {
    if (!std::isfinite(v)) {
      return MakeError("bad_signal", "an apparent reading is not finite");
    }
    if (g == gas) own = v;
    const auto i = index_of(g);
    if (!i) continue;  // A gas nothing cross-reacts with.
    if (std::find(rows.begin(), rows.end(), *i) != rows.end()) {
      return MakeError("bad_signal", g + " is given twice");
    }
    rows.push_back(*i);
    values.push_back(v);
  }
  if (!own) {
    return MakeError("bad_signal", "no apparent reading of " + gas);
  }
  const auto target = index_of(gas);
  if (!target) return *own;  // Nothing interferes with it.
  const auto n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd a(n);
  Eigen::Index at = 0;
  for (Eigen::Index r = 0; r < n; ++r) {
    a(r) = values[static_cast<size_t>(r)];
    if (rows[static_cast<size_t>(r)] == *target) at = r;
    for (Eigen::Index c = 0; c < n; ++c) {
      m(r, c) +=
          cross.k[rows[static_cast<size_t>(r)]][rows[static_cast<size_t>(c)]];
    }
  }
  const Eigen::VectorXd c = m.fullPivLu().solve(a);
  if (!std::isfinite(c(at))) {
    return MakeError("bad_cross_sensitivity", "the correction diverged");
  }
  return std::max(0.0, c(at));
}

Result<CalibrationFit> FitCalibration(
    const std::vector<CalibrationPoint>& points, const FitOptions& options) {
  for (size_t i = 0; i < points.size(); ++i) {
    const CalibrationPoint& p = points[i];
    if (!std::isfinite(p.signal) || !std::isfinite(p.concentration) ||
        (p.temperature_c && !std::isfinite(*p.temperature_c))) {
      return BadData("point " + std::to_string(i + 1) +
                     " has a value that is not a finite number");
    }
    if (p.concentration < 0) {
      return BadData("point " + std::to_string(i + 1) +
                     " has a negative reference concentration");
    }
  }
  SensorCalibration cal;
  cal.kind = options.kind;
  cal.signal_unit = options.signal_unit;
  cal.unit = options.unit;
  cal.reference_temperature_c = options.reference_temperature_c;
  cal.signal_min = options.signal_min;
  cal.signal_max = options.signal_max;
  cal.range_max = options.range_max;
  const double t_ref_k = options.reference_temperature_c + kKelvin;

  // The points the model can use: the logarithmic models have nothing to
  // say at zero gas (MOX uses those points for R0).
  std::vector<const CalibrationPoint*> used;
  std::vector<double> zero_resistances;
  for (const CalibrationPoint& p : points) {
    const bool log_model = options.kind == CalibrationKind::kNernst ||
                           options.kind == CalibrationKind::kMoxPowerLaw;
    if (log_model && p.concentration <= 0) {
      zero_resistances.push_back(p.signal);
      continue;
    }
    used.push_back(&p);
  }
  const size_t needed =
      options.kind == CalibrationKind::kPolynomial
          ? static_cast<size_t>(std::max(options.polynomial_degree, 1)) + 1
          : 2;
  if (used.size() < needed) {
    return BadData(std::to_string(used.size()) +
                   " usable points; the model needs at least " +
                   std::to_string(needed) +
                   (options.kind == CalibrationKind::kNernst ||
                            options.kind == CalibrationKind::kMoxPowerLaw
                        ? " above zero concentration"
                        : ""));
  }
  bool temperature_fitted = false;
  std::vector<double> x, y;
  for (const CalibrationPoint* p : used) {
    const double t_k =
        p->temperature_c.value_or(options.reference_temperature_c) + kKelvin;
    switch (options.kind) {
      case CalibrationKind::kLinear:
        x.push_back(p->concentration);
        y.push_back(p->signal);
        break;
      case CalibrationKind::kNernst:
        x.push_back(t_k / t_ref_k * std::log10(p->concentration));
        y.push_back(p->signal);
        break;
      case CalibrationKind::kMoxPowerLaw:
        x.push_back(std::log(p->concentration));
        y.push_back(p->signal);  // Divided by R0 below.
        break;
      case CalibrationKind::kPolynomial:
        x.push_back(p->signal);
        y.push_back(p->concentration);
        break;
    }
  }
  switch (options.kind) {
    case CalibrationKind::kLinear: {
      const auto line = FitLine(x, y);
      if (!line) return BadData("every point has the same concentration");
      cal.zero_signal = line->intercept;
      cal.sensitivity = line->slope;
      // Over a span of temperatures: S = z + zt dT + s C + (s st) C dT.
      // Only from a rig that held at least two temperatures with two
      // concentrations each (a field log, where gas and temperature move
      // together, does not), only with a plausible span coefficient (real
      // cells: 0.1-1 %/K), and only if it fits clearly better.
      if (options.min_temperature_span_k > 0) {
        std::map<long, std::set<double>> by_temperature;  // 1 K bins.
        for (const CalibrationPoint* p : used) {
          if (!p->temperature_c) continue;
          by_temperature[std::lround(*p->temperature_c)].insert(
              p->concentration);
        }
        std::vector<long> held;
        for (const auto& [t, levels] : by_temperature) {
          if (levels.size() >= 2) held.push_back(t);
        }
        if (held.size() >= 2 &&
            held.back() - held.front() >= options.min_temperature_span_k) {
          const auto rows = static_cast<Eigen::Index>(used.size());
          Eigen::MatrixXd a(rows, 4);
          Eigen::VectorXd b(rows);
          for (Eigen::Index r = 0; r < rows; ++r) {
            const CalibrationPoint& p = *used[static_cast<size_t>(r)];
            const double dt =
                p.temperature_c.value_or(options.reference_temperature_c) -
                options.reference_temperature_c;
            a(r, 0) = 1;
            a(r, 1) = dt;
            a(r, 2) = p.concentration;
            a(r, 3) = p.concentration * dt;
            b(r) = p.signal;
          }
          const auto qr = a.colPivHouseholderQr();
          if (qr.rank() == 4) {
            const Eigen::VectorXd c = qr.solve(b);
            SensorCalibration with = cal;
            with.zero_signal = c(0);
            with.zero_tempco_per_k = c(1);
            with.sensitivity = c(2);
            with.span_tempco_per_k = c(2) > 0 ? c(3) / c(2) : 0;
            auto rms = [&](const SensorCalibration& k) {
              double sum = 0;
              for (const CalibrationPoint* p : used) {
                const auto v = Invert(k, p->signal, p->temperature_c);
                if (!v) return std::numeric_limits<double>::infinity();
                sum += (*v - p->concentration) * (*v - p->concentration);
              }
              return std::sqrt(sum / static_cast<double>(used.size()));
            };
            if (c(2) > 0 && std::abs(with.span_tempco_per_k) <= 0.01 &&
                std::isfinite(with.zero_tempco_per_k) &&
                rms(with) < 0.9 * rms(cal)) {
              cal = with;
              temperature_fitted = true;
            }
          }
        }
      }
      break;
    }
    case CalibrationKind::kNernst: {
      const auto line = FitLine(x, y);
      if (!line) return BadData("every point has the same concentration");
      cal.e0_mv = line->intercept;
      cal.slope_mv_per_decade = line->slope;
      break;
    }
    case CalibrationKind::kMoxPowerLaw: {
      double r0 = options.r0;
      if (r0 <= 0 && !zero_resistances.empty()) {
        r0 = 0;
        for (double r : zero_resistances) r0 += r;
        r0 /= static_cast<double>(zero_resistances.size());
      }
      if (r0 <= 0) r0 = 1;
      for (double& v : y) {
        if (!(v > 0)) return BadData("a resistance is not positive");
        v = std::log(v / r0);
      }
      const auto line = FitLine(x, y);
      if (!line) return BadData("every point has the same concentration");
      cal.r0 = r0;
      cal.a = std::exp(line->intercept);
      cal.b = line->slope;
      break;
    }
    case CalibrationKind::kPolynomial: {
      const int degree = options.polynomial_degree;
      if (degree < 1 || degree > 5) {
        return BadData("the polynomial degree must be 1 to 5");
      }
      // Columns scaled by the largest signal's powers, for conditioning.
      double scale = 0;
      for (double s : x) scale = std::max(scale, std::abs(s));
      if (!(scale > 0)) return BadData("every signal is zero");
      const auto rows = static_cast<Eigen::Index>(x.size());
      Eigen::MatrixXd a(rows, degree + 1);
      Eigen::VectorXd b(rows);
      for (Eigen::Index r = 0; r < rows; ++r) {
        const double u = x[static_cast<size_t>(r)] / scale;
        double p = 1;
        for (int k = 0; k <= degree; ++k) {
          a(r, k) = p;
          p *= u;
        }
        b(r) = y[static_cast<size_t>(r)];
      }
      const auto qr = a.colPivHouseholderQr();
      if (qr.rank() < degree + 1) {
        return BadData("too few distinct signals for degree " +
                       std::to_string(degree));
      }
      const Eigen::VectorXd c = qr.solve(b);
      cal.coefficients.clear();
      for (int k = 0; k <= degree; ++k) {
        cal.coefficients.push_back(c(k) / std::pow(scale, k));
      }
      break;
    }
  }
  if (auto st = ValidateCalibration(cal); !st) {
    return BadData("the fit is not a usable calibration: " +
                   st.error().message);
  }
  CalibrationFit fit;
  fit.points = used.size();
  fit.temperature_fitted = temperature_fitted;
  double mean = 0;
  for (const CalibrationPoint* p : used) mean += p->concentration;
  mean /= static_cast<double>(used.size());
  double ss_res = 0, ss_tot = 0;
  for (const CalibrationPoint* p : used) {
    const auto c = Invert(cal, p->signal, p->temperature_c);
    if (!c) return BadData("the fit gives no reading for a point's signal");
    const double e = *c - p->concentration;
    fit.residuals.push_back(e);
    ss_res += e * e;
    ss_tot += (p->concentration - mean) * (p->concentration - mean);
    fit.max_abs_residual = std::max(fit.max_abs_residual, std::abs(e));
  }
  fit.rms_residual = std::sqrt(ss_res / static_cast<double>(used.size()));
  fit.r_squared = ss_tot > 0 ? 1 - ss_res / ss_tot : 0;
  fit.calibration = std::move(cal);
  return fit;
}

Result<StepResponse> MeasureStepResponse(const std::vector<double>& t_s,
                                         const std::vector<double>& signal,
                                         double step_time_s) {
  if (t_s.size() != signal.size()) {
    return MakeError("bad_step_data", "times and signals differ in number");
  }
  if (!std::isfinite(step_time_s)) {
    return MakeError("bad_step_data", "the step time is not finite");
  }
  for (size_t i = 0; i < t_s.size(); ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(signal[i])) {
      return MakeError("bad_step_data",
                       "sample " + std::to_string(i + 1) + " is not finite");
    }
    if (i > 0 && !(t_s[i] > t_s[i - 1])) {
      return MakeError("bad_step_data", "times must rise, sample by sample");
    }
  }
  const size_t first_after = static_cast<size_t>(
      std::lower_bound(t_s.begin(), t_s.end(), step_time_s) - t_s.begin());
  const size_t after = t_s.size() - first_after;
  if (first_after < 2 || after < 10) {
    return MakeError("bad_step_data",
                     "need at least 2 samples before the step and 10 after");
  }
  StepResponse out;
  out.samples_after = after;
  double noise = 0;
  for (size_t i = 0; i < first_after; ++i) out.baseline += signal[i];
  out.baseline /= static_cast<double>(first_after);
  for (size_t i = 0; i < first_after; ++i) {
    noise += (signal[i] - out.baseline) * (signal[i] - out.baseline);
  }
  noise = std::sqrt(noise / static_cast<double>(first_after));
  const size_t tail = std::max<size_t>(2, after / 5);
  for (size_t i = t_s.size() - tail; i < t_s.size(); ++i) {
    out.final_value += signal[i];
  }
  out.final_value /= static_cast<double>(tail);
  const double delta = out.final_value - out.baseline;
  if (!(std::abs(delta) > 10 * noise) || delta == 0) {
    return MakeError("bad_step_data",
                     "the step changes the signal by less than ten times "
                     "its noise before the step");
  }
  auto crossing = [&](double fraction) {
    const double level = out.baseline + fraction * delta;
    for (size_t i = first_after; i < t_s.size(); ++i) {
      if ((signal[i] - level) * delta >= 0) {
        const double s0 = signal[i - 1], t0 = t_s[i - 1];
        const double s1 = signal[i], t1 = t_s[i];
        double t = t1;
        if (s1 != s0) t = t0 + (level - s0) / (s1 - s0) * (t1 - t0);
        return std::max(0.0, std::clamp(t, t0, t1) - step_time_s);
      }
    }
    return t_s.back() - step_time_s;
  };
  out.t10_s = crossing(0.1);
  out.t63_s = crossing(1 - std::exp(-1.0));
  out.t90_s = crossing(0.9);
  return out;
}

}  // namespace canary::mapping
