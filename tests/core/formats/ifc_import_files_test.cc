// The seven public IFC exports in ../shared/data/ifc (see its SOURCES.md): counts, lengths,
// units and the data-quality warnings each one needs.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/ifc_import.h"

namespace rebarcell::formats {
namespace {

std::string IfcDir() {
  const char* env = std::getenv("REBARCELL_SHARED_DIR");
  const std::string shared = env && *env ? env : REBARCELL_SHARED_DIR_DEFAULT;
  return shared + "/data/ifc";
}

IfcImportResult Import(const std::string& name) {
  return ImportIfcFile(IfcDir() + "/" + name);
}

std::string Problems(const IfcImportResult& r) {
  std::string s;
  for (const auto& p : r.problems) {
    s += (p.severity == Severity::kError ? "E " : "W ") + p.where + ": " + p.message + "\n";
  }
  return s;
}

class IfcFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::is_directory(IfcDir())) {
      GTEST_SKIP() << "shared IFC folder " << IfcDir()
                   << " is absent (set REBARCELL_SHARED_DIR to the shared/ folder)";
    }
  }
};

TEST_F(IfcFilesTest, AllplanLiftShaftHas13OccurrencesFor189Bars) {
  const auto r = Import("IfcReinforcingBar.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_FALSE(HasErrors(r.problems)) << Problems(r);
  EXPECT_EQ(r.report.schema_family, "IFC2X3");
  EXPECT_EQ(r.report.exporter, "Allplan");
  EXPECT_DOUBLE_EQ(r.report.length_unit_m, 1e-3);
  EXPECT_NEAR(r.report.plane_angle_unit_rad, M_PI / 180, 1e-12);
  EXPECT_EQ(r.report.bar_occurrences_found, 13);
  EXPECT_EQ(r.report.bars_found, 189);
  EXPECT_EQ(r.cage->bars.size(), 189u);
  EXPECT_TRUE(r.report.skipped.empty());
  // CrossSectionArea in cm^2 on every occurrence.
  EXPECT_EQ(r.report.WarningCount("cross_section_area_cm2"), 13);
  // No "Count of bars/meshes" mismatch: the pset equals the number of mapped items.
  EXPECT_EQ(r.report.WarningCount("count_mismatch"), 0);
  std::set<long> diameters_mm;
  for (const auto& b : r.cage->bars) diameters_mm.insert(std::lround(b.diameter_m * 1000));
  EXPECT_EQ(diameters_mm, (std::set<long>{10, 12, 18}));
  int total = 0;
  for (const auto& o : r.report.occurrences) total += o.physical_bars;
  EXPECT_EQ(total, 189);
}

TEST_F(IfcFilesTest, TeklaSlabHas63OccurrencesFor590Bars) {
  const auto r = Import("330--reinforcingBar--segfault--augmented.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_FALSE(HasErrors(r.problems)) << Problems(r);
  EXPECT_EQ(r.report.exporter, "Tekla");
  EXPECT_DOUBLE_EQ(r.report.plane_angle_unit_rad, 1.0);
  EXPECT_EQ(r.report.bar_occurrences_found, 63);
  EXPECT_EQ(r.report.bars_found, 590);
  EXPECT_EQ(r.report.WarningCount("cross_section_area_zero"), 63);
  // Pset 'Size' 10 / 12 while NominalDiameter = 2r = 12 / 14: the outer diameter.
  EXPECT_GT(r.report.WarningCount("nominal_diameter_outer"), 0);
  // Tekla's StartParam/EndParam are the composite parameter range (lengths + radians).
  ASSERT_EQ(r.report.param_treatment.size(), 1u);
  EXPECT_EQ(r.report.param_treatment[0].second, 590);
  std::map<model::ShapeKind, int> shapes;
  for (const auto& b : r.cage->bars) ++shapes[b.shape];
  EXPECT_GT(shapes[model::ShapeKind::kStraight], 0);
  EXPECT_GT(shapes[model::ShapeKind::kL], 0);
  EXPECT_GT(shapes[model::ShapeKind::kU], 0);
}

TEST_F(IfcFilesTest, BuildingSmartAssemblyHas34StirrupsOf1148mm) {
  const auto r = Import("reinforcing-assembly.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_FALSE(HasErrors(r.problems)) << Problems(r);
  EXPECT_EQ(r.report.schema, "IFC4X3_ADD2");
  EXPECT_EQ(r.report.schema_family, "IFC4X3");
  ASSERT_EQ(r.cage->bars.size(), 34u);
  for (const auto& b : r.cage->bars) {
    EXPECT_NEAR(b.length_m() * 1000, 1148.4, 2.0) << b.label();
    EXPECT_EQ(b.shape, model::ShapeKind::kClosedLink) << b.label();
    EXPECT_NEAR(b.diameter_m, 0.012, 1e-12);
    EXPECT_EQ(b.group, "LIGATURE");  // from the IfcReinforcingBarType
  }
  ASSERT_EQ(r.report.groupings.size(), 1u);
  EXPECT_EQ(r.report.groupings[0].kind, "assembly");
  EXPECT_EQ(r.report.groupings[0].bar_occurrences, 34);
  // Type BarLength 1150 is within 1 % of the centreline: no mismatch warning.
  EXPECT_EQ(r.report.WarningCount("bar_length_mismatch"), 0);
  // Stirrups are spaced along y by the mapped items' LocalOrigin (25, 175, ... 4975 mm).
  EXPECT_NEAR(r.cage->bars.front().X_CageRebar.translation().y(), 0.025 - 0.0, 0.02);
  EXPECT_GT(r.cage->bars.back().X_CageRebar.translation().y(), 4.9);
}

TEST_F(IfcFilesTest, RevitFilesHave7And1And1Bars) {
  const auto a = Import("AlternateRebarExtruder.ifc");
  ASSERT_TRUE(a.cage) << Problems(a);
  EXPECT_FALSE(HasErrors(a.problems)) << Problems(a);
  EXPECT_EQ(a.cage->bars.size(), 7u);
  EXPECT_DOUBLE_EQ(a.report.length_unit_m, 1.0);  // this file is in metres
  EXPECT_EQ(a.report.exporter, "Revit");
  EXPECT_EQ(a.report.WarningCount("bar_length_mismatch"), 0);

  const auto b = Import("340--reinforcingBar--abort--augmented.ifc");
  ASSERT_TRUE(b.cage) << Problems(b);
  EXPECT_FALSE(HasErrors(b.problems)) << Problems(b);
  ASSERT_EQ(b.cage->bars.size(), 1u);
  EXPECT_NEAR(b.cage->bars[0].length_m(), 5.875, 0.01 * 5.875);
  EXPECT_EQ(b.cage->bars[0].shape, model::ShapeKind::kStraight);
  ASSERT_EQ(b.report.groupings.size(), 1u);
  EXPECT_EQ(b.report.groupings[0].kind, "group");

  const auto c = Import("708--reinforcingBar--segfault--augmented.ifc");
  ASSERT_TRUE(c.cage) << Problems(c);
  EXPECT_EQ(c.report.schema_family, "IFC4");
  ASSERT_EQ(c.cage->bars.size(), 1u);
  // BarLength 29.24 is the bar's length in feet.
  EXPECT_EQ(c.report.WarningCount("bar_length_feet"), 1);
  EXPECT_NEAR(c.cage->bars[0].length_m(), 29.2399579353326 * 0.3048, 0.01 * 8.9);
  EXPECT_NEAR(c.cage->bars[0].diameter_m, 0.020, 1e-12);
}

TEST_F(IfcFilesTest, Tekla2018LinkIsFiveClosedLinks140By430) {
  const auto r = Import("1005--reinforcingBar--outOfMemory--augmented.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_FALSE(HasErrors(r.problems)) << Problems(r);
  EXPECT_EQ(r.report.bar_occurrences_found, 1);
  ASSERT_EQ(r.cage->bars.size(), 5u);
  for (const auto& b : r.cage->bars) {
    EXPECT_EQ(b.shape, model::ShapeKind::kClosedLink);
    EXPECT_NEAR(b.diameter_m, 0.014, 1e-12);
    // Straight legs between the bends (corner-to-corner leg minus both tangent lengths).
    const auto& v = b.centerline_Rebar.vertices;
    std::vector<double> legs;
    for (std::size_t i = 1; i + 2 < v.size(); ++i) {
      const double t0 = b.centerline_Rebar.bend_radius_m[i] *
                        std::tan(geometry::TurnAngle(b.centerline_Rebar, i) / 2);
      const double t1 = b.centerline_Rebar.bend_radius_m[i + 1] *
                        std::tan(geometry::TurnAngle(b.centerline_Rebar, i + 1) / 2);
      const double straight = (v[i + 1] - v[i]).norm() - t0 - t1;
      if (straight > 0.1) legs.push_back(straight);
    }
    std::sort(legs.begin(), legs.end());
    ASSERT_EQ(legs.size(), 4u) << b.label();
    EXPECT_NEAR(legs[0] * 1000, 140, 2);
    EXPECT_NEAR(legs[1] * 1000, 140, 2);
    EXPECT_NEAR(legs[2] * 1000, 430, 2);
    EXPECT_NEAR(legs[3] * 1000, 430, 2);
    // 60 mm tails, 135 deg hooks, bend radius 23 mm: 1260 mm of straights + 540 deg of arcs.
    EXPECT_NEAR(b.length_m() * 1000, 1260.24 + 23 * 3 * M_PI, 1.0);
  }
}

TEST_F(IfcFilesTest, ImportIsDeterministic) {
  const auto a = Import("330--reinforcingBar--segfault--augmented.ifc");
  const auto b = Import("330--reinforcingBar--segfault--augmented.ifc");
  ASSERT_TRUE(a.cage && b.cage);
  ASSERT_EQ(a.cage->bars.size(), b.cage->bars.size());
  for (std::size_t k = 0; k < a.cage->bars.size(); ++k) {
    EXPECT_EQ(a.cage->bars[k].centerline_Rebar.vertices, b.cage->bars[k].centerline_Rebar.vertices);
    EXPECT_EQ(a.cage->bars[k].mark, b.cage->bars[k].mark);
  }
  EXPECT_EQ(WriteIfcImportReportJson(a.report, a.problems), WriteIfcImportReportJson(b.report, b.problems));
}

TEST_F(IfcFilesTest, ReportJsonNamesSchemaUnitsAndWarnings) {
  const auto r = Import("IfcReinforcingBar.ifc");
  const std::string j = WriteIfcImportReportJson(r.report, r.problems);
  EXPECT_NE(j.find("\"schema\": \"IFC2X3\""), std::string::npos);
  EXPECT_NE(j.find("\"bars_found\": 189"), std::string::npos);
  EXPECT_NE(j.find("\"cross_section_area_cm2\": 13"), std::string::npos);
  EXPECT_NE(j.find("line 12801, #19269 IFCREINFORCINGBAR"), std::string::npos);
}

}  // namespace
}  // namespace rebarcell::formats
