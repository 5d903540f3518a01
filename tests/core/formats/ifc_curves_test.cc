// One test per directrix kind, placement and mapping, against centrelines computed by hand.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/ifc_import.h"
#include "tests/core/formats/ifc_test_util.h"

namespace rebarcell::formats {
namespace {

using Eigen::Vector3d;
using testing::MiniIfc;

std::string Problems(const IfcImportResult& r) {
  std::string s;
  for (const auto& p : r.problems) s += p.where + ": " + p.message + "\n";
  return s;
}

// Imports and returns the only bar; fails the test when there is not exactly one.
model::Rebar OneBar(const MiniIfc& m, IfcImportResult* out = nullptr) {
  IfcImportResult r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_TRUE(r.cage) << Problems(r);
  EXPECT_FALSE(HasErrors(r.problems)) << Problems(r);
  model::Rebar bar;
  if (r.cage && r.cage->bars.size() == 1) {
    bar = r.cage->bars[0];
  } else {
    ADD_FAILURE() << "expected one bar\n" << Problems(r);
  }
  if (out) *out = std::move(r);
  return bar;
}

// Start and end of the centreline in the BIM frame (metres).
Vector3d Start(const model::Rebar& b) { return b.X_CageRebar * b.centerline_Rebar.vertices.front(); }
Vector3d End(const model::Rebar& b) { return b.X_CageRebar * b.centerline_Rebar.vertices.back(); }

void ExpectNear(const Vector3d& a, const Vector3d& b, double tol = 1e-9) {
  EXPECT_LT((a - b).norm(), tol) << a.transpose() << " vs " << b.transpose();
}

TEST(IfcCurvesTest, PolylineGivesItsVerticesWithSharpCorners) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((1000.,0.,0.));"
      "#103=IFCCARTESIANPOINT((1000.,500.,0.));#104=IFCPOLYLINE((#101,#102,#103));\n"
      "#100=IFCSWEPTDISKSOLID(#104,6.,$,$,$);\n";
  const auto b = OneBar(m);
  ASSERT_EQ(b.centerline_Rebar.vertices.size(), 3u);
  EXPECT_DOUBLE_EQ(b.centerline_Rebar.bend_radius_m[1], 0.0);
  EXPECT_NEAR(b.length_m(), 1.5, 1e-12);
  EXPECT_NEAR(b.diameter_m, 0.012, 1e-15);
  EXPECT_EQ(b.shape, model::ShapeKind::kL);
  ExpectNear(Start(b), {0, 0, 0});
  ExpectNear(End(b), {1.0, 0.5, 0});
  // The bar frame: origin at the start, x along the first leg.
  ExpectNear(b.X_CageRebar.rotation().col(0), {1, 0, 0});
}

TEST(IfcCurvesTest, TrimmedLineUsesTheVectorMagnitude) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((10.,20.,30.));#102=IFCDIRECTION((0.,1.,0.));"
      "#103=IFCVECTOR(#102,2.);#104=IFCLINE(#101,#103);\n"
      "#105=IFCTRIMMEDCURVE(#104,(IFCPARAMETERVALUE(0.)),(IFCPARAMETERVALUE(500.)),.T.,.PARAMETER.);\n"
      "#100=IFCSWEPTDISKSOLID(#105,6.,$,0.,500.);\n";
  IfcImportResult r;
  const auto b = OneBar(m, &r);
  EXPECT_NEAR(b.length_m(), 1.0, 1e-12);
  EXPECT_EQ(b.shape, model::ShapeKind::kStraight);
  ExpectNear(Start(b), {0.010, 0.020, 0.030});
  ExpectNear(End(b), {0.010, 1.020, 0.030});
  ASSERT_EQ(r.report.param_treatment.size(), 1u);
  EXPECT_EQ(r.report.param_treatment[0].first, "the directrix's parameter range: whole directrix");
}

