// Malformed input: every case must give a clear error naming the line and the entity, and
// never crash or use unbounded memory.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/ifc_import.h"
#include "core/formats/step_reader.h"
#include "tests/core/formats/ifc_test_util.h"

namespace rebarcell::formats {
namespace {

using testing::MiniIfc;

std::string Problems(const IfcImportResult& r) {
  std::string s;
  for (const auto& p : r.problems) s += p.where + ": " + p.message + "\n";
  return s;
}

// True when some error's where contains `where` and its message contains `what`.
bool HasError(const IfcImportResult& r, const std::string& where, const std::string& what) {
  for (const auto& p : r.problems) {
    if (p.severity == Severity::kError && p.where.find(where) != std::string::npos &&
        p.message.find(what) != std::string::npos) {
      return true;
    }
  }
  return false;
}

MiniIfc GoodBar() {
  MiniIfc m;
  m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));\n#102=IFCCARTESIANPOINT((1000.,0.,0.));\n"
           "#103=IFCPOLYLINE((#101,#102));\n#100=IFCSWEPTDISKSOLID(#103,6.,$,$,$);\n";
  return m;
}

// Deterministic bytes (no std:: distributions): a 64-bit LCG.
std::string JunkBytes(std::size_t n, std::uint64_t seed) {
  std::string s(n, '\0');
  std::uint64_t x = seed;
  for (std::size_t i = 0; i < n; ++i) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    s[i] = static_cast<char>(x >> 56);
  }
  return s;
}

TEST(IfcMalformedTest, GoodBaselineImports) {
  const auto r = ImportIfc(GoodBar().Text(), "t.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_EQ(r.cage->bars.size(), 1u);
}

TEST(IfcMalformedTest, DanglingReferenceNamesTheEntityAndLine) {
  MiniIfc m = GoodBar();
  m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));\n#103=IFCPOLYLINE((#101,#999));\n"
           "#100=IFCSWEPTDISKSOLID(#103,6.,$,$,$);\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "#103 IFCPOLYLINE", "refers to #999, which does not exist")) << Problems(r);
  EXPECT_TRUE(HasError(r, "line 19, #103", "#999")) << Problems(r);
  ASSERT_EQ(r.report.skipped.size(), 1u);
  EXPECT_EQ(r.report.skipped[0].entity_id, 50u);
}

TEST(IfcMalformedTest, PlacementCycleIsDetected) {
  MiniIfc m = GoodBar();
  m.placement = "#31=IFCCARTESIANPOINT((0.,0.,0.));\n#32=IFCAXIS2PLACEMENT3D(#31,$,$);\n"
                "#30=IFCLOCALPLACEMENT(#33,#32);\n#33=IFCLOCALPLACEMENT(#30,#32);\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "IFCLOCALPLACEMENT", "cycle")) << Problems(r);
}

TEST(IfcMalformedTest, CurveCycleIsDetected) {
  MiniIfc m = GoodBar();
  m.body = "#104=IFCCOMPOSITECURVESEGMENT(.CONTINUOUS.,.T.,#105);\n"
           "#105=IFCCOMPOSITECURVE((#104),.F.);\n#100=IFCSWEPTDISKSOLID(#105,6.,$,$,$);\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "#105 IFCCOMPOSITECURVE", "cycle")) << Problems(r);
}

TEST(IfcMalformedTest, MappedItemCycleIsDetected) {
  MiniIfc m = GoodBar();
  m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));#106=IFCAXIS2PLACEMENT3D(#101,$,$);\n"
           "#105=IFCSHAPEREPRESENTATION($,'Body','MappedRepresentation',(#100));\n"
           "#107=IFCREPRESENTATIONMAP(#106,#105);\n"
           "#111=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#101,$,$);\n#100=IFCMAPPEDITEM(#107,#111);\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "#107 IFCREPRESENTATIONMAP", "cycle")) << Problems(r);
}

