#include "hsd/model/units.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

#include "test_util.h"

namespace hsd {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  return testing::ThrownMessage(f);
}

struct Case {
  const char* name;
  QuantityKind kind;
  double to_si;
};

TEST(UnitsTest, ParsesEveryRequiredUnitToSi) {
  const Case cases[] = {
      {"s", QuantityKind::kTime, 1.0},
      {"ms", QuantityKind::kTime, 1e-3},
      {"us", QuantityKind::kTime, 1e-6},
      {"m", QuantityKind::kLength, 1.0},
      {"cm", QuantityKind::kLength, 1e-2},
      {"mm", QuantityKind::kLength, 1e-3},
      {"um", QuantityKind::kLength, 1e-6},
      {"m/s", QuantityKind::kVelocity, 1.0},
      {"mm/s", QuantityKind::kVelocity, 1e-3},
      {"Pa", QuantityKind::kPressure, 1.0},
      {"kPa", QuantityKind::kPressure, 1e3},
      {"bar", QuantityKind::kPressure, 1e5},
      {"MPa", QuantityKind::kPressure, 1e6},
      {"psi", QuantityKind::kPressure, 6894.757293168361},
      {"V", QuantityKind::kVoltage, 1.0},
      {"mV", QuantityKind::kVoltage, 1e-3},
      {"N", QuantityKind::kForce, 1.0},
      {"kN", QuantityKind::kForce, 1e3},
      {"-", QuantityKind::kDimensionless, 1.0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const Unit& u = ParseUnit(c.name);
    EXPECT_EQ(u.name, c.name);
    EXPECT_EQ(u.kind, c.kind);
    EXPECT_NEAR(u.to_si, c.to_si, 1e-12 * c.to_si);
    EXPECT_EQ(&ParseUnit(c.name, c.kind), &u);
  }
}

TEST(UnitsTest, AcceptsMicroSignAndGreekMu) {
  EXPECT_EQ(ParseUnit("\u00b5m").to_si, 1e-6);  // micro sign
  EXPECT_EQ(ParseUnit("\u03bcm").to_si, 1e-6);  // Greek small mu
  EXPECT_EQ(ParseUnit("\u03bcm").kind, QuantityKind::kLength);
  EXPECT_EQ(ParseUnit("\u00b5s").kind, QuantityKind::kTime);
}

TEST(UnitsTest, IsCaseSensitiveAsSi) {
  for (const char* name : {"pa", "mpa", "mPa", "MM", "Mm", "BAR", "S", "v", "n",
                           "KN", "Psi", "MS"}) {
    SCOPED_TRACE(name);
    EXPECT_EQ(FindUnit(name), nullptr);
  }
}

TEST(UnitsTest, UnknownUnitListsAllKnownUnits) {
  EXPECT_EQ(ErrorOf([] { ParseUnit("xx"); }),
            "unknown unit 'xx' (known: s, ms, us, \u00b5s, m, cm, mm, um, "
            "\u00b5m, in, m/s, mm/s, in/s, Pa, kPa, bar, MPa, psi, bar(g), "
            "bar(a), psi(g), psi(a), V, mV, N, kN, lbf, kgf, -)");
}

TEST(UnitsTest, UnknownUnitOfAKindListsThatKind) {
  EXPECT_EQ(ErrorOf([] { ParseUnit("inch", QuantityKind::kLength); }),
            "unknown length unit 'inch' (known: m, cm, mm, um, \u00b5m, in)");
  EXPECT_EQ(ErrorOf([] { ParseUnit("mpa", QuantityKind::kPressure); }),
            "unknown pressure unit 'mpa' (known: Pa, kPa, bar, MPa, psi, "
            "bar(g), bar(a), psi(g), psi(a))");
}

TEST(UnitsTest, UnitOfAnotherKindIsRejected) {
  EXPECT_EQ(ErrorOf([] { ParseUnit("bar", QuantityKind::kLength); }),
            "unit 'bar' is a pressure unit, not a length unit (known length "
            "units: m, cm, mm, um, \u00b5m, in)");
}

TEST(UnitsTest, SiUnitOfEveryKind) {
  EXPECT_EQ(SiUnit(QuantityKind::kTime).name, "s");
  EXPECT_EQ(SiUnit(QuantityKind::kLength).name, "m");
  EXPECT_EQ(SiUnit(QuantityKind::kVelocity).name, "m/s");
  EXPECT_EQ(SiUnit(QuantityKind::kPressure).name, "Pa");
  EXPECT_EQ(SiUnit(QuantityKind::kVoltage).name, "V");
  EXPECT_EQ(SiUnit(QuantityKind::kForce).name, "N");
  EXPECT_EQ(SiUnit(QuantityKind::kDimensionless).name, "-");
  for (const Unit& u : UnitTable()) {
    EXPECT_EQ(SiUnit(u.kind).to_si, 1.0) << u.name;
    EXPECT_EQ(FindUnit(u.name), &u) << u.name;
  }
}

TEST(UnitsTest, QuantityNames) {
  EXPECT_EQ(QuantityName(QuantityKind::kPressure), "pressure");
  EXPECT_EQ(QuantityName(QuantityKind::kDimensionless), "dimensionless");
  EXPECT_EQ(KnownUnits(QuantityKind::kVoltage), "V, mV");
  EXPECT_EQ(KnownUnits(QuantityKind::kDimensionless), "-");
}

}  // namespace
}  // namespace hsd
