#include "mapping/gas/sensor_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace canary::mapping {
namespace {

SensorCalibration Amperometric() {  // A CO cell: 70 nA per ppm.
  SensorCalibration c;
  c.kind = CalibrationKind::kLinear;
  c.signal_unit = "uA";
  c.unit = "ppm";
  c.zero_signal = 0.4;
  c.sensitivity = 0.07;
  c.signal_min = -5;
  c.signal_max = 100;
  c.range_max = 1000;
  return c;
}

SensorCalibration Potentiometric() {  // An SO2 cell, n = 2.
  SensorCalibration c;
  c.kind = CalibrationKind::kNernst;
  c.signal_unit = "mV";
  c.e0_mv = 120;
  c.slope_mv_per_decade = NernstSlopeMvPerDecade(298.15, 2);
  return c;
}

SensorCalibration Mox() {  // Resistance falls with CH4: b < 0.
  SensorCalibration c;
  c.kind = CalibrationKind::kMoxPowerLaw;
  c.signal_unit = "kohm";
  c.unit = "ppm";
  c.r0 = 40;
  c.a = 3.5;
  c.b = -0.45;
  return c;
}

TEST(SensorCalibrationTest, NernstSlopeIs59Point16OverNAt25C) {
  EXPECT_NEAR(NernstSlopeMvPerDecade(298.15, 1), 59.16, 0.005);
  EXPECT_NEAR(NernstSlopeMvPerDecade(298.15, 2), 29.58, 0.005);
  EXPECT_NEAR(NernstSlopeMvPerDecade(298.15, 4), 14.79, 0.005);
  // Proportional to the absolute temperature.
  EXPECT_NEAR(
      NernstSlopeMvPerDecade(373.15, 1) / NernstSlopeMvPerDecade(298.15, 1),
      373.15 / 298.15, 1e-12);
}

// A decade of gas moves a potentiometric cell's voltage by the slope, and
// by more when it is warmer.
TEST(SensorCalibrationTest, ANernstCellMovesBySlopePerDecade) {
  const SensorCalibration c = Potentiometric();
  const double e1 = *ExpectedSignal(c, 1.0);
  const double e10 = *ExpectedSignal(c, 10.0);
  EXPECT_NEAR(e1, 120, 1e-12);
  EXPECT_NEAR(e10 - e1, 29.58, 0.005);
  const double hot =
      *ExpectedSignal(c, 10.0, 75.0) - *ExpectedSignal(c, 1.0, 75.0);
  EXPECT_NEAR(hot, 29.58 * (348.15 / 298.15), 0.01);
  // And the voltage read back at that temperature is the gas again.
  const auto back =
      ConvertSignal(c, {*ExpectedSignal(c, 10.0, 75.0), "mV", 75.0});
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->value, 10.0, 1e-9);
  // Read at the wrong temperature (T_ref), it would be well off.
  EXPECT_GT(ConvertSignal(c, {*ExpectedSignal(c, 10.0, 75.0), "mV", {}})->value,
            14.0);
}