TEST(IfcMalformedTest, DeepPlacementChainIsBounded) {
  MiniIfc m = GoodBar();
  std::ostringstream os;
  os << "#31=IFCCARTESIANPOINT((0.,0.,0.));\n#32=IFCAXIS2PLACEMENT3D(#31,$,$);\n";
  os << "#30=IFCLOCALPLACEMENT(#1000,#32);\n";
  for (int k = 1000; k < 101000; ++k) os << "#" << k << "=IFCLOCALPLACEMENT(#" << k + 1 << ",#32);\n";
  os << "#101000=IFCLOCALPLACEMENT($,#32);\n";
  m.placement = os.str();
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "IFCLOCALPLACEMENT", "deeper than")) << Problems(r);
}

TEST(IfcMalformedTest, WrongTypes) {
  {
    MiniIfc m = GoodBar();
    m.body = "#101=IFCDIRECTION((1.,0.,0.));\n#100=IFCSWEPTDISKSOLID(#101,6.,$,$,$);\n";
    const auto r = ImportIfc(m.Text(), "t.ifc");
    EXPECT_FALSE(r.cage);
    EXPECT_TRUE(HasError(r, "#101 IFCDIRECTION", "expected a curve")) << Problems(r);
  }
  {
    MiniIfc m = GoodBar();
    m.body = "#101=IFCDIRECTION((1.,0.,0.));\n#102=IFCCARTESIANPOINT((0.,0.,0.));\n"
             "#103=IFCPOLYLINE((#102,#101));\n#100=IFCSWEPTDISKSOLID(#103,6.,$,$,$);\n";
    const auto r = ImportIfc(m.Text(), "t.ifc");
    EXPECT_TRUE(HasError(r, "#101 IFCDIRECTION", "expected an IfcCartesianPoint")) << Problems(r);
  }
  {
    MiniIfc m = GoodBar();
    m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));\n#102=IFCCARTESIANPOINT((1000.,0.,0.));\n"
             "#103=IFCPOLYLINE((#101,#102));\n#100=IFCSWEPTDISKSOLID(#103,'six',$,$,$);\n";
    const auto r = ImportIfc(m.Text(), "t.ifc");
    EXPECT_TRUE(HasError(r, "#100 IFCSWEPTDISKSOLID", "Radius: expected a finite number")) << Problems(r);
  }
}

TEST(IfcMalformedTest, AbsurdNumbers) {
  auto with = [](const std::string& coord, const std::string& radius) {
    MiniIfc m = GoodBar();
    m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));\n#102=IFCCARTESIANPOINT((" + coord + ",0.,0.));\n"
             "#103=IFCPOLYLINE((#101,#102));\n#100=IFCSWEPTDISKSOLID(#103," + radius + ",$,$,$);\n";
    return ImportIfc(m.Text(), "t.ifc");
  };
  EXPECT_TRUE(HasError(with("1E308", "6."), "#102 IFCCARTESIANPOINT", "not a plausible position"));
  EXPECT_TRUE(HasError(with("1E999", "6."), "#102 IFCCARTESIANPOINT", "finite number"));
  EXPECT_TRUE(HasError(with("NAN", "6."), "#102 IFCCARTESIANPOINT", "malformed"));
  EXPECT_TRUE(HasError(with("1000.", "-6."), "#100 IFCSWEPTDISKSOLID", "Radius must be positive"));
  EXPECT_TRUE(HasError(with("1000.", "0."), "#100 IFCSWEPTDISKSOLID", "Radius must be positive"));
  EXPECT_TRUE(HasError(with("1000.", "600."), "#100 IFCSWEPTDISKSOLID", "not a plausible bar radius"));
  EXPECT_TRUE(HasError(with("0.", "6."), "#103 IFCPOLYLINE", "fewer than 2 distinct points"));
}

TEST(IfcMalformedTest, MissingUnitsAreAnError) {
  MiniIfc m = GoodBar();
  m.units = "#20=IFCUNITASSIGNMENT(());\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "#1 IFCPROJECT", "no length unit")) << Problems(r);
  // ... unless the caller says what to assume.
  IfcImportOptions o;
  o.assume_length_unit_m = 1e-3;
  const auto r2 = ImportIfc(m.Text(), "t.ifc", o);
  ASSERT_TRUE(r2.cage) << Problems(r2);
  EXPECT_NEAR(r2.cage->bars[0].length_m(), 1.0, 1e-12);
  EXPECT_EQ(r2.report.WarningCount("length_unit_assumed"), 1);
}

