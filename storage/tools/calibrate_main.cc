// canary-calibrate: gas sensor calibration for the station's database.
//   fit      a model fitted to a rig's CSV (signal against reference
//            concentration), or to the robot's stored raw signals beside a
//            reference instrument's log; parameters, residuals and t90;
//            with --db, stored as the sensor's next calibration version,
//            and with --apply-to-history, history recomputed through it
//   t90      the response times of a step in a CSV of time and signal
//   bump     a bump test's result, recorded
//   apply    stored readings recomputed through a calibration (old values
//            kept as revisions)
//   compare  a sensor's stored readings against a reference instrument's
//            log: lag, bias, RMSE, correlation, drift
//   list     calibrations and events
// Bad input stops the tool with a clear message and exit status 1, and
// nothing is written.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/time.h"
#include "mapping/gas/csv_table.h"
#include "mapping/gas/reference_comparison.h"
#include "mapping/gas/sensor_calibration.h"
#include "storage/sensor_store.h"

namespace {

using namespace canary;  // NOLINT(build/namespaces): a tool.
using Json = nlohmann::json;

constexpr const char* kUsage = R"(usage: canary-calibrate COMMAND [options]

  fit --model linear|nernst|mox_power_law|polynomial
      (--csv RIG.csv | --db PATH --robot R --sensor S --reference-csv REF.csv)
      [--degree N] [--signal-unit U] [--unit U] [--r0 R]
      [--signal-min S] [--signal-max S] [--range-max C]
      [--reference-temperature C]  (of the model's slope; default 25)
      [--no-temperature-fit]  (a linear rig run at two or more temperatures
                       otherwise also gives the temperature coefficients)
      [--step-time S [--step-csv STEP.csv]]  (t10, t63 and t90 of the
                       reading, from the rig CSV's time_s and signal columns
                       or STEP.csv's, through the fitted calibration)
      [--json OUT]
      to store it: --db PATH --robot R --sensor S --gas G --by NAME
      [--reference-gas TEXT] [--cross GAS=K,GAS=K] [--note TEXT]
      [--apply-to-history [--from ISO] [--to ISO]]
    RIG.csv: a header and rows; columns signal (or raw), reference (or
    concentration), optional temperature_c and time_s.
    REF.csv (a reference instrument's log): time (ISO 8601 or Unix seconds)
    and value; each stored raw signal of the sensor within the log's span
    is paired with the log interpolated at its time.
  t90 --csv STEP.csv --step-time S
    STEP.csv: columns time_s (or t_s) and signal (or value); times the
    column as it is (a raw signal, or readings).
  bump --db PATH --robot R --sensor S --gas G --applied C --response C
      --by NAME [--tolerance-pct P (default 20)] [--time-to-alarm-s S]
      [--passed yes|no (default: the response within the tolerance)]
      [--time ISO (default now)] [--note TEXT]
  apply --db PATH --calibration ID [--from ISO] [--to ISO]
  compare --db PATH --robot R --sensor S --reference-csv REF.csv
      [--max-lag-s S (default 120)] [--json OUT]
  list --db PATH [--robot R] [--sensor S]
)";

const std::set<std::string> kOptions = {"--model",
                                        "--csv",
                                        "--db",
                                        "--robot",
                                        "--sensor",
                                        "--reference-csv",
                                        "--degree",
                                        "--signal-unit",
                                        "--unit",
                                        "--r0",
                                        "--signal-min",
                                        "--signal-max",
                                        "--range-max",
                                        "--step-time",
                                        "--json",
                                        "--gas",
                                        "--by",
                                        "--reference-gas",
                                        "--cross",
                                        "--note",
                                        "--apply-to-history",
                                        "--from",
                                        "--to",
                                        "--applied",
                                        "--response",
                                        "--tolerance-pct",
                                        "--time-to-alarm-s",
                                        "--passed",
                                        "--time",
                                        "--calibration",
                                        "--max-lag-s",
                                        "--reference-temperature",
                                        "--no-temperature-fit",
                                        "--step-csv"};

class Args {
 public:
  static std::optional<Args> Parse(int argc, char** argv, int first) {
    Args a;
    for (int i = first; i < argc; ++i) {
      const std::string key = argv[i];
      if (key.rfind("--", 0) != 0 || !kOptions.count(key)) {
        std::cerr << "canary-calibrate: unknown option '" << key
                  << "' (see --help)\n";
        return std::nullopt;
      }
      if (key == "--apply-to-history" || key == "--no-temperature-fit") {
        a.values_[key] = "yes";
        continue;
      }
      if (i + 1 >= argc) {
        std::cerr << "canary-calibrate: " << key << " needs a value\n";
        return std::nullopt;
      }
      a.values_[key] = argv[++i];
    }
    return a;
  }
  bool Has(const std::string& key) const { return values_.count(key) > 0; }
  std::string Text(const std::string& key, std::string fallback = "") const {
    const auto it = values_.find(key);
    return it == values_.end() ? fallback : it->second;
  }
  // Exits on a missing required option.
  std::string Need(const std::string& key) const {
    if (!Has(key)) Fail(key + " is required (see --help)");
    return Text(key);
  }
  double Number(const std::string& key, double fallback) const {
    if (!Has(key)) return fallback;
    const std::string& text = values_.at(key);
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(text, &used);
    } catch (...) {
      used = 0;
    }
    if (used != text.size() || !std::isfinite(v)) {
      Fail(key + " takes a number, not '" + text + "'");
    }
    return v;
  }
  std::optional<Time> TimeOf(const std::string& key) const {
    if (!Has(key)) return std::nullopt;
    const auto t = ParseIso8601(values_.at(key));
    if (!t)
      Fail(key + " takes an ISO 8601 UTC time, like 2026-12-22T10:00:00Z");
    return t;
  }
  [[noreturn]] static void Fail(const std::string& why) {
    std::cerr << "canary-calibrate: " << why << "\n";
    std::exit(1);
  }

 private:
  std::map<std::string, std::string> values_;
};

Time Now() {
  return std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
}

template <typename T>
T Must(Result<T> r, const std::string& what) {
  if (!r) Args::Fail(what + ": " + r.error().message);
  return std::move(*r);
}

mapping::CsvTable ReadTable(const std::string& path,
                            const std::vector<mapping::CsvColumn>& columns) {
  std::ifstream in(path);
  if (!in) Args::Fail("cannot read " + path);
  auto table = mapping::ReadCsvTable(in, columns);
  if (!table) Args::Fail(path + ": " + table.error().message);
  return std::move(*table);
}

std::vector<mapping::TimedValue> ReadReference(const std::string& path) {
  const auto t =
      ReadTable(path, {{{"time", "t_s", "time_s"}, true},
                       {{"value", "concentration", "reference"}, true}});
  std::vector<mapping::TimedValue> out;
  for (size_t i = 0; i < t.rows; ++i) {
    out.push_back({t.values[0][i], t.values[1][i]});
  }
  for (size_t i = 1; i < out.size(); ++i) {
    if (out[i].t_s < out[i - 1].t_s) {
      Args::Fail(path + ": row " + std::to_string(i + 1) +
                 " is earlier than the row before it; sort the log by time");
    }
  }
  return out;
}

storage::SensorStore OpenStore(const Args& args) {
  return Must(storage::SensorStore::Open(args.Need("--db")), "database");
}

// The sensor's stored readings with a raw signal over the reference's span.
std::vector<storage::GasReadingRecord> StoredReadings(
    storage::SensorStore& store, const std::string& robot,
    const std::string& sensor, double from_s, double to_s) {
  std::vector<storage::GasReadingRecord> out;
  storage::GasReadingQuery q;
  q.robot = robot;
  q.sensor_id = sensor;
  q.from = FromUnixSeconds(from_s);
  q.to = FromUnixSeconds(to_s + 1e-3);
  q.limit = 100'000;
  while (true) {
    auto page = Must(store.ListReadings(q), "readings");
    if (page.empty()) break;
    q.after_id = page.back().id;
    for (auto& r : page) out.push_back(std::move(r));
  }
  return out;
}

Json ModelJson(const mapping::SensorCalibration& m) {
  return Json::parse(storage::CalibrationModelJson(m));
}

void PrintModel(const mapping::SensorCalibration& m) {
  std::cout << "model " << mapping::CalibrationKindName(m.kind) << " ("
            << m.signal_unit << " -> " << m.unit << ")\n";
  if (m.zero_tempco_per_k != 0 || m.span_tempco_per_k != 0) {
    std::cout << "  temperature   zero " << m.zero_tempco_per_k << " "
              << m.signal_unit << "/K, span " << 100 * m.span_tempco_per_k
              << " %/K about " << m.reference_temperature_c << " C\n";
  }
  switch (m.kind) {
    case mapping::CalibrationKind::kLinear:
      std::cout << "  zero signal   " << m.zero_signal << " " << m.signal_unit
                << "\n  sensitivity   " << m.sensitivity << " " << m.signal_unit
                << " per " << m.unit << "\n";
      break;
    case mapping::CalibrationKind::kNernst:
      std::cout << "  E0            " << m.e0_mv << " mV at 1 " << m.unit
                << "\n  slope         " << m.slope_mv_per_decade
                << " mV per decade at " << m.reference_temperature_c
                << " C (59.16/n in theory: n = " << std::setprecision(3)
                << mapping::NernstSlopeMvPerDecade(
                       m.reference_temperature_c + 273.15, 1) /
                       m.slope_mv_per_decade
                << std::setprecision(6) << ")\n";
      break;
    case mapping::CalibrationKind::kMoxPowerLaw:
      std::cout << "  Rs/R0 = a C^b: R0 " << m.r0 << " " << m.signal_unit
                << ", a " << m.a << ", b " << m.b << "\n";
      break;
    case mapping::CalibrationKind::kPolynomial:
      std::cout << "  C =";
      for (size_t k = 0; k < m.coefficients.size(); ++k) {
        std::cout << (k ? " + " : " ") << m.coefficients[k];
        if (k) std::cout << " S^" << k;
      }
      std::cout << "\n";
      break;
  }
}

void WriteJson(const Args& args, const Json& j) {
  if (!args.Has("--json")) return;
  std::ofstream out(args.Text("--json"));
  out << j.dump(2) << "\n";
  if (!out) Args::Fail("cannot write " + args.Text("--json"));
  std::cout << "wrote " << args.Text("--json") << "\n";
}

std::vector<std::pair<std::string, double>> ParseCross(const std::string& s) {
  std::vector<std::pair<std::string, double>> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      Args::Fail("--cross takes GAS=FACTOR pairs, like H2=0.2,H2S=0.3");
    }
    size_t used = 0;
    double k = 0;
    try {
      k = std::stod(item.substr(eq + 1), &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != item.size() - eq - 1 || !std::isfinite(k)) {
      Args::Fail("--cross: '" + item + "' has no number after '='");
    }
    out.emplace_back(item.substr(0, eq), k);
  }
  return out;
}

int Recompute(storage::SensorStore& store, int64_t calibration_id,
              const Args& args) {
  const auto result =
      Must(store.RecomputeReadings(calibration_id, args.TimeOf("--from"),
                                   args.TimeOf("--to"), Now(),
                                   [](int64_t done) {
                                     std::cerr << "\r  recomputed " << done
                                               << " readings..." << std::flush;
                                   }),
           "recomputing history");
  std::cerr << "\r";
  std::cout << "history: " << result.recomputed
            << " readings recomputed through calibration " << calibration_id
            << " (old values kept as revisions), " << result.skipped
            << " skipped (no raw signal the calibration accepts)\n";
  return 0;
}

int Fit(const Args& args) {
  const auto kind = mapping::ParseCalibrationKind(args.Need("--model"));
  if (!kind) {
    Args::Fail("--model is linear, nernst, mox_power_law or polynomial");
  }
  mapping::FitOptions options;
  options.kind = *kind;
  const bool potentiometric = *kind == mapping::CalibrationKind::kNernst;
  const bool mox = *kind == mapping::CalibrationKind::kMoxPowerLaw;
  options.signal_unit = args.Text("--signal-unit", potentiometric ? "mV"
                                                   : mox          ? "kohm"
                                                                  : "uA");
  options.unit = args.Text("--unit", "ppm");
  const double degree = args.Number("--degree", 2);
  if (degree < 1 || degree > 5 || degree != std::floor(degree)) {
    Args::Fail("--degree is 1 to 5");
  }
  options.polynomial_degree = static_cast<int>(degree);
  options.r0 = args.Number("--r0", 0);
  options.signal_min = args.Number("--signal-min", options.signal_min);
  options.signal_max = args.Number("--signal-max", options.signal_max);
  options.range_max = args.Number("--range-max", 0);

  options.reference_temperature_c =
      args.Number("--reference-temperature", options.reference_temperature_c);
  if (args.Has("--no-temperature-fit")) options.min_temperature_span_k = 0;
  std::vector<mapping::CalibrationPoint> points;
  std::optional<mapping::StepResponse> step;
  // A recorded step (time, signal), measured as readings once fitted.
  std::vector<double> step_t, step_signal;
  std::string source;
  if (args.Has("--csv")) {
    source = args.Text("--csv");
    const auto t = ReadTable(source, {{{"signal", "raw"}, true},
                                      {{"reference", "concentration"}, true},
                                      {{"temperature_c"}, false},
                                      {{"time_s", "t_s"}, false}});
    for (size_t i = 0; i < t.rows; ++i) {
      mapping::CalibrationPoint p{t.values[0][i], t.values[1][i], {}};
      if (t.present[2] && std::isfinite(t.values[2][i])) {
        p.temperature_c = t.values[2][i];
      }
      points.push_back(p);
    }
    if (args.Has("--step-time") && !args.Has("--step-csv")) {
      if (!t.present[3]) Args::Fail("--step-time needs a time_s column");
      step_t = t.values[3];
      step_signal = t.values[0];
    }
  } else if (args.Has("--reference-csv")) {
    source = args.Text("--reference-csv");
    const auto reference = ReadReference(source);
    storage::SensorStore store = OpenStore(args);
    for (const auto& r :
         StoredReadings(store, args.Need("--robot"), args.Need("--sensor"),
                        reference.front().t_s, reference.back().t_s)) {
      if (!r.raw_value) continue;
      if (r.raw_unit != options.signal_unit) {
        Args::Fail("stored signals are in " + r.raw_unit + ", not " +
                   options.signal_unit + " (--signal-unit)");
      }
      const double t = ToUnixSeconds(r.time);
      // The log interpolated at the reading's time.
      const auto after =
          std::lower_bound(reference.begin(), reference.end(), t,
                           [](const mapping::TimedValue& v, double time) {
                             return v.t_s < time;
                           });
      if (after == reference.end() || after == reference.begin()) continue;
      const auto before = after - 1;
      const double f = (t - before->t_s) / (after->t_s - before->t_s);
      points.push_back({*r.raw_value,
                        before->value + f * (after->value - before->value),
                        r.temperature_c});
    }
    std::cout << points.size() << " stored raw signals paired with " << source
              << "\n";
  } else {
    Args::Fail("fit needs --csv RIG.csv or --reference-csv REF.csv");
  }
  if (args.Has("--step-csv")) {
    // The response time from a separate recording of one step.
    const std::string path = args.Text("--step-csv");
    const auto t = ReadTable(
        path, {{{"time_s", "t_s"}, true}, {{"signal", "value", "raw"}, true}});
    step_t = t.values[0];
    step_signal = t.values[1];
  }
  const auto fit = Must(mapping::FitCalibration(points, options), source);
  if (!step_t.empty()) {
    // t90 is of the reading, as detector standards time it: a Nernstian
    // voltage, logarithmic in the gas, is at 90 % of its change long before
    // the concentration is.
    std::vector<double> reading;
    for (double signal : step_signal) {
      const auto c = mapping::ConvertSignal(
          fit.calibration, {signal, fit.calibration.signal_unit, {}});
      if (!c)
        Args::Fail("the step's signal " + std::to_string(signal) + ": " +
                   c.error().message);
      reading.push_back(c->value);
    }
    step = Must(mapping::MeasureStepResponse(step_t, reading,
                                             args.Number("--step-time", 0)),
                "t90");
  }
  PrintModel(fit.calibration);
  std::cout << "fit over " << fit.points << " points: RMS residual "
            << fit.rms_residual << " " << options.unit << ", largest "
            << fit.max_abs_residual << ", R^2 " << std::setprecision(5)
            << fit.r_squared << std::setprecision(6) << "\n";
  if (step) {
    std::cout << "step response: t10 " << step->t10_s << " s, t63 (tau) "
              << step->t63_s << " s, t90 " << step->t90_s << " s\n";
  }
  Json report{{"model", ModelJson(fit.calibration)},
              {"points", fit.points},
              {"rms_residual", fit.rms_residual},
              {"max_abs_residual", fit.max_abs_residual},
              {"r_squared", fit.r_squared},
              {"temperature_fitted", fit.temperature_fitted},
              {"residuals", fit.residuals}};
  if (step) {
    report["t10_s"] = step->t10_s;
    report["t63_s"] = step->t63_s;
    report["t90_s"] = step->t90_s;
  }
  if (args.Has("--db") && args.Has("--gas")) {
    storage::SensorStore store = OpenStore(args);
    storage::CalibrationRecord record;
    record.robot = args.Need("--robot");
    record.sensor_id = args.Need("--sensor");
    record.gas = args.Need("--gas");
    record.created_by = args.Need("--by");
    record.model = fit.calibration;
    record.created = Now();
    record.reference_gas = args.Text("--reference-gas", source);
    double top = 0;
    for (const auto& p : points) top = std::max(top, p.concentration);
    record.reference_concentration = top;
    record.fit_rms = fit.rms_residual;
    record.fit_points = static_cast<int64_t>(fit.points);
    record.t90_s = step ? step->t90_s : 0;
    record.note = args.Text("--note");
    if (args.Has("--cross")) {
      record.cross_sensitivity = ParseCross(args.Text("--cross"));
    }
    const auto stored =
        Must(store.InsertCalibration(record), "storing the calibration");
    std::cout << "stored as calibration " << stored.id << ", version "
              << stored.version << " of " << stored.robot << "/"
              << stored.sensor_id << "\n";
    report["calibration_id"] = stored.id;
    report["version"] = stored.version;
    if (args.Has("--apply-to-history")) Recompute(store, stored.id, args);
  } else if (args.Has("--apply-to-history")) {
    Args::Fail("--apply-to-history needs --db, --robot, --sensor, --gas");
  } else if (args.Has("--db") && args.Has("--csv")) {
    Args::Fail(
        "--db stores the fit only with --robot, --sensor, --gas and --by");
  } else if (args.Has("--db")) {
    std::cout << "not stored: --gas (with --robot, --sensor, --by) stores it\n";
  }
  WriteJson(args, report);
  return 0;
}

int T90(const Args& args) {
  const std::string path = args.Need("--csv");
  const auto t = ReadTable(
      path, {{{"time_s", "t_s"}, true}, {{"signal", "value", "raw"}, true}});
  const auto step = Must(
      mapping::MeasureStepResponse(t.values[0], t.values[1],
                                   args.Number("--step-time", std::nan(""))),
      path);
  std::cout << "baseline " << step.baseline << ", final " << step.final_value
            << "\nt10 " << step.t10_s << " s, t63 (tau) " << step.t63_s
            << " s, t90 " << step.t90_s << " s\n";
  return 0;
}

int Bump(const Args& args) {
  storage::SensorEventRecord e;
  e.robot = args.Need("--robot");
  e.sensor_id = args.Need("--sensor");
  e.type = "bump";
  e.gas = args.Need("--gas");
  e.applied_concentration = args.Number("--applied", std::nan(""));
  e.response = args.Number("--response", std::nan(""));
  if (!args.Has("--applied") || !args.Has("--response")) {
    Args::Fail("bump needs --applied and --response");
  }
  e.tolerance_pct = args.Number("--tolerance-pct", 20);
  e.time_to_alarm_s = args.Number("--time-to-alarm-s", 0);
  e.by = args.Need("--by");
  e.note = args.Text("--note");
  e.time = args.TimeOf("--time").value_or(Now());
  const bool within = std::abs(e.response - e.applied_concentration) <=
                      e.tolerance_pct / 100 * e.applied_concentration;
  const std::string passed = args.Text("--passed", within ? "yes" : "no");
  if (passed != "yes" && passed != "no") Args::Fail("--passed is yes or no");
  e.passed = passed == "yes";
  storage::SensorStore store = OpenStore(args);
  const int64_t id = Must(store.InsertEvent(e), "storing the bump test");
  std::cout << "bump test " << id << " of " << e.robot << "/" << e.sensor_id
            << ": " << (e.passed ? "passed" : "FAILED") << " (read "
            << e.response << " of " << e.applied_concentration << ", "
            << (within ? "within" : "outside") << " " << e.tolerance_pct
            << " %)\n";
  return 0;
}

int Apply(const Args& args) {
  storage::SensorStore store = OpenStore(args);
  const double id = args.Number("--calibration", -1);
  if (!(id > 0) || id != std::floor(id)) {
    Args::Fail("--calibration takes a calibration id");
  }
  return Recompute(store, static_cast<int64_t>(id), args);
}

int Compare(const Args& args) {
  const auto reference = ReadReference(args.Need("--reference-csv"));
  storage::SensorStore store = OpenStore(args);
  const std::string robot = args.Need("--robot");
  const std::string sensor = args.Need("--sensor");
  std::vector<mapping::TimedValue> series;
  const double margin = args.Number("--max-lag-s", 120);
  for (const auto& r :
       StoredReadings(store, robot, sensor, reference.front().t_s - margin,
                      reference.back().t_s + margin)) {
    series.push_back({ToUnixSeconds(r.time), r.value});
  }
  mapping::ReferenceComparisonOptions options;
  options.max_lag_s = margin;
  const auto c = Must(mapping::CompareWithReference(series, reference, options),
                      "comparison");
  std::cout << robot << "/" << sensor << " against "
            << args.Text("--reference-csv") << ", " << c.pairs << " pairs over "
            << c.span_s / 60 << " min\n"
            << "  lag          " << c.lag_s << " s (the sensor later)\n"
            << "  bias         " << c.bias << "\n"
            << "  RMSE         " << c.rmse << " (" << c.rmse_at_zero_lag
            << " without the lag)\n"
            << "  correlation  " << c.correlation << "\n"
            << "  drift        " << c.drift_per_hour << " per hour ("
            << c.drift_over_span << " over the span)\n";
  Json pairs = Json::array();
  for (const auto& p : c.compared)
    pairs.push_back({p.t_s, p.sensor, p.reference});
  WriteJson(args, {{"robot", robot},
                   {"sensor_id", sensor},
                   {"lag_s", c.lag_s},
                   {"pairs", c.pairs},
                   {"bias", c.bias},
                   {"rmse", c.rmse},
                   {"rmse_at_zero_lag", c.rmse_at_zero_lag},
                   {"correlation", c.correlation},
                   {"drift_per_hour", c.drift_per_hour},
                   {"drift_over_span", c.drift_over_span},
                   {"span_s", c.span_s},
                   {"series", std::move(pairs)}});
  return 0;
}

int List(const Args& args) {
  storage::SensorStore store = OpenStore(args);
  const std::string robot = args.Text("--robot");
  const std::string sensor = args.Text("--sensor");
  for (const auto& c : Must(store.ActiveCalibrations(), "calibrations")) {
    if ((!robot.empty() && c.robot != robot) ||
        (!sensor.empty() && c.sensor_id != sensor)) {
      continue;
    }
    std::cout << c.robot << "/" << c.sensor_id << " " << c.gas
              << ": calibration " << c.id << " v" << c.version << " by "
              << c.created_by << " on " << FormatIso8601(c.created) << ", "
              << mapping::CalibrationKindName(c.model.kind) << ", RMS "
              << c.fit_rms << " " << c.model.unit << "\n";
  }
  for (const auto& e : Must(store.ListEvents(robot, sensor, 50), "events")) {
    std::cout << FormatIso8601(e.time) << "  " << e.robot << "/" << e.sensor_id
              << "  " << e.type << " " << (e.passed ? "passed" : "FAILED");
    if (e.type == "bump") {
      std::cout << " (" << e.response << " of " << e.applied_concentration
                << " " << e.gas << ")";
    }
    std::cout << (e.by.empty() ? "" : " by " + e.by) << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" ||
      std::string(argv[1]) == "-h") {
    std::cout << kUsage;
    return argc < 2 ? 1 : 0;
  }
  const std::string command = argv[1];
  const auto args = Args::Parse(argc, argv, 2);
  if (!args) return 1;
  if (command == "fit") return Fit(*args);
  if (command == "t90") return T90(*args);
  if (command == "bump") return Bump(*args);
  if (command == "apply") return Apply(*args);
  if (command == "compare") return Compare(*args);
  if (command == "list") return List(*args);
  std::cerr << "canary-calibrate: unknown command '" << command
            << "' (see --help)\n";
  return 1;
}