// Every model, with temperature compensation, turns the signal it predicts
// back into the concentration it was given.
TEST(SensorCalibrationTest, EachModelInvertsItsOwnSignal) {
  std::vector<SensorCalibration> models = {Amperometric(), Potentiometric(),
                                           Mox()};
  for (SensorCalibration& c : models) {
    c.zero_tempco_per_k = 0.01;
    c.span_tempco_per_k = 0.004;
  }
  for (const SensorCalibration& c : models) {
    for (double ppm : {0.5, 3.0, 25.0, 180.0, 900.0}) {
      for (double t : {-10.0, 25.0, 48.0}) {
        const auto s = ExpectedSignal(c, ppm, t);
        ASSERT_TRUE(s) << s.error().message;
        const auto back = ConvertSignal(c, {*s, c.signal_unit, t});
        ASSERT_TRUE(back) << CalibrationKindName(c.kind) << " "
                          << back.error().message;
        EXPECT_NEAR(back->value, ppm, 1e-9 * ppm)
            << CalibrationKindName(c.kind) << " at " << t << " C";
      }
    }
  }
  // The zero tempco: at 35 C the same zero-gas current is 0.1 uA of drift.
  SensorCalibration a = Amperometric();
  a.zero_tempco_per_k = 0.01;
  EXPECT_NEAR(ConvertSignal(a, {0.5, "uA", 35.0})->value, 0, 1e-12);
  EXPECT_NEAR(ConvertSignal(a, {0.5, "uA", 25.0})->value, 0.1 / 0.07, 1e-9);

  SensorCalibration p;
  p.kind = CalibrationKind::kPolynomial;
  p.signal_unit = "mV";
  p.coefficients = {-2, 0.5, 0.001};  // C = -2 + 0.5 S + 0.001 S^2.
  p.signal_min = 0;
  p.signal_max = 1000;
  EXPECT_NEAR(ConvertSignal(p, {100, "mV", {}})->value, -2 + 50 + 10, 1e-12);
  EXPECT_FALSE(ExpectedSignal(p, 10));
}

TEST(SensorCalibrationTest, RangeFlagsAndClampedZero) {
  const SensorCalibration c = Amperometric();
  const auto over = ConvertSignal(c, {0.4 + 0.07 * 1200, "uA", {}});
  ASSERT_TRUE(over);
  EXPECT_NEAR(over->value, 1200, 1e-9);
  EXPECT_TRUE(over->over_range);
  // A little below zero is noise, read as 0; far below is a drifted zero.
  const auto noise = ConvertSignal(c, {0.39, "uA", {}});
  EXPECT_EQ(noise->value, 0);
  EXPECT_FALSE(noise->below_zero);
  const auto drifted = ConvertSignal(c, {0.4 - 0.07 * 60, "uA", {}});
  EXPECT_EQ(drifted->value, 0);
  EXPECT_TRUE(drifted->below_zero);
}

TEST(SensorCalibrationTest, BadCalibrationsAndSignalsAreRefused) {
  SensorCalibration zero = Amperometric();
  zero.sensitivity = 0;
  auto st = ValidateCalibration(zero);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, "bad_calibration");
  EXPECT_NE(st.error().message.find("sensitivity"), std::string::npos);
  SensorCalibration negative = Potentiometric();
  negative.slope_mv_per_decade = -29.6;
  EXPECT_EQ(ValidateCalibration(negative).error().code, "bad_calibration");
  EXPECT_EQ(ConvertSignal(negative, {150, "mV", {}}).error().code,
            "bad_calibration");
  SensorCalibration flat_mox = Mox();
  flat_mox.b = 0;
  EXPECT_FALSE(ValidateCalibration(flat_mox));
  SensorCalibration falling;
  falling.kind = CalibrationKind::kPolynomial;
  falling.signal_unit = "mV";
  falling.coefficients = {0, 1, -0.01};  // Turns down at 50 mV.
  falling.signal_min = 0;
  falling.signal_max = 100;
  EXPECT_FALSE(ValidateCalibration(falling));
  falling.signal_max = 40;
  EXPECT_TRUE(ValidateCalibration(falling));
  SensorCalibration unit = Amperometric();
  unit.signal_unit = "furlong";
  EXPECT_FALSE(ValidateCalibration(unit));
  SensorCalibration nan = Amperometric();
  nan.zero_signal = std::nan("");
  EXPECT_FALSE(ValidateCalibration(nan));

  const SensorCalibration c = Amperometric();
  EXPECT_EQ(ConvertSignal(c, {120, "uA", {}}).error().code,
            "signal_out_of_range");
  EXPECT_EQ(ConvertSignal(c, {-9, "uA", {}}).error().code,
            "signal_out_of_range");
  EXPECT_EQ(ConvertSignal(c, {3, "mV", {}}).error().code,
            "signal_unit_mismatch");
  EXPECT_EQ(ConvertSignal(c, {std::nan(""), "uA", {}}).error().code,
            "bad_signal");
  EXPECT_EQ(ConvertSignal(c, {3, "uA", 400.0}).error().code, "bad_signal");
  // A MOX resistance must be positive.
  EXPECT_EQ(ConvertSignal(Mox(), {-1, "kohm", {}}).error().code,
            "signal_out_of_range");
}

