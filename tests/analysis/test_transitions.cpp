#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "rheovane/analysis/transitions.hpp"

using namespace rheovane::analysis;

namespace {

// The e2e surrogate: omega rises from 0 at f1 like wmax (1 - exp(-(f/f1 - 1)/0.15)).
double surrogate(double f, double f1, double wmax) {
  return f <= f1 ? 0.0 : wmax * (1.0 - std::exp(-(f / f1 - 1.0) / 0.15));
}

// Seed-like curve: rise at f1, fall to low omega past f2 (here 2.5 f1).
double rise_fall(double f, double f1, double wmax) {
  const double fall = 1.0 / (1.0 + std::exp((f / f1 - 2.5) / 0.12));
  return surrogate(f, f1, wmax) * fall;
}

}  // namespace

TEST(Transitions, TheoryLines) {
  const double A = 1e-3;
  EXPECT_NEAR(theory_f1_hz(A), std::sqrt(9.81 / A) / (2 * std::numbers::pi), 1e-12);
  EXPECT_NEAR(2 * std::numbers::pi * theory_f1_hz(A, 9.8), std::sqrt(9.8 / A), 1e-9);
  EXPECT_NEAR(capozza_f2_hz(A) / theory_f1_hz(A), std::sqrt(2 * std::numbers::pi), 1e-12);
  EXPECT_THROW(theory_f1_hz(0.0), std::invalid_argument);
}

TEST(Transitions, SurrogateOnsetWithinFivePercent) {
  const double A = 0.5e-3, f1 = theory_f1_hz(A);
  std::vector<SweepPoint> pts;
  for (int i = 0; i <= 40; ++i) {
    const double f = 0.5 * f1 + i * (1.5 * f1 / 40);
    pts.push_back({f, surrogate(f, f1, 2.0), 0.02});
  }
  const auto t = detect_transitions(pts);
  ASSERT_TRUE(t.moving) << t.note;
  ASSERT_TRUE(t.f1_hz);
  EXPECT_NEAR(*t.f1_hz / f1, 1.0, 0.05);
  ASSERT_TRUE(t.f1_err_hz);
  EXPECT_GT(*t.f1_err_hz, 0.0);
  EXPECT_FALSE(t.f2_hz);  // monotone: f1 but no f2
  EXPECT_FALSE(t.note.empty());
  EXPECT_NEAR(t.omega_max, surrogate(2.0 * f1, f1, 2.0), 1e-12);
}

TEST(Transitions, RiseAndFallGivesF2) {
  const double f1 = 20.0;
  std::vector<SweepPoint> pts;
  for (int i = 0; i < 80; ++i) {
    const double f = 10.0 + i * 0.75;
    pts.push_back({f, rise_fall(f, f1, 5.0), 0.05});
  }
  TransitionOptions o;
  const auto t = detect_transitions(pts, o);
  ASSERT_TRUE(t.f1_hz && t.f2_hz && t.f_max_hz) << t.note;
  EXPECT_NEAR(*t.f1_hz, f1, 1.0);
  EXPECT_GT(*t.f2_hz, *t.f_max_hz);
  // f2 is where the curve falls to half its maximum: check on a fine grid.
  const double half = 0.5 * t.omega_max;
  EXPECT_NEAR(rise_fall(*t.f2_hz, f1, 5.0), half, 0.1 * half);
  o.recovery_fraction = 0.25;
  const auto t25 = detect_transitions(pts, o);
  ASSERT_TRUE(t25.f2_hz);
  EXPECT_GT(*t25.f2_hz, *t.f2_hz);
  EXPECT_EQ(classify_point(0.5 * f1, 0.0, t), Regime::frictional);
  EXPECT_EQ(classify_point(0.5 * (*t.f1_hz + *t.f2_hz), 4.0, t), Regime::fluidized);
  EXPECT_EQ(classify_point(0.5 * (*t.f1_hz + *t.f2_hz), 0.0, t), Regime::frictional);  // stalled
  EXPECT_EQ(classify_point(*t.f2_hz + 1.0, 0.5, t), Regime::recovered);
  EXPECT_EQ(to_string(Regime::fluidized), "fluidized");
  EXPECT_EQ(to_string(Regime::frictional), "frictional");
  EXPECT_EQ(to_string(Regime::recovered), "recovered");
}

TEST(Transitions, FlatCurveIsNoTransition) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<SweepPoint> pts;
  for (int i = 0; i < 30; ++i) pts.push_back({10.0 + i, g(rng), 0.01});
  const auto t = detect_transitions(pts);
  EXPECT_FALSE(t.moving);
  EXPECT_FALSE(t.f1_hz);
  EXPECT_FALSE(t.f2_hz);
  EXPECT_FALSE(t.note.empty());
  EXPECT_EQ(classify_point(20.0, 0.0, t), Regime::frictional);
  // Exactly zero everywhere, no errors.
  std::vector<SweepPoint> zero;
  for (int i = 0; i < 10; ++i) zero.push_back({1.0 + i, 0.0, 0.0});
  EXPECT_FALSE(detect_transitions(zero).moving);
  EXPECT_FALSE(detect_transitions(std::vector<SweepPoint>{}).moving);
}

