#include "hsd/model/param_file.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "test_util.h"

namespace hsd {
namespace {

// Every required key at its nominal value as top-level dotted keys, except
// those in skip; a test appends the keys it is about (tables may follow,
// since dotted keys at the top come before any table header).
std::string RequiredKeys(std::initializer_list<std::string_view> skip = {}) {
  std::string text;
  for (const ParamSpec& spec : ParameterTable()) {
    if (!spec.required) continue;
    bool skipped = false;
    for (std::string_view s : skip) skipped = skipped || s == spec.key;
    if (skipped) continue;
    text += std::string(spec.key) + " = " + FormatNumber(spec.nominal) + "\n";
  }
  return text;
}

// The message of the ParamFileError that parsing text throws.
// The ParamFileError f throws, or nothing.
std::optional<ParamFileError> Failure(const std::function<void()>& f) {
  try {
    f();
  } catch (const ParamFileError& e) {
    return e;
  }
  return std::nullopt;
}

// The error of parsing text as t.toml, checked to be at line:column.
std::optional<ParamFileError> FailureAt(const std::string& text, int line,
                                        int column) {
  auto e = Failure([&] { ParseParameterToml(text, "t.toml"); });
  EXPECT_TRUE(e.has_value()) << "no error";
  if (e.has_value()) {
    EXPECT_EQ(e->line(), line);
    EXPECT_EQ(e->column(), column);
  }
  return e;
}

std::string ParseError(const std::string& text,
                       const std::string& name = "t.toml") {
  try {
    ParseParameterToml(text, name);
  } catch (const ParamFileError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a ParamFileError: ") + e.what();
  }
  return "no error";
}

// Each text's ParseError is its message.
void ExpectParseErrors(
    const std::vector<std::pair<std::string, std::string>>& cases) {
  for (const auto& [text, message] : cases) {
    EXPECT_EQ(ParseError(text), message) << text;
  }
}

std::string OverrideError(Parameters* p, std::string_view assignment) {
  try {
    ApplyOverride(p, assignment);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

// Bit for bit, so -0 and the NaN of initial.pressure_2 count as well.
void ExpectSameBits(const Parameters& a, const Parameters& b) {
  for (const ParamSpec& spec : ParameterTable()) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a[spec.id]),
              std::bit_cast<std::uint64_t>(b[spec.id]))
        << spec.key << ": " << FormatNumber(a[spec.id]) << " vs "
        << FormatNumber(b[spec.id]);
  }
}

// A finite, normal double from random bits: all exponents, all mantissas.
double RandomNormal(std::mt19937_64& rng) {
  for (;;) {
    const double v = std::bit_cast<double>(rng());
    if (std::isnormal(v)) return v;
  }
}

// A random valid parameter set that exercises every digit of the printer:
// values from random bits where the range allows, exact bounds sometimes.
Parameters RandomParameters(std::mt19937_64& rng, bool derived_pressure_2) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Parameters p;
  for (const ParamSpec& spec : ParameterTable()) {
    if (spec.id == Param::kInitialPressure2 && derived_pressure_2) continue;
    double v;
    if (std::isfinite(spec.min) && std::isfinite(spec.max) && spec.max != 1) {
      v = spec.min + (spec.max - spec.min) * unit(rng);  // a sensor offset
    } else if (spec.max_kind == Bound::kInclusive && spec.max == 1) {
      v = rng() % 8 == 0 ? 1.0 : 1.0 - unit(rng);  // (0, 1]
    } else if (std::isfinite(spec.min) && std::isfinite(spec.max)) {
      v = spec.min + (spec.max - spec.min) * unit(rng);  // [min, max)
    } else if (spec.min_kind == Bound::kNone) {
      v = rng() % 8 == 0 ? -0.0 : RandomNormal(rng);
    } else {
      v = std::abs(RandomNormal(rng));
      if (spec.min_kind == Bound::kInclusive && rng() % 8 == 0) v = 0.0;
    }
    p.Set(spec.id, v);
  }
  // The cross-checks of Parameters::IsValid.
  p.Set(Param::kTankPressure, p[Param::kSupplyPressure] * unit(rng));
  p.Set(Param::kInitialPosition, p[Param::kStroke] * unit(rng));
  return p;
}