TEST(IfcCurvesTest, TrimmedLineByCartesianPoints) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCDIRECTION((1.,0.,0.));"
      "#103=IFCVECTOR(#102,1.);#104=IFCLINE(#101,#103);\n"
      "#106=IFCCARTESIANPOINT((100.,0.,0.));#107=IFCCARTESIANPOINT((400.,0.,0.));\n"
      "#105=IFCTRIMMEDCURVE(#104,(#106),(#107),.T.,.CARTESIAN.);\n"
      "#100=IFCSWEPTDISKSOLID(#105,6.,$,$,$);\n";
  const auto b = OneBar(m);
  ExpectNear(Start(b), {0.1, 0, 0});
  ExpectNear(End(b), {0.4, 0, 0});
}

TEST(IfcCurvesTest, TrimmedCircleInDegreesBothSenses) {
  for (const bool sense : {true, false}) {
    MiniIfc m;
    const std::string trims = sense ? "(IFCPARAMETERVALUE(0.)),(IFCPARAMETERVALUE(90.)),.T."
                                    : "(IFCPARAMETERVALUE(90.)),(IFCPARAMETERVALUE(0.)),.F.";
    m.body =
        "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCAXIS2PLACEMENT3D(#101,$,$);"
        "#103=IFCCIRCLE(#102,100.);\n"
        "#104=IFCTRIMMEDCURVE(#103," + trims + ",.PARAMETER.);\n"
        "#100=IFCSWEPTDISKSOLID(#104,6.,$,$,$);\n";
    const auto b = OneBar(m);
    EXPECT_NEAR(b.length_m(), M_PI / 2 * 0.1, 1e-9) << sense;
    ExpectNear(Start(b), sense ? Vector3d(0.1, 0, 0) : Vector3d(0, 0.1, 0));
    ExpectNear(End(b), sense ? Vector3d(0, 0.1, 0) : Vector3d(0.1, 0, 0));
    // One corner vertex at (0.1, 0.1) carrying the arc radius.
    ASSERT_EQ(b.centerline_Rebar.vertices.size(), 3u);
    EXPECT_NEAR(b.centerline_Rebar.bend_radius_m[1], 0.1, 1e-9);
    ExpectNear(b.X_CageRebar * b.centerline_Rebar.vertices[1], {0.1, 0.1, 0});
    // Every sampled point lies on the circle.
    for (const auto& p : b.SampledCenterline_Cage().points) EXPECT_NEAR(p.norm(), 0.1, 1e-9);
  }
}

TEST(IfcCurvesTest, TrimmedCircleInRadiansAndLargeArcIsSplit) {
  MiniIfc m;
  m.units = "#10=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);\n"
            "#11=IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.);\n#20=IFCUNITASSIGNMENT((#10,#11));\n";
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCAXIS2PLACEMENT3D(#101,$,$);"
      "#103=IFCCIRCLE(#102,50.);\n"
      "#104=IFCTRIMMEDCURVE(#103,(IFCPARAMETERVALUE(0.)),(IFCPARAMETERVALUE(3.14159265358979)),.T.,.PARAMETER.);\n"
      "#100=IFCSWEPTDISKSOLID(#104,5.,$,$,$);\n";
  const auto b = OneBar(m);
  EXPECT_NEAR(b.length_m(), M_PI * 0.05, 1e-9);
  ExpectNear(End(b), {-0.05, 0, 0}, 1e-9);
  // 180 deg as two 90 deg corners.
  EXPECT_EQ(b.centerline_Rebar.vertices.size(), 4u);
  for (const auto& p : b.SampledCenterline_Cage().points) EXPECT_NEAR(p.norm(), 0.05, 1e-9);
}

// Revit style: polyline + trimmed circle (degrees) + polyline; EndParam = 1 + 90 + 1.
TEST(IfcCurvesTest, CompositeOfPolylinesAndArcIsAnLWithItsBendRadius) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((500.,0.,0.));"
      "#103=IFCPOLYLINE((#101,#102));#104=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#103);\n"
      "#105=IFCCARTESIANPOINT((500.,100.,0.));#106=IFCAXIS2PLACEMENT3D(#105,$,$);"
      "#107=IFCCIRCLE(#106,100.);\n"
      "#108=IFCTRIMMEDCURVE(#107,(IFCPARAMETERVALUE(270.)),(IFCPARAMETERVALUE(360.)),.T.,.PARAMETER.);\n"
      "#109=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#108);\n"
      "#110=IFCCARTESIANPOINT((600.,100.,0.));#111=IFCCARTESIANPOINT((600.,600.,0.));"
      "#112=IFCPOLYLINE((#110,#111));#113=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#112);\n"
      "#114=IFCCOMPOSITECURVE((#104,#109,#113),.F.);\n"
      "#100=IFCSWEPTDISKSOLID(#114,6.,$,0.,92.);\n";
  IfcImportResult r;
  const auto b = OneBar(m, &r);
  ASSERT_EQ(b.centerline_Rebar.vertices.size(), 3u);
  ExpectNear(b.X_CageRebar * b.centerline_Rebar.vertices[1], {0.6, 0, 0});
  EXPECT_NEAR(b.centerline_Rebar.bend_radius_m[1], 0.1, 1e-9);
  EXPECT_NEAR(b.length_m(), 0.5 + M_PI / 2 * 0.1 + 0.5, 1e-9);
  EXPECT_EQ(b.shape, model::ShapeKind::kL);
  EXPECT_EQ(r.report.param_treatment[0].first, "the directrix's parameter range: whole directrix");
}