TEST(Transitions, FlatButMovingHasNoMadeUpF1) {
  std::vector<SweepPoint> pts;
  for (int i = 0; i < 20; ++i) pts.push_back({10.0 + i, 3.0 + 0.01 * (i % 2), 0.01});
  const auto t = detect_transitions(pts);
  EXPECT_TRUE(t.moving);
  EXPECT_FALSE(t.f1_hz);
  EXPECT_FALSE(t.f2_hz);
  EXPECT_NE(t.note.find("f1"), std::string::npos);
}

TEST(Transitions, IsolatedLowFrequencySpikeDoesNotFakeOnset) {
  const double f1 = 30.0;
  std::vector<SweepPoint> pts;
  for (int i = 0; i < 50; ++i) {
    const double f = 10.0 + i;
    pts.push_back({f, surrogate(f, f1, 1.0), 0.01});
  }
  pts[3].omega = 0.2;  // a single glitch at 13 Hz
  const auto t = detect_transitions(pts);
  ASSERT_TRUE(t.f1_hz);
  EXPECT_NEAR(*t.f1_hz, f1, 1.5);
}

TEST(Transitions, RepeatsAreMergedAndBootstrapped) {
  const double f1 = 25.0;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 0.05);
  std::vector<SweepPoint> pts;
  for (int rep = 0; rep < 4; ++rep)
    for (int i = 0; i < 30; ++i) {
      const double f = 15.0 + i * 1.0;
      pts.push_back({f, surrogate(f, f1, 1.0) + g(rng), 0.0});
    }
  std::shuffle(pts.begin(), pts.end(), rng);  // unsorted input
  const auto t = detect_transitions(pts);
  ASSERT_TRUE(t.moving) << t.note;
  EXPECT_EQ(t.frequencies, 30u);
  EXPECT_GT(t.bootstrap_resamples, 0u);
  ASSERT_TRUE(t.f1_hz && t.f1_err_hz);
  EXPECT_NEAR(*t.f1_hz, f1, 2.0);
  EXPECT_GE(*t.f1_err_hz, 0.5);  // at least half the 1 Hz bracket
  EXPECT_LT(*t.f1_err_hz, 3.0);
  EXPECT_GT(t.omega_max_err, 0.0);
}

TEST(Transitions, InsignificantMaximumIsNotMotion) {
  std::vector<SweepPoint> pts;
  for (int i = 0; i < 10; ++i) pts.push_back({1.0 + i, i == 5 ? 0.02 : 0.0, 0.01});
  const auto t = detect_transitions(pts);
  EXPECT_FALSE(t.moving);
  EXPECT_NE(t.note.find("significant"), std::string::npos);
}

TEST(Transitions, NoErrorsGivenUsesTheCurvesOwnScatter) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<SweepPoint> flat, rising;
  for (int i = 0; i < 30; ++i) {
    const double f = 10.0 + i;
    flat.push_back({f, g(rng), 0.0});
    rising.push_back({f, surrogate(f, 20.0, 1.0) + g(rng), 0.0});
  }
  const auto tf = detect_transitions(flat);
  EXPECT_FALSE(tf.moving) << tf.note;
  EXPECT_FALSE(tf.f1_hz);
  EXPECT_NE(tf.note.find("scatter"), std::string::npos);
  const auto tr = detect_transitions(rising);
  ASSERT_TRUE(tr.moving) << tr.note;
  ASSERT_TRUE(tr.f1_hz);
  EXPECT_NEAR(*tr.f1_hz, 20.0, 1.0);
  // A clean ramp of five points is motion.
  std::vector<SweepPoint> ramp;
  for (int i = 0; i < 5; ++i) ramp.push_back({10.0 + i, 0.25 * i, 0.0});
  EXPECT_TRUE(detect_transitions(ramp).moving);
}