// Noisy rig data (the signal at stepped reference concentrations and
// temperatures): the fit finds the parameters the data were made with.
TEST(SensorCalibrationTest, FittingRecoversKnownParametersFromNoisyData) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> temperature(5, 40);
  {
    const SensorCalibration truth = Amperometric();
    std::normal_distribution<double> noise(0, 0.02);  // uA.
    std::vector<CalibrationPoint> points;
    for (double ppm : {0.0, 50.0, 100.0, 200.0, 400.0}) {
      for (int i = 0; i < 10; ++i) {
        points.push_back({*ExpectedSignal(truth, ppm) + noise(rng), ppm, {}});
      }
    }
    const auto fit = FitCalibration(points, {});
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_NEAR(fit->calibration.sensitivity, 0.07, 0.07 * 0.005);
    EXPECT_NEAR(fit->calibration.zero_signal, 0.4, 0.02);
    EXPECT_EQ(fit->points, 50u);
    EXPECT_NEAR(fit->rms_residual, 0.02 / 0.07, 0.1);  // ppm.
    EXPECT_GT(fit->r_squared, 0.999);
  }
  {
    const SensorCalibration truth = Potentiometric();
    std::normal_distribution<double> noise(0, 0.3);  // mV.
    std::vector<CalibrationPoint> points;
    for (double ppm : {0.0, 1.0, 5.0, 20.0, 100.0, 500.0}) {
      for (int i = 0; i < 8; ++i) {
        const double t = temperature(rng);
        points.push_back(
            {ppm > 0 ? *ExpectedSignal(truth, ppm, t) + noise(rng) : 40.0, ppm,
             t});
      }
    }
    FitOptions o;
    o.kind = CalibrationKind::kNernst;
    o.signal_unit = "mV";
    const auto fit = FitCalibration(points, o);
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_EQ(fit->points, 40u);  // The zero-gas points say nothing.
    EXPECT_NEAR(fit->calibration.slope_mv_per_decade, 29.58, 0.3);
    EXPECT_NEAR(fit->calibration.e0_mv, 120, 0.5);
  }
  {
    const SensorCalibration truth = Mox();
    std::normal_distribution<double> noise(0, 0.01);  // 1 % of Rs.
    std::vector<CalibrationPoint> points;
    for (int i = 0; i < 5; ++i)
      points.push_back({40 * (1 + noise(rng)), 0, {}});
    for (double ppm : {10.0, 30.0, 100.0, 300.0, 1000.0}) {
      for (int i = 0; i < 6; ++i) {
        points.push_back(
            {*ExpectedSignal(truth, ppm) * (1 + noise(rng)), ppm, {}});
      }
    }
    FitOptions o;
    o.kind = CalibrationKind::kMoxPowerLaw;
    o.signal_unit = "kohm";
    const auto fit = FitCalibration(points, o);
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_NEAR(fit->calibration.r0, 40, 0.4);  // From the clean-air points.
    EXPECT_NEAR(fit->calibration.b, -0.45, 0.01);
    EXPECT_NEAR(fit->calibration.a, 3.5, 0.15);
  }
  {
    std::normal_distribution<double> noise(0, 0.05);  // ppm.
    std::vector<CalibrationPoint> points;
    for (double s = 0; s <= 200; s += 5) {
      points.push_back({s, 1 + 0.3 * s + 0.002 * s * s + noise(rng), {}});
    }
    FitOptions o;
    o.kind = CalibrationKind::kPolynomial;
    o.signal_unit = "mV";
    o.polynomial_degree = 2;
    o.signal_min = 0;
    o.signal_max = 200;
    const auto fit = FitCalibration(points, o);
    ASSERT_TRUE(fit) << fit.error().message;
    ASSERT_EQ(fit->calibration.coefficients.size(), 3u);
    EXPECT_NEAR(fit->calibration.coefficients[0], 1, 0.05);
    EXPECT_NEAR(fit->calibration.coefficients[1], 0.3, 0.002);
    EXPECT_NEAR(fit->calibration.coefficients[2], 0.002, 1e-5);
  }
}