TEST(ParamFileTest, FormatNumberIsShortestAndCompact) {
  EXPECT_EQ(FormatNumber(8e6), "8e6");
  EXPECT_EQ(FormatNumber(1.256e-3), "0.001256");
  EXPECT_EQ(FormatNumber(1e-13), "1e-13");
  EXPECT_EQ(FormatNumber(1e4), "1e4");
  EXPECT_EQ(FormatNumber(1500), "1500");
  EXPECT_EQ(FormatNumber(0.69), "0.69");
  EXPECT_EQ(FormatNumber(-5), "-5");
  EXPECT_EQ(FormatNumber(-0.0), "-0");
  EXPECT_EQ(FormatNumber(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(FormatNumber(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(FormatNumber(-std::numeric_limits<double>::infinity()), "-inf");
  EXPECT_EQ(FormatNumber(std::numeric_limits<double>::quiet_NaN()), "nan");
}

TEST(ParamFileTest, RoundTripIsBitExact) {
  ExpectSameBits(ParseParameterToml(FormatParameterToml(Parameters()), "n"),
                 Parameters());
  std::mt19937_64 rng(20240611);
  for (int i = 0; i < 300; ++i) {
    const Parameters p = RandomParameters(rng, i % 3 == 0);
    FormatOptions options;
    options.comments = i % 2 == 0;
    const std::string text = FormatParameterToml(p, options);
    SCOPED_TRACE(text);
    ExpectSameBits(ParseParameterToml(text, "random.toml"), p);
    if (::testing::Test::HasFailure()) break;
  }
}

TEST(ParamFileTest, FormatWritesEveryKeyWithItsComments) {
  Parameters p;
  p.Set(Param::kLoadMass, 42);
  p.Set(Param::kInitialPressure2, 2e6);
  const std::string text = FormatParameterToml(p);
  EXPECT_NE(text.find("[load]\n"
                      "# m_p: moving mass (piston, rod, load) [kg]\n"
                      "# required; range (0, inf); source: Table 2 (20-125), "
                      "Fig. 2 case\n"
                      "mass = 42.0\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\npressure_2 = 2e6\n"), std::string::npos) << text;

  // While NaN (derived) the key is left out, with a comment saying so.
  const std::string nominal = FormatParameterToml(Parameters());
  EXPECT_EQ(nominal.find("pressure_2 ="), std::string::npos);
  EXPECT_NE(nominal.find("# pressure_2 is omitted: it is derived from the "
                         "other values\n"),
            std::string::npos);

  FormatOptions bare;
  bare.comments = false;
  bare.header = "first\n\nsecond\n";
  const std::string short_text = FormatParameterToml(Parameters(), bare);
  EXPECT_TRUE(short_text.starts_with(
      "# first\n#\n# second\n\n[supply]\npressure = 8e6\n"
      "tank_pressure = 0.0\nsag_resistance = 0.0\nsag_time_constant = 0.05\n"
      "\n[cylinder]\npiston_area = 0.001256\n"))
      << short_text;
}

TEST(ParamFileTest, TablesDottedKeysAndInlineTablesAgree) {
  const std::string base =
      RequiredKeys({"fluid.bulk_modulus", "fluid.density", "load.mass"});
  const std::vector<std::string> forms = {
      base +
          "[fluid]\nbulk_modulus = 1.5e9\ndensity = 850\n"
          "[load]\nmass = 42.0\n",
      base +
          "fluid.bulk_modulus = 1.5e9\nfluid.density = 850\n"
          "load.mass = 42\n",
      base +
          "fluid = { bulk_modulus = 1.5e9, density = 850 }\n"
          "load = { mass = 42 }\n",
  };
  Parameters expected;
  expected.Set(Param::kBulkModulus, 1.5e9);
  expected.Set(Param::kDensity, 850);
  expected.Set(Param::kLoadMass, 42);
  for (const std::string& text : forms) {
    SCOPED_TRACE(text);
    ExpectSameBits(ParseParameterToml(text, "t.toml"), expected);
  }
}

TEST(ParamFileTest, ReservedTablesAreIgnored) {
  const std::string text = RequiredKeys() +
                           "[identification]\n"
                           "cost = 1.5\n"
                           "method = \"levenberg-marquardt\"\n"
                           "[identification.fit]\n"
                           "keys = [\"fluid.bulk_modulus\", \"load.mass\"]\n"
                           "values = [1.7e8, 99.5]\n"
                           "[tuning]\nload.mass = -5\n"
                           "[generator]\nseed = 7\n"
                           "[meta]\ncreated = 2024-06-11T10:00:00Z\n";
  ExpectSameBits(ParseParameterToml(text, "t.toml"), Parameters());
}

TEST(ParamFileTest, ExtraTomlIsAppendedAndLoadsAgain) {
  Parameters p;
  p.Set(Param::kLoadMass, 42);
  FormatOptions options;
  options.extra_toml =
      "[identification]\ncost = 1.5\n[identification.fit]\nx = [1, 2]";
  const std::string text = FormatParameterToml(p, options);
  const std::string tail =
      "g_min = 1e4\n\n"
      "[identification]\ncost = 1.5\n[identification.fit]\nx = [1, 2]\n";
  ASSERT_GE(text.size(), tail.size());
  EXPECT_EQ(text.substr(text.size() - tail.size()), tail);
  ExpectSameBits(ParseParameterToml(text, "t.toml"), p);
}

TEST(ParamFileTest, ExtraTomlMustHoldOnlyReservedTables) {
  auto error = [](const std::string& extra) -> std::string {
    FormatOptions options;
    options.extra_toml = extra;
    try {
      FormatParameterToml(Parameters(), options);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_EQ(error("[pump]\nx = 1\n"),
            "FormatOptions::extra_toml: 'pump' is not a reserved table "
            "(identification, tuning, generator, meta)");
  EXPECT_EQ(error("cost = 1\n"),
            "FormatOptions::extra_toml: 'cost' is not a reserved table "
            "(identification, tuning, generator, meta)");
  EXPECT_EQ(error("[identification\n"),
            "FormatOptions::extra_toml:1:16: Error while parsing table "
            "header: expected ']', saw '\\n'");
  // Alone this is a reserved table, but after the parameters it would be
  // part of [controller].
  EXPECT_EQ(error("identification.cost = 1\n"),
            "FormatOptions::extra_toml: its keys before the first table "
            "header would land in [controller] ('controller.identification'); "
            "start it with a table header such as [identification]");
}

TEST(ParamFileTest, SaveThenLoad) {
  testing::TempDir dir;
  const std::string path = dir.File("drive.toml");
  std::mt19937_64 rng(7);
  const Parameters p = RandomParameters(rng, false);
  SaveParameterFile(path, p);
  EXPECT_EQ(testing::ReadFile(path), FormatParameterToml(p));
  ExpectSameBits(LoadParameterFile(path), p);
}

TEST(ParamFileTest, NominalFileMatchesTheTable) {
  const std::string path = testing::SourcePath("datasets/nominal.toml");
  const Parameters p = LoadParameterFile(path);
  for (const ParamSpec& spec : ParameterTable()) {
    if (std::isnan(spec.nominal)) {
      EXPECT_TRUE(std::isnan(p[spec.id])) << spec.key;
    } else {
      EXPECT_EQ(p[spec.id], spec.nominal) << spec.key;
    }
  }
  // The file is a header comment and then exactly what the formatter
  // writes, so regenerating it is the only way to change it.
  std::istringstream in(testing::ReadFile(path));
  std::string line, rest;
  bool in_header = true;
  while (std::getline(in, line)) {
    if (in_header && line.starts_with("#")) continue;
    if (in_header) {
      in_header = false;
      EXPECT_EQ(line, "") << "header comment must end with an empty line";
      continue;
    }
    rest += line + "\n";
  }
  EXPECT_EQ(rest, FormatParameterToml(Parameters()));
}

TEST(ParamFileTest, MissingFile) {
  testing::TempDir dir;
  const std::string path = dir.File("absent.toml");
  const auto absent = Failure([&] { LoadParameterFile(path); });
  ASSERT_TRUE(absent.has_value()) << "no error";
  EXPECT_EQ(std::string(absent->what()),
            path + ": cannot open parameter file: No such file or directory");
  EXPECT_EQ(absent->file(), path);
  EXPECT_EQ(absent->line(), 0);
  const auto folder = Failure([&] { LoadParameterFile(dir.path().string()); });
  ASSERT_TRUE(folder.has_value()) << "no error";
  EXPECT_EQ(
      std::string(folder->what()),
      dir.path().string() + ": cannot read parameter file: Is a directory");
}

TEST(ParamFileTest, SyntaxErrorsGiveLineAndColumn) {
  ExpectParseErrors({
      {"[load]\nmass = \n",
       "t.toml:2:8: Error while parsing key-value pair: expected value, "
       "saw '\\n'"},
      {"[load\nmass = 1\n",
       "t.toml:1:6: Error while parsing table header: expected ']', saw "
       "'\\n'"},
      {"[load]\nmass = 1\nmass = 2\n",
       "t.toml:3:8: Error while parsing key-value pair: cannot redefine "
       "existing integer 'mass'"},
  });
}

TEST(ParamFileTest, UnknownKeys) {
  ExpectParseErrors({
      {"[load]\nmas = 1\n",
       "t.toml:2: unknown parameter 'load.mas' (did you mean "
       "'load.mass'?)"},
      {"fluid.bulk_modulos = 1\n",
       "t.toml:1: unknown parameter 'fluid.bulk_modulos' (did you mean "
       "'fluid.bulk_modulus'?)"},
      {"[load]\nflux_capacitor = 1\n",
       "t.toml:2: unknown parameter 'load.flux_capacitor'"},
      // A key outside every table is matched by its name.
      {"bulk_modulus = 1\n",
       "t.toml:1: unknown parameter 'bulk_modulus' (did you mean "
       "'fluid.bulk_modulus'?)"},
      {"[load]\nmass = 1\n[load.extra]\nx = 1\n",
       "t.toml:3: unknown parameter 'load.extra'"},
      {"\"load.mass\" = 1\n",
       "t.toml:1: quoted key \"load.mass\" is not section 'load' and "
       "name 'mass'; remove the quotes"},
  });
}

// The error object of a syntax error and of an unknown key: the place, the
// parser's detail, the key and the file.
TEST(ParamFileTest, ErrorsCarryTheirPlaceKeyAndDetail) {
  const auto syntax = FailureAt("[load]\nmass = \n", 2, 8);
  const auto unknown = FailureAt("\n[load]\nmas = 1\n", 3, 0);
  ASSERT_TRUE(syntax.has_value() && unknown.has_value());
  EXPECT_EQ(syntax->detail(),
            "Error while parsing key-value pair: expected value, saw '\\n'");
  EXPECT_EQ(unknown->key(), "load.mas");
  EXPECT_EQ(unknown->file(), "t.toml");
}

TEST(ParamFileTest, UnknownSections) {
  EXPECT_EQ(ParseError("[fluids]\nbulk_modulus = 1\n"),
            "t.toml:1: unknown section 'fluids' (did you mean 'fluid'?)");
  EXPECT_EQ(ParseError("\nfluids.bulk_modulus = 1\n"),
            "t.toml:2: unknown section 'fluids' (did you mean 'fluid'?)");
  EXPECT_EQ(ParseError("[identificaton]\ncost = 1\n"),
            "t.toml:1: unknown section 'identificaton' (did you mean "
            "'identification'?)");
  EXPECT_EQ(ParseError("[pump]\nflow = 1\n"),
            "t.toml:1: unknown section 'pump' (parameter sections: supply, "
            "cylinder, fluid, valve, spool, load, friction, leakage, sensor, "
            "initial, "
            "controller; reserved: identification, tuning, generator, meta)");
  EXPECT_EQ(ParseError("fluid = 5\n"),
            "t.toml:1: 'fluid' is a section and must be a table, not an "
            "integer");
}

TEST(ParamFileTest, MissingRequiredKeysAreAllListed) {
  EXPECT_EQ(ParseError(RequiredKeys({"load.mass"})),
            "t.toml: missing required parameter 'load.mass'");
  EXPECT_EQ(ParseError(RequiredKeys({"load.mass", "fluid.density"})),
            "t.toml: missing required parameters 'fluid.density', "
            "'load.mass'");
  EXPECT_EQ(ParseError(""),
            "t.toml: missing required parameters 'supply.pressure', "
            "'cylinder.piston_area', 'cylinder.area_ratio', "
            "'cylinder.stroke', 'cylinder.dead_volume_1', "
            "'cylinder.dead_volume_2', 'fluid.bulk_modulus', "
            "'fluid.density', 'valve.discharge_coefficient', "
            "'valve.spool_diameter', 'spool.mass', "
            "'spool.spring_stiffness', 'spool.force_gain', 'load.mass'");
}

TEST(ParamFileTest, WrongTypes) {
  EXPECT_EQ(ParseError("[load]\nmass = \"heavy\"\n"),
            "t.toml:2: 'load.mass' must be a number, not a string");
  EXPECT_EQ(ParseError("[load]\nmass = [100]\n"),
            "t.toml:2: 'load.mass' must be a number, not an array");
  EXPECT_EQ(ParseError("[load]\nmass = true\n"),
            "t.toml:2: 'load.mass' must be a number, not a boolean");
  EXPECT_EQ(ParseError("[load]\nmass = { value = 100 }\n"),
            "t.toml:2: 'load.mass' must be a number, not a table");
  EXPECT_EQ(ParseError("[load]\nmass = 1979-05-27\n"),
            "t.toml:2: 'load.mass' must be a number, not a date");
}

TEST(ParamFileTest, OutOfRange) {
  const std::string text =
      "# A drive with a wrong load.\n"
      "[supply]\n"
      "pressure = 8e6\n"
      "\n"
      "[fluid]\n"
      "bulk_modulus = 172e6\n"
      "density = 900\n"
      "\n"
      "[load]\n"
      "# the moving mass\n"
      "\n"
      "mass = -5\n";
  EXPECT_EQ(ParseError(text, "nominal.toml"),
            "nominal.toml:12: 'load.mass' = -5 is outside its allowed range "
            "(0, inf) [kg]");
  EXPECT_EQ(ParseError("[valve]\ndischarge_coefficient = 1.5\n"),
            "t.toml:2: 'valve.discharge_coefficient' = 1.5 is outside its "
            "allowed range (0, 1] [-]");
  EXPECT_EQ(ParseError("[supply]\ntank_pressure = -1e-3\n"),
            "t.toml:2: 'supply.tank_pressure' = -1e-3 is outside its allowed "
            "range [0, inf) [Pa]");
}

TEST(ParamFileTest, NonFiniteValues) {
  EXPECT_EQ(ParseError("[load]\nmass = nan\n"),
            "t.toml:2: 'load.mass' = nan is not a finite number");
  EXPECT_EQ(ParseError("[load]\nforce = inf\n"),
            "t.toml:2: 'load.force' = inf is not a finite number");
  EXPECT_EQ(ParseError("[initial]\npressure_2 = -inf\n"),
            "t.toml:2: 'initial.pressure_2' = -inf is not a finite number");
}

TEST(ParamFileTest, CrossChecksNameTheFile) {
  EXPECT_EQ(ParseError(RequiredKeys() + "supply.tank_pressure = 9e6\n"),
            "t.toml: parameter 'supply.tank_pressure' must be below "
            "'supply.pressure'");
  EXPECT_EQ(ParseError(RequiredKeys() + "initial.position = 0.3\n"),
            "t.toml: parameter 'initial.position' = 0.3 lies outside the "
            "stroke [0, 0.2] of 'cylinder.stroke'");
}

TEST(ParamFileTest, FirstErrorInFileOrderIsReported) {
  // toml++ keeps tables sorted by key; "fluid" sorts before "load", but the
  // load error comes first in the file.
  EXPECT_EQ(ParseError("[load]\nmass = -5\n[fluid]\ndensity = \"x\"\n"),
            "t.toml:2: 'load.mass' = -5 is outside its allowed range (0, inf) "
            "[kg]");
  EXPECT_EQ(ParseError("[zz]\nx = 1\n[fluid]\ndensity = \"x\"\n"),
            "t.toml:1: unknown section 'zz' (parameter sections: supply, "
            "cylinder, fluid, valve, spool, load, friction, leakage, sensor, "
            "initial, "
            "controller; reserved: identification, tuning, generator, meta)");
}

TEST(ParamFileTest, OverridesApply) {
  Parameters p;
  ApplyOverride(&p, "load.mass=250");
  EXPECT_EQ(p[Param::kLoadMass], 250);
  ApplyOverride(&p, "  fluid.bulk_modulus = 1.5e9 ");
  EXPECT_EQ(p[Param::kBulkModulus], 1.5e9);
  ApplyOverride(&p, "load.force=+12.5");
  EXPECT_EQ(p[Param::kLoadForce], 12.5);
  ApplyOverride(&p, "load.force=-3");
  EXPECT_EQ(p[Param::kLoadForce], -3);
  ApplyOverride(&p, "initial.pressure_2=2e6");
  EXPECT_EQ(p[Param::kInitialPressure2], 2e6);
}

TEST(ParamFileTest, OverrideErrors) {
  Parameters p;
  // Each message is "override 'ARG': " and the reason.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"load.mass", "expected KEY=VALUE"},
      {"load.mas=5",
       "unknown parameter 'load.mas' (did you mean 'load.mass'?)"},
      {"flux_capacitor=5", "unknown parameter 'flux_capacitor'"},
      {"load.mass=heavy", "'heavy' is not a number"},
      {"load.mass=5kg", "'5kg' is not a number"},
      {"load.mass=", "'' is not a number"},
      {"load.mass=0x10", "'0x10' is not a number"},
      {"load.mass=-5",
       "'load.mass' = -5 is outside its allowed range (0, inf) [kg]"},
      {"load.mass=inf", "'load.mass' = inf is not a finite number"},
      {"load.mass=nan", "'load.mass' = nan is not a finite number"},
      {"load.mass=1e999", "'load.mass' = 1e999 is not a finite number"},
  };
  for (const auto& [arg, reason] : cases) {
    EXPECT_EQ(OverrideError(&p, arg), "override '" + arg + "': " + reason);
  }
  ExpectSameBits(p, Parameters());
}

TEST(ParamFileTest, ReferenceMarkdownHasOneRowPerKey) {
  const std::string md = ParameterReferenceMarkdown();
  std::istringstream in(md);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), static_cast<std::size_t>(kNumParams) + 2);
  EXPECT_EQ(lines[0],
            "| key | symbol | description | unit | default | range | "
            "required | source |");
  EXPECT_EQ(lines[1], "|---|---|---|---|---|---|---|---|");
  EXPECT_EQ(lines[2],
            "| `supply.pressure` | p_s | supply pressure | Pa | 8e6 | "
            "(0, inf) | yes | Table 2 |");
  EXPECT_NE(md.find("| `initial.pressure_2` | p2(0) | initial rod-side "
                    "pressure (default A1 p1(0) / A2) | Pa | derived | "
                    "[0, inf) | no | docs/model.md default |\n"),
            std::string::npos);
}

TEST(ParamFileTest, HelpTextHasOneLinePerKey) {
  std::istringstream in(ParameterHelpText());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), static_cast<std::size_t>(kNumParams));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const ParamSpec& spec = ParameterTable()[i];
    EXPECT_TRUE(lines[i].starts_with("  " + std::string(spec.key) + " "))
        << lines[i];
    EXPECT_NE(lines[i].find(spec.description), std::string::npos);
    EXPECT_EQ(lines[i].ends_with("(required)"), spec.required) << lines[i];
  }
}

}  // namespace
}  // namespace hsd
