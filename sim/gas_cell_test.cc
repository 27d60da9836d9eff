#include "sim/gas_cell.h"

#include <gtest/gtest.h>

#include <sstream>

#include "mapping/gas/csv_table.h"

namespace canary::sim {
namespace {

TEST(GasCellTest, SignalsFollowTheCellsPhysics) {
  for (const std::string& gas : SimulatedCellGases()) {
    GasCellSpec spec = SimulatedCell(gas, 0.5);
    spec.signal_noise = 0;
    spec.zero_drift_per_h = 0;
    spec.cross.clear();
    GasCell cell(spec, 1);
    for (double c : {0.5, 2.0, 4.0}) {
      const CellSignal s = cell.Signal(c, {}, 0, 14);
      const auto back =
          mapping::ConvertSignal(spec.truth, {s.value, s.unit, 14.0});
      ASSERT_TRUE(back) << gas << ": " << back.error().message;
      EXPECT_NEAR(back->value, c, 1e-9 * c) << gas;
    }
  }
  // The Nernst cell: a decade of methane is 29.1 mV at 20 C (n = 2) and
  // more when warmer.
  GasCellSpec ch4 = SimulatedCell("CH4", 0);
  ch4.signal_noise = 0;
  ch4.zero_drift_per_h = 0;
  GasCell cell(ch4, 1);
  EXPECT_NEAR(
      cell.Signal(1.0, {}, 0, 20).value - cell.Signal(0.1, {}, 0, 20).value,
      29.09, 0.01);
  EXPECT_GT(
      cell.Signal(1.0, {}, 0, 40).value - cell.Signal(0.1, {}, 0, 40).value,
      29.09 * 1.06);
}

TEST(GasCellTest, DriftAndCrossSensitivity) {
  GasCellSpec co = SimulatedCell("CO", 0);
  co.signal_noise = 0;
  GasCell cell(co, 1);
  const double clean = cell.Signal(0, {}, 0, 20).value;
  // 40 ppm of H2S reads as 10 ppm of CO.
  EXPECT_NEAR(cell.Signal(0, {{"H2S", 40}}, 0, 20).value - clean, 0.7, 1e-9);
  // Two hours of zero drift.
  EXPECT_NEAR(cell.Signal(0, {}, 7200, 20).value - clean, 0.01, 1e-9);
}

// The rig session a calibration is fitted to: the fit finds the cell's
// true transfer.
TEST(GasCellTest, ARigSessionFitsTheTrueTransfer) {
  const GasCellSpec h2s = SimulatedCell("H2S", -0.7);
  std::istringstream in(CalibrationRigCsv(h2s, {10, 25, 50}, 90, 5, 20, 3));
  const auto t = mapping::ReadCsvTable(
      in,
      {{{"signal"}, true}, {{"reference"}, true}, {{"temperature_c"}, true}});
  ASSERT_TRUE(t) << t.error().message;
  std::vector<mapping::CalibrationPoint> points;
  for (size_t i = 0; i < t->rows; ++i) {
    points.push_back({t->values[0][i], t->values[1][i], t->values[2][i]});
  }
  const auto fit = mapping::FitCalibration(points, {});
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->calibration.sensitivity, h2s.truth.sensitivity,
              0.005 * h2s.truth.sensitivity);
  EXPECT_NEAR(fit->calibration.zero_signal, h2s.truth.zero_signal, 0.05);

  const GasCellSpec ch4 = SimulatedCell("CH4", 0.3);
  std::istringstream in2(CalibrationRigCsv(ch4, {0.5, 1, 2.5}, 90, 3, 20, 4));
  const auto t2 = mapping::ReadCsvTable(
      in2,
      {{{"signal"}, true}, {{"reference"}, true}, {{"temperature_c"}, true}});
  ASSERT_TRUE(t2);
  points.clear();
  for (size_t i = 0; i < t2->rows; ++i) {
    points.push_back({t2->values[0][i], t2->values[1][i], t2->values[2][i]});
  }
  mapping::FitOptions o;
  o.kind = mapping::CalibrationKind::kNernst;
  o.signal_unit = "mV";
  o.unit = "%vol";
  o.reference_temperature_c = 20;
  const auto fit2 = mapping::FitCalibration(points, o);
  ASSERT_TRUE(fit2) << fit2.error().message;
  EXPECT_NEAR(fit2->calibration.slope_mv_per_decade,
              ch4.truth.slope_mv_per_decade, 0.3);
  EXPECT_NEAR(fit2->calibration.e0_mv, ch4.truth.e0_mv, 0.3);
}

}  // namespace
}  // namespace canary::sim