TEST(IfcCurvesTest, CompositeSegmentWithSameSenseFalseIsReversed) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((500.,0.,0.));#102=IFCCARTESIANPOINT((0.,0.,0.));"
      "#103=IFCPOLYLINE((#101,#102));#104=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.F.,#103);\n"
      "#105=IFCCARTESIANPOINT((500.,300.,0.));#106=IFCPOLYLINE((#101,#105));"
      "#107=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#106);\n"
      "#108=IFCCOMPOSITECURVE((#104,#107),.F.);\n"
      "#100=IFCSWEPTDISKSOLID(#108,6.,$,$,$);\n";
  const auto b = OneBar(m);
  ExpectNear(Start(b), {0, 0, 0});
  ExpectNear(End(b), {0.5, 0.3, 0});
  EXPECT_NEAR(b.length_m(), 0.8, 1e-12);
}

// bSI style: IfcIndexedPolyCurve with IfcLineIndex / IfcArcIndex; the 4X3 point list has 2
// attributes, the IFC4 one 1: both are read.
TEST(IfcCurvesTest, IndexedPolyCurveWithArcIndex) {
  for (const std::string tail : {",$", ""}) {
    MiniIfc m;
    m.schema = tail.empty() ? "IFC4" : "IFC4X3_ADD2";
    const double s = 100 * std::sqrt(0.5);
    m.body = "#101=IFCCARTESIANPOINTLIST3D(((0.,0.,0.),(100.,0.,0.),(" + std::to_string(100 + s) +
             "," + std::to_string(100 - s) + ",0.),(200.,100.,0.),(200.,300.,0.))" + tail + ");\n"
             "#102=IFCINDEXEDPOLYCURVE(#101,(IFCLINEINDEX((1,2)),IFCARCINDEX((2,3,4)),IFCLINEINDEX((4,5))),.F.);\n"
             "#100=IFCSWEPTDISKSOLID(#102,6.,$,$,$);\n";
    const auto b = OneBar(m);
    EXPECT_NEAR(b.length_m(), 0.1 + M_PI / 2 * 0.1 + 0.2, 1e-6);
    ASSERT_EQ(b.centerline_Rebar.vertices.size(), 3u);
    ExpectNear(b.X_CageRebar * b.centerline_Rebar.vertices[1], {0.2, 0, 0}, 1e-6);
    EXPECT_NEAR(b.centerline_Rebar.bend_radius_m[1], 0.1, 1e-6);
  }
}