// A rig run in a climate chamber (5 to 40 C): the fit finds the cell's
// zero and span temperature coefficients too, and the readings at any of
// those temperatures come out right.
TEST(SensorCalibrationTest,
     FittingFindsTemperatureCoefficientsOverATemperatureSpan) {
  SensorCalibration truth = Amperometric();
  truth.reference_temperature_c = 20;
  truth.zero_tempco_per_k = 0.008;  // uA per K.
  truth.span_tempco_per_k = 0.006;  // 0.6 % per K.
  std::mt19937 rng(12);
  std::normal_distribution<double> noise(0, 0.01);
  std::vector<CalibrationPoint> points;
  for (double t : {5.0, 20.0, 40.0}) {
    for (double ppm : {0.0, 100.0, 200.0, 400.0}) {
      for (int i = 0; i < 5; ++i) {
        points.push_back({*ExpectedSignal(truth, ppm, t) + noise(rng), ppm, t});
      }
    }
  }
  FitOptions o;
  o.reference_temperature_c = 20;
  const auto fit = FitCalibration(points, o);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_TRUE(fit->temperature_fitted);
  EXPECT_NEAR(fit->calibration.zero_tempco_per_k, 0.008, 0.001);
  EXPECT_NEAR(fit->calibration.span_tempco_per_k, 0.006, 0.0003);
  EXPECT_NEAR(fit->calibration.sensitivity, 0.07, 0.0005);
  EXPECT_LT(fit->rms_residual, 0.5);  // ppm.
  // Without the coefficients (one temperature's fit) 40 C reads ~12 % off.
  FitOptions blind = o;
  blind.min_temperature_span_k = 0;
  const auto flat = FitCalibration(points, blind);
  ASSERT_TRUE(flat);
  EXPECT_FALSE(flat->temperature_fitted);
  EXPECT_GT(flat->rms_residual, 5 * fit->rms_residual);
  // A field log, where each temperature came with one concentration (the
  // gas and the warmth moved together): no coefficients are read from it.
  std::vector<CalibrationPoint> field;
  for (int i = 0; i < 30; ++i) {
    const double t = 5 + i, ppm = 10.0 * i;
    field.push_back({*ExpectedSignal(truth, ppm, t) + noise(rng), ppm, t});
  }
  const auto from_field = FitCalibration(field, o);
  ASSERT_TRUE(from_field);
  EXPECT_FALSE(from_field->temperature_fitted);
}

TEST(SensorCalibrationTest, FittingRefusesDataItCannotUse) {
  EXPECT_EQ(FitCalibration({{1, 10, {}}}, {}).error().code,
            "bad_calibration_data");
  EXPECT_FALSE(FitCalibration({{1, 10, {}}, {2, 10, {}}}, {}));  // One level.
  EXPECT_FALSE(FitCalibration({{1, 0, {}}, {std::nan(""), 10, {}}}, {}));
  EXPECT_FALSE(FitCalibration({{1, 0, {}}, {2, -10, {}}}, {}));
  // A signal falling as gas rises: the fit would have a negative slope.
  const auto falling =
      FitCalibration({{5, 0, {}}, {3, 50, {}}, {1, 100, {}}}, {});
  ASSERT_FALSE(falling);
  EXPECT_NE(falling.error().message.find("sensitivity"), std::string::npos);
  FitOptions nernst;
  nernst.kind = CalibrationKind::kNernst;
  nernst.signal_unit = "mV";
  EXPECT_FALSE(
      FitCalibration({{40, 0, {}}, {60, 0, {}}, {80, 10, {}}}, nernst));
}