TEST(IfcMalformedTest, NoProjectAtAll) {
  std::string t = GoodBar().Text();
  t.replace(t.find("#1=IFCPROJECT"), 2, "#9");
  t.replace(t.find("IFCPROJECT"), 10, "IFCPROJECX");
  const auto r = ImportIfc(t, "t.ifc");
  EXPECT_FALSE(r.cage);
  EXPECT_FALSE(r.problems.empty());
}

TEST(IfcMalformedTest, TruncatedFilesNeverCrash) {
  const std::string t = GoodBar().Text();
  for (std::size_t n = 0; n < t.size(); n += 7) {
    const auto r = ImportIfc(std::string_view(t).substr(0, n), "t.ifc");
    EXPECT_FALSE(r.cage) << "cut at " << n;
    EXPECT_TRUE(HasErrors(r.problems)) << "cut at " << n;
  }
  const auto r = ImportIfc(std::string_view(t).substr(0, t.find("#50=") + 20), "t.ifc");
  EXPECT_TRUE(HasError(r, "#50 IFCREINFORCING", "truncated")) << Problems(r);
}

TEST(IfcMalformedTest, TruncatedRealFile) {
  const char* env = std::getenv("REBARCELL_SHARED_DIR");
  const std::string path = std::string(env && *env ? env : REBARCELL_SHARED_DIR_DEFAULT) +
                           "/data/ifc/IfcReinforcingBar.ifc";
  std::ifstream in(path, std::ios::binary);
  if (!in) GTEST_SKIP() << "shared IFC file " << path << " is absent";
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const double f : {0.1, 0.5, 0.93, 0.999}) {
    const auto r = ImportIfc(std::string_view(bytes).substr(0, static_cast<std::size_t>(f * bytes.size())), "x");
    EXPECT_FALSE(r.cage) << f;
    bool truncated = false;
    for (const auto& p : r.problems) truncated |= p.message.find("truncated") != std::string::npos;
    EXPECT_TRUE(truncated) << f << "\n" << Problems(r);
  }
}

TEST(IfcMalformedTest, BinaryJunkIsNotAStepFile) {
  const auto r = ImportIfc(JunkBytes(1 << 16, 7), "junk.bin");
  EXPECT_FALSE(r.cage);
  EXPECT_TRUE(HasError(r, "line 1", "not a STEP physical file")) << Problems(r);
}

TEST(IfcMalformedTest, HundredMegabytesOfGarbageInTheDataSection) {
  std::string t = "ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n";
  t += JunkBytes(100u << 20, 42);
  const auto r = ImportIfc(t, "garbage.ifc");
  EXPECT_FALSE(r.cage);
  // Problems are capped, not one per bad statement.
  EXPECT_LE(r.problems.size(), IfcImportOptions{}.max_problems + 8);
  EXPECT_TRUE(HasErrors(r.problems));
  EXPECT_NE(r.problems.front().where.find("line "), std::string::npos);
}

TEST(IfcMalformedTest, DeepNestingAndUnbalancedParentheses) {
  std::string deep = "ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCX(";
  deep += std::string(1000000, '(');
  deep += ");\nENDSEC;\nEND-ISO-10303-21;\n";
  auto r = ImportIfc(deep, "deep.ifc");
  EXPECT_TRUE(HasError(r, "line 6, #1 IFCX", "")) << Problems(r);

  MiniIfc m = GoodBar();
  std::string t = m.Text();
  t.replace(t.find("#103=IFCPOLYLINE((#101,#102));"), 31, "#103=IFCPOLYLINE((#101,#102);");
  r = ImportIfc(t, "t.ifc");
  EXPECT_TRUE(HasError(r, "#103 IFCPOLYLINE", "unbalanced")) << Problems(r);
  EXPECT_FALSE(r.cage);
}

TEST(IfcMalformedTest, DuplicateIdsAreReported) {
  MiniIfc m = GoodBar();
  m.body += "#101=IFCCARTESIANPOINT((5.,0.,0.));\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  EXPECT_TRUE(HasError(r, "#101 IFCCARTESIANPOINT", "used twice")) << Problems(r);
}