// f1 is the linear interpolation of the threshold crossing inside its bracket, exactly: a curve
// that is 0 up to 90 Hz and rises linearly to its maximum 1 at 150 Hz crosses 0.1 at 96 Hz,
// between the points at 90 and 100 Hz (not at either end), with half the bracket as its error.
TEST(Transitions, F1IsTheInterpolatedCrossingInsideItsBracket) {
  std::vector<SweepPoint> pts;
  for (double f = 50; f <= 250; f += 10) {
    const double w = f <= 90 ? 0.0 : f <= 150 ? (f - 90) / 60 : std::max(0.0, 1.0 - (f - 150) / 75);
    pts.push_back({f, w, 1e-4});
  }
  const Transitions t = detect_transitions(pts);
  ASSERT_TRUE(t.f1_hz && t.f1_err_hz);
  EXPECT_NEAR(*t.f1_hz, 96.0, 1e-9);
  EXPECT_GE(*t.f1_err_hz, 5.0);
  EXPECT_LT(*t.f1_err_hz, 5.1);
  // f2: the downward crossing of 0.5 omega_max after the maximum: 0.6 at 180 Hz, 0.4667 at 190.
  ASSERT_TRUE(t.f2_hz);
  EXPECT_NEAR(*t.f2_hz, 187.5, 1e-9);
}

// A plateau sampled at 2 Hz with 3 % noise per point: the largest of ~100 points is about 2.5
// sigma high, which raised the f2 threshold and put f2 low. omega_max is the fit over the top.
TEST(Transitions, AFinelySampledNoisyPlateausMaximumIsNotItsLuckiestPoint) {
  const double f1 = 100.0, wmax = 1.0, sigma = 0.03;
  // The noise-free curve's maximum, on a fine scan.
  double truth = 0.0;
  for (double f = 60; f <= 400; f += 0.01) truth = std::max(truth, rise_fall(f, f1, wmax));
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  double bias_fit = 0.0, bias_largest = 0.0;
  const int draws = 20;
  for (int d = 0; d < draws; ++d) {
    std::vector<SweepPoint> pts;
    double largest = 0.0;
    for (double f = 60; f <= 400; f += 2.0) {
      const double w = rise_fall(f, f1, wmax);
      const double noisy = w + sigma * w * g(rng);
      pts.push_back({f, noisy, sigma * std::max(w, 0.01)});
      largest = std::max(largest, noisy);
    }
    const Transitions t = detect_transitions(pts);
    ASSERT_TRUE(t.moving) << t.note;
    bias_fit += (t.omega_max - truth) / draws;
    bias_largest += (largest - truth) / draws;
    EXPECT_GT(t.omega_max_err, 0.0);
    EXPECT_LT(t.omega_max_err, sigma * truth) << "the fit averages many points";
  }
  EXPECT_GT(bias_largest, 1.5 * sigma * truth) << "the luckiest point is high (the defect this pins)";
  EXPECT_LT(std::fabs(bias_fit), 0.5 * sigma * truth) << "the fit's mean over " << draws << " draws";
}

// A curve with one repeated frequency among single points (an adaptive sweep's usual shape):
// the points measured once still carry their noise into f2's error.
TEST(Transitions, PointsMeasuredOnceVaryInTheBootstrapWhenOthersAreRepeated) {
  std::vector<SweepPoint> pts;
  for (double f = 60; f <= 400; f += 20) {
    const double w = rise_fall(f, 100.0, 1.0);
    pts.push_back({f, w, 0.03});
  }
  const Transitions alone = detect_transitions(pts);
  pts.push_back({60.0, rise_fall(60.0, 100.0, 1.0), 0.03});  // a repeat far from f2
  const Transitions repeated = detect_transitions(pts);
  ASSERT_TRUE(alone.f2_hz && repeated.f2_hz && alone.f2_err_hz && repeated.f2_err_hz);
  const double half = 10.0;  // half the 20 Hz bracket
  const double spread_alone = std::sqrt(std::max(0.0, *alone.f2_err_hz * *alone.f2_err_hz - half * half));
  const double spread_repeated = std::sqrt(std::max(0.0, *repeated.f2_err_hz * *repeated.f2_err_hz - half * half));
  EXPECT_GT(spread_alone, 1.0);
  EXPECT_NEAR(spread_repeated, spread_alone, 0.25 * spread_alone) << "a repeat at 60 Hz does not silence f2's noise";
}

// Bursts (the DEM rig's bed at 2 s per point): the largest point is the noisiest, 2.8 errors,
// while a smaller one stands 4 errors clear of zero. That is motion.
TEST(Transitions, AnIntermittentCurvesSignificantBurstIsMotionEvenWhenTheLargestPointIsNoisy) {
  std::vector<SweepPoint> pts{{40, 0.003, 0.003}, {54, 0.020, 0.002}, {69, 0.455, 0.116}, {83, 0.021, 0.029},
                              {97, 0.128, 0.039}, {111, 0.492, 0.175}, {126, 0.439, 0.196}, {140, 0.016, 0.007}};
  const Transitions t = detect_transitions(pts);
  EXPECT_TRUE(t.moving) << t.note;
  // No point 3 errors clear (the creep at 54 Hz and the bursts at 69 and 97 Hz lowered): not motion.
  pts[1].omega = 0.004;
  pts[2].omega = 0.25;
  pts[4].omega = 0.10;
  EXPECT_FALSE(detect_transitions(pts).moving);
}
