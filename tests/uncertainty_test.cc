// The uncertainty of a calibrated model (uncertainty.h): reading the
// [identification] tables, the draws (deterministic, truncated, with
// perturbations) and the statistics of a fraction of draws.
#include "hsd/controller/uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "test_util.h"

namespace hsd {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  return testing::ThrownMessage<std::exception>(f, "no exception");
}

// Two identified parameters as hsd identify writes them: a log-scale one
// (bulk modulus, std 10 % of the estimate) and a linear one.
// One table of [identification.parameters] as hsd identify writes it.
std::string Estimate(const std::string& key, const std::string& unit,
                     const std::string& start, const std::string& estimate,
                     const std::string& std, const std::string& interval95,
                     const std::string& bounds, bool identifiable) {
  return "\n[identification.parameters.\"" + key + "\"]\nunit = \"" + unit +
         "\"\nstart = " + start + "\nestimate = " + estimate +
         "\nstd = " + std + "\ninterval95 = " + interval95 +
         "\nbounds = " + bounds +
         "\nidentifiable = " + (identifiable ? "true" : "false") + "\n";
}

const std::string kCalibrated =
    "[identification]\ndata_file = \"train.csv\"\n" +
    Estimate("fluid.bulk_modulus", "Pa", "1.2e9", "1e9", "1e8",
             "[8.2e8, 1.2e9]", "[1.2e7, 1.2e11]", true) +
    Estimate("friction.viscous", "N s/m", "1000.0", "900.0", "50.0",
             "[802.0, 998.0]", "[0.0, 1e4]", true) +
    Estimate("friction.coulomb", "N", "100.0", "100.0", "inf", "[-inf, inf]",
             "[0.0, 1e3]", false);

TEST(Uncertainty, ReadsTheIdentifiedEstimatesInTheirFittingScale) {
  const PlantUncertainty u = ParseIdentifiedUncertainty(kCalibrated, "c.toml");
  ASSERT_EQ(u.parameters.size(), 2u);
  EXPECT_EQ(u.parameters[0].param, Param::kBulkModulus);
  EXPECT_TRUE(u.parameters[0].log_scale);
  EXPECT_DOUBLE_EQ(u.parameters[0].theta_std, 0.1);  // std / estimate
  EXPECT_EQ(u.parameters[1].param, Param::kViscousFriction);
  EXPECT_FALSE(u.parameters[1].log_scale);
  EXPECT_EQ(u.parameters[1].theta_std, 50.0);
  EXPECT_EQ(u.parameters[1].lower, 0.0);
  ASSERT_EQ(u.notes.size(), 1u);
  EXPECT_EQ(u.notes[0],
            "friction.coulomb is not determined by the data: kept at its "
            "estimate");
  EXPECT_EQ(ErrorOf([] { ParseIdentifiedUncertainty("a = 1\n", "n.toml"); }),
            "n.toml has no [identification.parameters] tables (a file "
            "written by hsd identify or hsd calibrate has them)");
}

TEST(Uncertainty, PerturbationsParseAsPercentOrFraction) {
  const Perturbation p = ParsePerturbation("fluid.bulk_modulus=-20%:+10%");
  EXPECT_EQ(p.param, Param::kBulkModulus);
  EXPECT_DOUBLE_EQ(p.lower, -0.2);
  EXPECT_DOUBLE_EQ(p.upper, 0.1);
  EXPECT_DOUBLE_EQ(ParsePerturbation("friction.viscous=-0.5:0.5").upper, 0.5);
  EXPECT_EQ(ErrorOf([] { ParsePerturbation("fluid.bulk_modulu=-1%:1%"); }),
            "--perturb 'fluid.bulk_modulu=-1%:1%': unknown parameter "
            "'fluid.bulk_modulu' (did you mean 'fluid.bulk_modulus'?)");
  EXPECT_EQ(ErrorOf([] { ParsePerturbation("fluid.bulk_modulus=10%:-10%"); }),
            "--perturb 'fluid.bulk_modulus=10%:-10%': needs -100 % < LOWER "
            "<= UPPER");
  EXPECT_EQ(ErrorOf([] { ParsePerturbation("fluid.bulk_modulus"); }),
            "--perturb 'fluid.bulk_modulus': expected KEY=LOWER%:UPPER%");
}