TEST(IfcMalformedTest, UnknownSchemaMinorVariantIsRead) {
  MiniIfc m = GoodBar();
  m.schema = "IFC4X3_ADD9";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  ASSERT_TRUE(r.cage) << Problems(r);
  EXPECT_EQ(r.report.schema_family, "IFC4X3");
  m.schema = "CONFIG_CONTROL_DESIGN";
  EXPECT_FALSE(ImportIfc(m.Text(), "t.ifc").cage);
}

TEST(IfcMalformedTest, UnsupportedDirectrixSkipsTheBarWithAReason) {
  MiniIfc m = GoodBar();
  m.body = "#101=IFCCARTESIANPOINT((0.,0.,0.));#102=IFCAXIS2PLACEMENT3D(#101,$,$);\n"
           "#103=IFCELLIPSE(#102,10.,5.);\n#100=IFCSWEPTDISKSOLID(#103,6.,$,$,$);\n";
  const auto r = ImportIfc(m.Text(), "t.ifc");
  ASSERT_EQ(r.report.skipped.size(), 1u);
  EXPECT_NE(r.report.skipped[0].reason.find("IFCELLIPSE is not supported"), std::string::npos);
  EXPECT_EQ(r.report.WarningCount("bar_skipped"), 1);
}

TEST(StepReaderTest, StringsCommentsAndEscapes) {
  const std::string t =
      "ISO-10303-21;HEADER;FILE_SCHEMA(('IFC4'));ENDSEC;DATA;\n"
      "/* a comment; with ( and ' */\n"
      "#1=IFCLABEL('it''s; (not) a \\X2\\00F8\\X0\\ \\X\\E9');\n"
      "#7 = IFCX ( 1 , -2.5E-3 , .T. , $ , * , (#1,#2) , IFCREAL(3.) ) ;\n"
      "ENDSEC;END-ISO-10303-21;";
  std::vector<Problem> problems;
  const StepFile f = StepFile::Parse(t, problems);
  EXPECT_TRUE(problems.empty()) << problems.front().message;
  EXPECT_TRUE(f.complete());
  ASSERT_EQ(f.entities().size(), 2u);
  std::vector<StepValue> a;
  std::string err;
  ASSERT_TRUE(f.Attributes(*f.Find(1), a, &err)) << err;
  EXPECT_EQ(a[0].AsString().value(), "it's; (not) a \xC3\xB8 \xC3\xA9");
  const StepEntity* e = f.Find(7);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line, 4u);
  EXPECT_EQ(f.TypeName(*e), "IFCX");
  ASSERT_TRUE(f.Attributes(*e, a, &err)) << err;
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a[0].AsInteger().value(), 1);
  EXPECT_DOUBLE_EQ(a[1].AsNumber().value(), -2.5e-3);
  EXPECT_TRUE(a[2].AsBool().value());
  EXPECT_TRUE(a[3].is_null());
  EXPECT_TRUE(a[4].is_null());
  std::vector<StepValue> items;
  ASSERT_TRUE(a[5].Items(items));
  EXPECT_EQ(items[1].AsRef().value(), 2u);
  EXPECT_EQ(a[6].type_name(), "IFCREAL");
  EXPECT_DOUBLE_EQ(a[6].TypedInner()->AsNumber().value(), 3.0);
  EXPECT_EQ(f.Where(*e), "line 4, #7 IFCX");
}

TEST(StepReaderTest, SparseIdsAndRecoveryAfterABadStatement) {
  const std::string t =
      "ISO-10303-21;HEADER;ENDSEC;DATA;\n#5=A(1);\n#x=B(2);\n#90000000000=C(3);\nENDSEC;END-ISO-10303-21;";
  std::vector<Problem> problems;
  const StepFile f = StepFile::Parse(t, problems);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].where, "line 3");
  ASSERT_TRUE(f.Find(90000000000ULL));
  EXPECT_EQ(f.TypeName(*f.Find(90000000000ULL)), "C");
  EXPECT_TRUE(f.Find(5));
  EXPECT_FALSE(f.Find(6));
}

}  // namespace
}  // namespace rebarcell::formats