TEST(IfcCurvesTest, IndexedPolyCurveWithoutSegmentsIsAPolyline) {
  MiniIfc m;
  m.body = "#101=IFCCARTESIANPOINTLIST3D(((0.,0.,0.),(100.,0.,0.),(100.,100.,0.)));\n"
           "#102=IFCINDEXEDPOLYCURVE(#101,$,.F.);\n#100=IFCSWEPTDISKSOLID(#102,6.,$,$,$);\n";
  const auto b = OneBar(m);
  EXPECT_NEAR(b.length_m(), 0.2, 1e-12);
}

TEST(IfcCurvesTest, MappedItemsGiveOneBarEachWithScaleAndPlacement) {
  MiniIfc m;
  m.placement =
      "#33=IFCCARTESIANPOINT((1000.,0.,0.));#34=IFCAXIS2PLACEMENT3D(#33,$,$);#35=IFCLOCALPLACEMENT($,#34);\n"
      "#31=IFCCARTESIANPOINT((0.,0.,0.));#36=IFCDIRECTION((0.,0.,1.));#37=IFCDIRECTION((0.,1.,0.));\n"
      "#32=IFCAXIS2PLACEMENT3D(#31,#36,#37);\n#30=IFCLOCALPLACEMENT(#35,#32);\n";
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((100.,0.,0.));"
      "#103=IFCPOLYLINE((#101,#102));#104=IFCSWEPTDISKSOLID(#103,5.,$,0.,1.);\n"
      "#105=IFCSHAPEREPRESENTATION($,'Body','AdvancedSweptSolid',(#104));\n"
      "#106=IFCAXIS2PLACEMENT3D(#101,$,$);#107=IFCREPRESENTATIONMAP(#106,#105);\n"
      "#110=IFCCARTESIANPOINT((0.,0.,0.));#111=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#110,2.,$);\n"
      "#112=IFCCARTESIANPOINT((0.,0.,50.));#113=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#112,$,$);\n"
      "#114=IFCCARTESIANPOINT((0.,0.,100.));#115=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#114,$,$);\n"
      "#100=IFCMAPPEDITEM(#107,#111);#120=IFCMAPPEDITEM(#107,#113);#121=IFCMAPPEDITEM(#107,#115);\n";
  m.items = "#100,#120,#121";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  ASSERT_EQ(r.cage->bars.size(), 3u);
  const auto& a = r.cage->bars[0];
  // Scale 2: twice as long and twice as thick; the placement turns x into y and moves by 1 m.
  EXPECT_NEAR(a.length_m(), 0.2, 1e-12);
  EXPECT_NEAR(a.diameter_m, 0.020, 1e-12);
  ExpectNear(Start(a), {1.0, 0, 0});
  ExpectNear(End(a), {1.0, 0.2, 0});
  ExpectNear(Start(r.cage->bars[2]), {1.0, 0, 0.1});
  EXPECT_NEAR(r.cage->bars[2].length_m(), 0.1, 1e-12);
  EXPECT_EQ(r.cage->bars[0].mark, "T1/1");
  EXPECT_EQ(r.cage->bars[2].mark, "T1/3");
  EXPECT_EQ(r.cage->bars[0].group, "MAIN");  // no pset mark: the role
  EXPECT_EQ(r.report.occurrences.at(0).physical_bars, 3);
}

TEST(IfcCurvesTest, StartEndParamInsideTheRangeTrims) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((1000.,0.,0.));"
      "#103=IFCCARTESIANPOINT((1000.,1000.,0.));#104=IFCPOLYLINE((#101,#102,#103));\n"
      "#100=IFCSWEPTDISKSOLID(#104,6.,$,0.5,2.);\n";
  IfcImportResult r;
  const auto b = OneBar(m, &r);
  ExpectNear(Start(b), {0.5, 0, 0});
  ExpectNear(End(b), {1.0, 1.0, 0});
  EXPECT_NEAR(b.length_m(), 1.5, 1e-12);
  EXPECT_EQ(r.report.WarningCount("trimmed"), 1);
}