// The CO cell also answers H2 and H2S; with their own sensors' readings the
// interferents come out, and the H2 cell's own CO response with them.
TEST(SensorCalibrationTest, CrossSensitivityCorrectionRemovesAnInterferent) {
  CrossSensitivity cross;
  cross.gases = {"CO", "H2", "H2S"};
  cross.k = {{0, 0.2, 0.3}, {0.05, 0, 0}, {0, 0, 0}};
  ASSERT_TRUE(ValidateCrossSensitivity(cross));
  const double co = 20, h2 = 100, h2s = 10;
  const double co_read = co + 0.2 * h2 + 0.3 * h2s;  // 43 ppm.
  const double h2_read = h2 + 0.05 * co;
  const auto corrected = CorrectCrossSensitivity(
      cross, "CO", {{"CO", co_read}, {"H2", h2_read}, {"H2S", h2s}});
  ASSERT_TRUE(corrected) << corrected.error().message;
  EXPECT_NEAR(*corrected, co, 1e-9);
  EXPECT_NEAR(
      *CorrectCrossSensitivity(
          cross, "H2", {{"CO", co_read}, {"H2", h2_read}, {"H2S", h2s}}),
      h2, 1e-9);
  // Without an H2 reading only H2S is taken out.
  EXPECT_NEAR(
      *CorrectCrossSensitivity(cross, "CO", {{"CO", co_read}, {"H2S", h2s}}),
      co_read - 0.3 * h2s, 1e-9);
  // A gas outside the matrix is left alone; an interferent alone is not
  // negative.
  EXPECT_NEAR(*CorrectCrossSensitivity(cross, "O2", {{"O2", 20.9}}), 20.9, 0);
  EXPECT_EQ(*CorrectCrossSensitivity(cross, "CO", {{"CO", 1}, {"H2", 50}}), 0);
  EXPECT_FALSE(CorrectCrossSensitivity(cross, "CO", {{"H2", 50}}));

  CrossSensitivity singular;
  singular.gases = {"A", "B"};
  singular.k = {{0, 1}, {1, 0}};  // A and B read exactly alike.
  EXPECT_EQ(ValidateCrossSensitivity(singular).error().code,
            "bad_cross_sensitivity");
  CrossSensitivity diagonal = cross;
  diagonal.k[0][0] = 0.1;
  EXPECT_FALSE(ValidateCrossSensitivity(diagonal));
  CrossSensitivity ragged = cross;
  ragged.k[1].pop_back();
  EXPECT_FALSE(ValidateCrossSensitivity(ragged));
}

// A first-order sensor (tau 12 s) exposed to a step: t90 is tau ln 10.
TEST(SensorCalibrationTest, StepResponseGivesT90) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.003);
  const double tau = 12, step = 30;
  for (double sign : {1.0, -1.0}) {
    std::vector<double> t, s;
    for (double time = 0; time <= 180; time += 0.5) {
      const double response =
          time < step ? 0 : 1 - std::exp(-(time - step) / tau);
      t.push_back(time);
      s.push_back(0.4 + sign * 3.5 * response + noise(rng));
    }
    const auto r = MeasureStepResponse(t, s, step);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_NEAR(r->t90_s, tau * std::log(10.0), 0.3);
    EXPECT_NEAR(r->t63_s, tau, 0.3);
    EXPECT_NEAR(r->t10_s, tau * std::log(1 / 0.9), 0.3);
    EXPECT_NEAR(r->baseline, 0.4, 0.01);
    EXPECT_NEAR(r->final_value, 0.4 + sign * 3.5, 0.01);
  }
  std::vector<double> t = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
  std::vector<double> flat(t.size(), 1.0);
  EXPECT_EQ(MeasureStepResponse(t, flat, 2).error().code, "bad_step_data");
  EXPECT_FALSE(MeasureStepResponse(t, flat, 12));  // Too few after.
  std::vector<double> unsorted = t;
  std::swap(unsorted[3], unsorted[4]);
  EXPECT_FALSE(MeasureStepResponse(unsorted, flat, 2));
}

}  // namespace
}  // namespace canary::mapping