TEST(Uncertainty, DrawsAreDeterministicTruncatedAndDistributedAsIdentified) {
  PlantUncertainty u = ParseIdentifiedUncertainty(kCalibrated, "c.toml");
  u.perturbations.push_back(ParsePerturbation("fluid.density=-10%:+20%"));
  DrawOptions o;
  o.draws = 2000;
  o.seed = 7;
  const Parameters model;
  const std::vector<Parameters> a = DrawPlants(model, u, o);
  const std::vector<Parameters> b = DrawPlants(model, u, o);
  ASSERT_EQ(a.size(), 2000u);
  // Bit for bit (initial.pressure_2 is NaN, derived, in every plant).
  auto same = [](const Parameters& x, const Parameters& y) {
    for (int k = 0; k < kNumParams; ++k) {
      const double p = x.values()[k], q = y.values()[k];
      if (!(p == q || (std::isnan(p) && std::isnan(q)))) return false;
    }
    return true;
  };
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_TRUE(same(a[i], b[i])) << i;
  o.seed = 8;
  EXPECT_FALSE(same(DrawPlants(model, u, o)[0], a[0]));

  // Inside the 95 % ellipsoid of the two thetas (chi-square, 2 degrees of
  // freedom: 5.991), and with the perturbation inside its range.
  const double limit = ChiSquareQuantile(0.95, 2);
  EXPECT_NEAR(limit, 5.991464547, 1e-8);
  double mean_log_k = 0, mean_c = 0, var_c = 0;
  for (const Parameters& p : a) {
    const double z0 = std::log(p[Param::kBulkModulus] / 1e9) / 0.1;
    const double z1 = (p[Param::kViscousFriction] - 900.0) / 50.0;
    EXPECT_LE(z0 * z0 + z1 * z1, limit);
    const double f = p[Param::kDensity] / model[Param::kDensity];
    EXPECT_GE(f, 0.9 - 1e-12);
    EXPECT_LE(f, 1.2 + 1e-12);
    EXPECT_EQ(p[Param::kCoulombFriction], model[Param::kCoulombFriction]);
    mean_log_k += z0 / 2000;
    mean_c += z1 / 2000;
    var_c += z1 * z1 / 2000;
  }
  // Symmetric about the estimate: the mean of 2000 standard normals
  // truncated to the ellipsoid has a standard error near 0.021.
  EXPECT_NEAR(mean_log_k, 0.0, 0.08);
  EXPECT_NEAR(mean_c, 0.0, 0.08);
  // A truncated standard normal has less than unit variance: 0.84 here
  // for the radius sqrt(5.991) in two dimensions.
  EXPECT_GT(var_c, 0.7);
  EXPECT_LT(var_c, 0.95);
}

TEST(Uncertainty, CorrelationShapesTheDraws) {
  PlantUncertainty u = ParseIdentifiedUncertainty(kCalibrated, "c.toml");
  u.correlation = {{1.0, 0.9}, {0.9, 1.0}};
  DrawOptions o;
  o.draws = 1000;
  o.confidence = 1;
  double sxy = 0, sxx = 0, syy = 0;
  for (const Parameters& p : DrawPlants(Parameters(), u, o)) {
    const double x = std::log(p[Param::kBulkModulus] / 1e9) / 0.1;
    const double y = (p[Param::kViscousFriction] - 900.0) / 50.0;
    sxy += x * y;
    sxx += x * x;
    syy += y * y;
  }
  // The sample correlation of 1000 pairs: standard error (1 - r^2) /
  // sqrt(n) = 0.006.
  EXPECT_NEAR(sxy / std::sqrt(sxx * syy), 0.9, 0.03);
}

TEST(Uncertainty, WilsonBoundAndChiSquareQuantiles) {
  // Wilson score, one-sided 95 % (z = 1.6449): 95 of 100 gives 0.9008,
  // 20 of 20 gives 20 / (20 + z^2) = 0.8808.
  EXPECT_NEAR(WilsonLowerBound(95, 100, 0.95), 0.90084, 1e-5);
  EXPECT_NEAR(WilsonLowerBound(20, 20, 0.95), 20 / (20 + 1.6448536 * 1.6448536),
              1e-6);
  EXPECT_EQ(WilsonLowerBound(0, 10, 0.95), 0.0);
  EXPECT_EQ(WilsonLowerBound(0, 0, 0.95), 0.0);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 1.959963985 * 1.959963985, 1e-8);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 10), 18.30703805, 1e-7);
}

}  // namespace
}  // namespace hsd