TEST(IfcCurvesTest, ZeroToOneOnALongPolylineIsTheWholeBar) {
  MiniIfc m;
  m.body =
      "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((1000.,0.,0.));"
      "#103=IFCCARTESIANPOINT((1000.,1000.,0.));#104=IFCPOLYLINE((#101,#102,#103));\n"
      "#100=IFCSWEPTDISKSOLID(#104,6.,$,0.,1.);\n";
  IfcImportResult r;
  const auto b = OneBar(m, &r);
  EXPECT_NEAR(b.length_m(), 2.0, 1e-12);
  EXPECT_EQ(r.report.WarningCount("trimmed"), 0);
}

TEST(IfcCurvesTest, ConversionBasedInchAndSiPrefixUnits) {
  MiniIfc m;
  m.units = "#10=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);\n"
            "#11=IFCMEASUREWITHUNIT(IFCLENGTHMEASURE(0.0254),#10);\n"
            "#12=IFCDIMENSIONALEXPONENTS(1,0,0,0,0,0,0);\n"
            "#13=IFCCONVERSIONBASEDUNIT(#12,.LENGTHUNIT.,'INCH',#11);\n#20=IFCUNITASSIGNMENT((#13));\n";
  m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((100.,0.,0.));"
           "#103=IFCPOLYLINE((#101,#102));#100=IFCSWEPTDISKSOLID(#103,0.25,$,$,$);\n";
  m.bar_attributes = "$,0.5,$,$,.MAIN.,$";
  IfcImportResult r;
  const auto b = OneBar(m, &r);
  EXPECT_NEAR(b.length_m(), 2.54, 1e-12);
  EXPECT_NEAR(b.diameter_m, 0.0127, 1e-12);
  EXPECT_EQ(r.report.length_unit_name, "inch");

  MiniIfc c;
  c.units = "#10=IFCSIUNIT(*,.LENGTHUNIT.,.CENTI.,.METRE.);\n#20=IFCUNITASSIGNMENT((#10));\n";
  c.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCCARTESIANPOINT((100.,0.,0.));"
           "#103=IFCPOLYLINE((#101,#102));#100=IFCSWEPTDISKSOLID(#103,0.6,$,$,$);\n";
  c.bar_attributes = "$,1.2,$,$,.MAIN.,$";
  const auto cb = OneBar(c);
  EXPECT_NEAR(cb.length_m(), 1.0, 1e-12);
}

TEST(IfcCurvesTest, ClosedRectangularLinkIsClassified) {
  // 4 legs of a 200 x 400 link with 90 deg arcs (r 20) and two 135 deg hooks, as a composite.
  MiniIfc m;
  m.body = "#101=IFCCARTESIANPOINTLIST3D(((0.,0.,0.),(400.,0.,0.),(400.,200.,0.),(0.,200.,0.),(0.,0.,12.),(100.,0.,12.)));\n"
           "#102=IFCINDEXEDPOLYCURVE(#101,(IFCLINEINDEX((1,2,3,4,5,6))),.F.);\n"
           "#100=IFCSWEPTDISKSOLID(#102,6.,$,$,$);\n";
  const auto b = OneBar(m);
  EXPECT_EQ(b.shape, model::ShapeKind::kClosedLink);
}

TEST(IfcCurvesTest, UShape) {
  MiniIfc m;
  m.body = "#101=IFCCARTESIANPOINTLIST3D(((0.,300.,0.),(0.,0.,0.),(500.,0.,0.),(500.,300.,0.)));\n"
           "#102=IFCINDEXEDPOLYCURVE(#101,$,.F.);\n#100=IFCSWEPTDISKSOLID(#102,6.,$,$,$);\n";
  EXPECT_EQ(OneBar(m).shape, model::ShapeKind::kU);
}

}  // namespace
}  // namespace rebarcell::formats
