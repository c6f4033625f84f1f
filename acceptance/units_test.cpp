#include "acceptance/units.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "acceptance/catalog.hpp"

namespace fogrig::acceptance {
namespace {

TEST(Units, AliasesResolveToTheCanonicalUnit) {
  EXPECT_STREQ(find_unit("°/h")->canonical, "deg/h");
  EXPECT_STREQ(find_unit("deg/sqrt(h)")->canonical, "deg/rth");
  EXPECT_STREQ(find_unit("°/√h")->canonical, "deg/rth");
  EXPECT_STREQ(find_unit("°/h/µT")->canonical, "deg/h/uT");
  EXPECT_STREQ(find_unit("°/h/°C")->canonical, "deg/h/C");
  EXPECT_STREQ(find_unit("″")->canonical, "arcsec");
  EXPECT_EQ(find_unit("furlong/fortnight"), nullptr);
  EXPECT_EQ(find_unit("DEG/H"), nullptr);  // exact spelling only
}

TEST(Units, ConvertsWithinAQuantity) {
  EXPECT_DOUBLE_EQ(convert(1.0, "deg/s", "deg/h"), 3600.0);
  EXPECT_DOUBLE_EQ(convert(7200.0, "°/h", "deg/s"), 2.0);
  EXPECT_NEAR(convert(1.0, "rad/s", "deg/h"), 3600.0 * 180.0 / std::numbers::pi, 1e-9);
  EXPECT_DOUBLE_EQ(convert(1.0, "deg", "arcsec"), 3600.0);
  EXPECT_DOUBLE_EQ(convert(2.0, "arcmin", "arcsec"), 120.0);
  EXPECT_NEAR(convert(1.0, "urad", "arcsec"), 0.206264806, 1e-9);
  EXPECT_DOUBLE_EQ(convert(0.01, "%", "ppm"), 100.0);
  EXPECT_DOUBLE_EQ(convert(1e-6, "1", "ppm"), 1.0);
  EXPECT_DOUBLE_EQ(convert(5.0, "mdeg/rth", "deg/rth"), 0.005);
  // The PSD density of white rate noise and the ARW: N [°/√h] = density [°/h/√Hz] / 60.
  EXPECT_DOUBLE_EQ(convert(0.3, "deg/h/rtHz", "deg/rth"), 0.005);
  EXPECT_DOUBLE_EQ(convert(1.0, "deg/h/G", "deg/h/uT"), 0.01);  // 1 G = 100 µT
  EXPECT_DOUBLE_EQ(convert(1.0, "deg/h/nT", "deg/h/uT"), 1000.0);
  EXPECT_DOUBLE_EQ(convert(1.0, "deg/h/K", "deg/h/C"), 1.0);
  EXPECT_DOUBLE_EQ(convert(1.0, "deg/h/(C/h)", "deg/h/(C/min)"), 60.0);
  EXPECT_NEAR(convert(1.0, "m/s^2", "ug"), 1.0 / 9.80665e-6, 1e-6);
  EXPECT_DOUBLE_EQ(convert(3.0, "deg/h", "deg/h"), 3.0);
}

TEST(Units, RejectsAnotherQuantityNamingBoth) {
  try {
    convert(1.0, "deg/h", "ppm");
    FAIL() << "no error";
  } catch (const UnitError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'deg/h' (angular rate)"), std::string::npos) << m;
    EXPECT_NE(m.find("'ppm' (ratio)"), std::string::npos) << m;
  }
  EXPECT_THROW(convert(1.0, "deg/h", "deg/rth"), UnitError);  // a rate is not an ARW
  EXPECT_THROW(convert(1.0, "deg/h", "deg/h/uT"), UnitError);
  EXPECT_THROW(convert(1.0, "arcsec", "deg/h"), UnitError);
  try {
    convert(1.0, "deg/h", "knots");
    FAIL() << "no error";
  } catch (const UnitError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown unit 'knots'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(same_quantity("deg/h", "ppm"));
  EXPECT_TRUE(same_quantity("deg/s", "°/h"));
}

TEST(Units, EveryCatalogueUnitIsKnown) {
  for (int g = 1; g <= 4; ++g)
    for (const auto& e : parameter_catalog(g)) {
      EXPECT_NE(find_unit(e.unit), nullptr) << e.pipeline << " " << e.name << " " << e.unit;
      EXPECT_NE(find_unit(e.emitted_unit), nullptr) << e.name << " " << e.emitted_unit;
    }
  // Every canonical name resolves to itself; a round trip through another unit is exact enough.
  for (const auto& u : known_units()) {
    ASSERT_NE(find_unit(u), nullptr) << u;
    EXPECT_EQ(find_unit(u)->canonical, u);
  }
  EXPECT_NEAR(convert(convert(0.123, "deg/h", "rad/s"), "rad/s", "deg/h"), 0.123, 1e-15);
}

TEST(Catalog, GlobMatch) {
  EXPECT_TRUE(glob_match("sf_g*", "sf_g1"));
  EXPECT_TRUE(glob_match("sf_g*", "sf_g"));
  EXPECT_FALSE(glob_match("sf_g*", "sf_asym_g1"));
  EXPECT_TRUE(glob_match("sf*_g1", "sf_asym_g1"));
  EXPECT_TRUE(glob_match("d??", "d12"));
  EXPECT_FALSE(glob_match("d??", "dphi_x_mag"));
  EXPECT_TRUE(glob_match("*", "anything"));
  EXPECT_TRUE(glob_match("bias_g1", "bias_g1"));
  EXPECT_FALSE(glob_match("bias_g1", "bias_g12"));
  EXPECT_TRUE(glob_match("*_mag", "S_x_mag"));
  EXPECT_FALSE(glob_match("", "x"));
  EXPECT_TRUE(glob_match("", ""));
}

TEST(Catalog, ThermalCoefficientsCarryTheirPhysicalUnit) {
  int found = 0;
  for (const auto& e : parameter_catalog(4)) {
    if (e.pipeline != "thermal" || e.name.rfind("c_", 0) != 0 || e.name.substr(4) != "_g2") continue;
    ++found;
    EXPECT_EQ(e.emitted_unit, "deg/h");
    if (e.name == "c_10_g2") {
      EXPECT_EQ(e.unit, "deg/h/C");
    }
    if (e.name == "c_01_g2") {
      EXPECT_EQ(e.unit, "deg/h/(C/min)");
    }
    if (e.name == "c_00_g2") {
      EXPECT_EQ(e.unit, "deg/h");
    }
    if (e.name == "c_11_g2") {
      EXPECT_EQ(e.unit, "deg/h/C/(C/min)");
    }
  }
  EXPECT_EQ(found, 10);  // p + q ≤ 3
}

}  // namespace
}  // namespace fogrig::acceptance
