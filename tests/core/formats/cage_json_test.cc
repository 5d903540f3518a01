// Cage JSON v1: every problem kind the reader reports (with its JSON pointer), and round trips
// (read(write(c)) == c field by field; write(read(write(c))) == write(c) byte for byte).
#include "core/formats/cage_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "core/geometry/rigid_transform.h"
#include "core/model/reference_cages.h"

namespace rebarcell::formats {
namespace {

using geometry::RigidTransform;
using Json = nlohmann::ordered_json;

// A small cage by hand: two straight bars crossing with a 5 mm clear gap, a U-bar, a support,
// a placement and complete supplementary data.
model::Cage HandMadeCage() {
  model::Cage c;
  c.name = "hand-made";
  c.source = "test";
  model::Rebar a;
  a.id = model::RebarId(0);
  a.mark = "A-1";
  a.group = "A";
  a.shape = model::ShapeKind::kStraight;
  a.diameter_m = 0.010;
  a.grade = "B500B";
  a.centerline_Rebar.vertices = {{0, 0, 0}, {1.2, 0, 0}};
  a.centerline_Rebar.bend_radius_m = {0, 0};
  a.X_CageRebar = RigidTransform(Eigen::Vector3d(0, 0.3, 0.035));
  model::Rebar b;
  b.id = model::RebarId(1);
  b.mark = "B-1";
  b.group = "B";
  b.shape = model::ShapeKind::kStraight;
  b.diameter_m = 0.008;
  b.grade = "B500B";
  b.centerline_Rebar.vertices = {{0, 0, 0}, {0.6, 0, 0}};
  b.centerline_Rebar.bend_radius_m = {0, 0};
  // Along y, above A with a 5 mm clear gap: z = 0.035 + 0.005 + 0.005 + 0.004.
  b.X_CageRebar = RigidTransform(geometry::RotZ(std::numbers::pi / 2), Eigen::Vector3d(0.5, 0, 0.049));
  model::Rebar u;
  u.id = model::RebarId(7);
  u.mark = "C-1";
  u.group = "C";
  u.shape = model::ShapeKind::kU;
  u.diameter_m = 0.008;
  u.centerline_Rebar.vertices = {{0, 0, 0}, {0.3, 0, 0}, {0.3, 0.2, 0}, {0, 0.2, 0}};
  u.centerline_Rebar.bend_radius_m = {0, 0.032, 0.032, 0};
  u.X_CageRebar = RigidTransform::FromFixedAxisAngles(0.3, -0.2, 1.1, Eigen::Vector3d(2, 2, 0.5));
  c.bars = {a, b, u};
  c.supports.push_back({"chair 1", RigidTransform(Eigen::Vector3d(0.5, 0.3, 0.015)),
                        Eigen::Vector3d(0.05, 0.05, 0.03)});
  c.X_CellCage = RigidTransform(Eigen::Vector3d(1.0, 0.8, 0.45));
  model::SupplementaryData s;
  s.installation_order = {model::RebarId(0), model::RebarId(7), model::RebarId(1)};
  s.grips.push_back({model::RebarId(0), 0, RigidTransform(Eigen::Vector3d(0.2, 0, 0))});
  s.grips.push_back({model::RebarId(0), 2, RigidTransform(Eigen::Vector3d(1.0, 0, 0))});
  s.grips.push_back({model::RebarId(1), 0,
                     RigidTransform::FromFixedAxisAngles(std::numbers::pi, 0, 0.1,
                                                         Eigen::Vector3d(0.1, 0, 0))});
  s.ties.push_back({model::TieId(3), model::RebarId(0), model::RebarId(1),
                    RigidTransform(geometry::RotX(std::numbers::pi), Eigen::Vector3d(0.5, 0.3, 0.04))});
  s.ties.push_back({model::TieId(4), model::RebarId(0), model::RebarId(7),
                    RigidTransform(Eigen::Vector3d(0.9, 0.3, 0.04))});
  s.tie_instructions.push_back({model::RebarId(1), {model::TieId(3)}, {{model::TieId(3), 2}}});
  s.tie_instructions.push_back({model::RebarId(7), {model::TieId(4)}, {}});
  c.supplementary = s;
  return c;
}

void ExpectSameLength(double a, double b, double tol, const std::string& what) {
  if (tol == 0.0) {
    EXPECT_EQ(a, b) << what;
  } else {
    EXPECT_NEAR(a, b, tol * std::max(1.0, std::abs(a))) << what;
  }
}

// Field-by-field comparison. Lengths must match to `length_tol_m` (0 for metre files: bit for
// bit); rotations to 2e-12 rad (quaternions are written with 12 decimals).
void ExpectSamePose(const RigidTransform& a, const RigidTransform& b, double length_tol_m,
                    const std::string& what) {
  for (int i = 0; i < 3; ++i) {
    ExpectSameLength(a.translation()[i], b.translation()[i], length_tol_m, what);
  }
  EXPECT_LE(geometry::RotationAngle(a.rotation(), b.rotation()), 2e-12) << what;
}

void ExpectSameCage(const model::Cage& a, const model::Cage& b, double tol) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.source, b.source);
  ASSERT_EQ(a.bars.size(), b.bars.size());
  for (std::size_t i = 0; i < a.bars.size(); ++i) {
    const model::Rebar& x = a.bars[i];
    const model::Rebar& y = b.bars[i];
    const std::string w = "bar " + x.label();
    EXPECT_EQ(x.id, y.id) << w;
    EXPECT_EQ(x.mark, y.mark) << w;
    EXPECT_EQ(x.group, y.group) << w;
    EXPECT_EQ(x.shape, y.shape) << w;
    ExpectSameLength(x.diameter_m, y.diameter_m, tol, w);
    EXPECT_EQ(x.grade, y.grade) << w;
    ASSERT_EQ(x.centerline_Rebar.vertices.size(), y.centerline_Rebar.vertices.size()) << w;
    ASSERT_EQ(x.centerline_Rebar.bend_radius_m.size(), y.centerline_Rebar.bend_radius_m.size()) << w;
    for (std::size_t k = 0; k < x.centerline_Rebar.vertices.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        ExpectSameLength(x.centerline_Rebar.vertices[k][c], y.centerline_Rebar.vertices[k][c], tol, w);
      }
      ExpectSameLength(x.centerline_Rebar.bend_radius_m[k], y.centerline_Rebar.bend_radius_m[k], tol,
                       w);
    }
    ExpectSamePose(x.X_CageRebar, y.X_CageRebar, tol, w);
  }
  ASSERT_EQ(a.supports.size(), b.supports.size());
  for (std::size_t i = 0; i < a.supports.size(); ++i) {
    EXPECT_EQ(a.supports[i].name, b.supports[i].name);
    ExpectSamePose(a.supports[i].X_CageSupport, b.supports[i].X_CageSupport, tol, "support");
    for (int c = 0; c < 3; ++c) {
      ExpectSameLength(a.supports[i].size_m[c], b.supports[i].size_m[c], tol, "support");
    }
  }
  ASSERT_EQ(a.X_CellCage.has_value(), b.X_CellCage.has_value());
  if (a.X_CellCage) ExpectSamePose(*a.X_CellCage, *b.X_CellCage, tol, "X_CellCage");
  ASSERT_EQ(a.supplementary.has_value(), b.supplementary.has_value());
  if (!a.supplementary) return;
  const model::SupplementaryData& s = *a.supplementary;
  const model::SupplementaryData& t = *b.supplementary;
  EXPECT_EQ(s.installation_order, t.installation_order);
  ASSERT_EQ(s.grips.size(), t.grips.size());
  for (std::size_t i = 0; i < s.grips.size(); ++i) {
    EXPECT_EQ(s.grips[i].bar, t.grips[i].bar);
    EXPECT_EQ(s.grips[i].robot, t.grips[i].robot);
    ExpectSamePose(s.grips[i].X_RebarGrip, t.grips[i].X_RebarGrip, tol, "grip");
  }
  ASSERT_EQ(s.ties.size(), t.ties.size());
  for (std::size_t i = 0; i < s.ties.size(); ++i) {
    EXPECT_EQ(s.ties[i].id, t.ties[i].id);
    EXPECT_EQ(s.ties[i].bar_a, t.ties[i].bar_a);
    EXPECT_EQ(s.ties[i].bar_b, t.ties[i].bar_b);
    ExpectSamePose(s.ties[i].X_CageTie, t.ties[i].X_CageTie, tol, "tie");
  }
  ASSERT_EQ(s.tie_instructions.size(), t.tie_instructions.size());
  for (std::size_t i = 0; i < s.tie_instructions.size(); ++i) {
    EXPECT_EQ(s.tie_instructions[i].bar, t.tie_instructions[i].bar);
    EXPECT_EQ(s.tie_instructions[i].tie_order, t.tie_instructions[i].tie_order);
    ASSERT_EQ(s.tie_instructions[i].releases.size(), t.tie_instructions[i].releases.size());
    for (std::size_t k = 0; k < s.tie_instructions[i].releases.size(); ++k) {
      EXPECT_EQ(s.tie_instructions[i].releases[k].before_tie,
                t.tie_instructions[i].releases[k].before_tie);
      EXPECT_EQ(s.tie_instructions[i].releases[k].robot, t.tie_instructions[i].releases[k].robot);
    }
  }
}

// Byte-for-byte equality, reporting the first line that differs (not the whole file).
void ExpectSameText(const std::string& a, const std::string& b, const std::string& what = "") {
  if (a == b) return;
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  int line = 1;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(sa, la));
    const bool gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga || !gb || la != lb) {
      ADD_FAILURE() << what << " texts differ at line " << line << ":\n  "
                    << (ga ? la : "<end>") << "\n  " << (gb ? lb : "<end>");
      return;
    }
    ++line;
  }
}

std::string Describe(const std::vector<Problem>& problems) {
  std::ostringstream os;
  for (const auto& p : problems) {
    os << (p.severity == Severity::kError ? "error " : "warning ") << "'" << p.where
       << "': " << p.message << "\n";
  }
  return os.str();
}

// The problem at `where` with `severity` whose message contains `text`, or nullptr.
const Problem* FindProblem(const CageReadResult& r, const std::string& where, Severity severity,
                           const std::string& text = "") {
  for (const auto& p : r.problems) {
    if (p.where == where && p.severity == severity && p.message.find(text) != std::string::npos) {
      return &p;
    }
  }
  return nullptr;
}

// Expects an error at `where` (message containing `text`) and no cage.
void ExpectError(const CageReadResult& r, const std::string& where, const std::string& text = "") {
  EXPECT_FALSE(r.cage.has_value());
  EXPECT_NE(FindProblem(r, where, Severity::kError, text), nullptr)
      << "wanted an error at '" << where << "' containing '" << text << "', got:\n"
      << Describe(r.problems);
}

// The hand-made cage as a mm/deg document to mutate.
Json BaseDoc() {
  CageWriteOptions o;
  o.length = LengthUnit::kMillimetre;
  o.angle = AngleUnit::kDegree;
  return Json::parse(WriteCageJson(HandMadeCage(), o));
}

CageReadResult Read(const Json& doc) { return ReadCageJson(doc.dump()); }

TEST(CageJsonTest, BaseDocumentIsValidWithoutProblems) {
  const auto r = Read(BaseDoc());
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  EXPECT_TRUE(r.problems.empty()) << Describe(r.problems);
}

TEST(CageJsonTest, RoundTripInMetresIsExact) {
  const model::Cage c = HandMadeCage();
  const std::string text = WriteCageJson(c);
  const auto r = ReadCageJson(text);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  ExpectSameCage(c, *r.cage, 0.0);
  ExpectSameText(WriteCageJson(*r.cage), text);
}

TEST(CageJsonTest, RoundTripInMillimetresIsByteStable) {
  const model::Cage c = HandMadeCage();
  CageWriteOptions o;
  o.length = LengthUnit::kMillimetre;
  o.angle = AngleUnit::kDegree;
  const std::string text = WriteCageJson(c, o);
  EXPECT_NE(text.find("\"diameter_mm\": 10,"), std::string::npos) << text;
  const auto r = ReadCageJson(text);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  ExpectSameCage(c, *r.cage, 1e-15);
  ExpectSameText(WriteCageJson(*r.cage, o), text);
}

TEST(CageJsonTest, RoundTripWithoutOptionalParts) {
  model::Cage c = HandMadeCage();
  c.supplementary.reset();
  c.X_CellCage.reset();
  c.supports.clear();
  c.name.clear();
  const std::string text = WriteCageJson(c);
  const auto r = ReadCageJson(text);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  ExpectSameCage(c, *r.cage, 0.0);
  ExpectSameText(WriteCageJson(*r.cage), text);
}

// Uniform double in [0, 1) from raw engine bits (not std:: distributions: they differ between
// standard libraries).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

TEST(CageJsonTest, RandomPosesAndLengthsAreByteStableInBothUnits) {
  constexpr std::uint64_t kSeed = 20261213;
  std::mt19937_64 rng(kSeed);
  model::Cage c = HandMadeCage();
  c.supplementary.reset();
  c.bars.resize(1);
  for (int k = 0; k < 1000; ++k) {
    model::Rebar b = c.bars[0];
    b.id = model::RebarId(k + 1);
    b.mark = "R-" + std::to_string(k);
    b.diameter_m = 0.006 + 0.02 * Uniform(rng);
    b.centerline_Rebar.vertices = {{0, 0, 0}, {0.1 + Uniform(rng), Uniform(rng) * 1e-3, 0}};
    Eigen::Vector4d q(Uniform(rng) - 0.5, Uniform(rng) - 0.5, Uniform(rng) - 0.5,
                      Uniform(rng) - 0.5);
    q.normalize();
    b.X_CageRebar = RigidTransform::FromQuaternionWxyz(
        q, Eigen::Vector3d(Uniform(rng) * 6e6, Uniform(rng) * 10 - 5, Uniform(rng) * 1e-4) +
               Eigen::Vector3d(0, 0, 100.0 * k));  // apart: no overlaps
    c.bars.push_back(b);
  }
  for (LengthUnit unit : {LengthUnit::kMetre, LengthUnit::kMillimetre}) {
    CageWriteOptions o;
    o.length = unit;
    const std::string text = WriteCageJson(c, o);
    CageReadOptions ro;
    ro.check_overlaps = false;  // the bars are 100 m apart; keep the test fast
    const auto r = ReadCageJson(text, ro);
    ASSERT_TRUE(r.cage.has_value()) << "seed " << kSeed << "\n" << Describe(r.problems);
    ExpectSameCage(c, *r.cage, unit == LengthUnit::kMetre ? 0.0 : 1e-15);
    ExpectSameText(WriteCageJson(*r.cage, o), text,
                   "seed " + std::to_string(kSeed) + " unit " + std::string(ToString(unit)));
  }
}

TEST(CageJsonTest, WriterIsDeterministicAndOrdersKeys) {
  const std::string a = WriteCageJson(HandMadeCage());
  const std::string b = WriteCageJson(HandMadeCage());
  ExpectSameText(a, b);
  EXPECT_EQ(a.rfind("{\n  \"format\": \"rebarcell-cage\",\n  \"version\": 1,\n  \"units\"", 0), 0u)
      << a.substr(0, 200);
  EXPECT_LT(a.find("\"bars\""), a.find("\"supplementary\""));
}

TEST(CageJsonTest, RobotsAreOneBasedInFilesZeroBasedInCpp) {
  const Json doc = BaseDoc();
  EXPECT_EQ(doc["supplementary"]["grips"][1]["robot"], 3);
  EXPECT_EQ(doc["supplementary"]["tie_instructions"][0]["releases"][0]["robot"], 3);
  const auto r = Read(doc);
  ASSERT_TRUE(r.cage);
  EXPECT_EQ(r.cage->supplementary->grips[1].robot, 2);
  Json bad = doc;
  bad["supplementary"]["grips"][0]["robot"] = 4;
  bad["supplementary"]["grips"][1]["robot"] = 0;
  const auto rb = Read(bad);
  ExpectError(rb, "/supplementary/grips/0/robot", "robots are numbered 1, 2, 3");
  ExpectError(rb, "/supplementary/grips/1/robot", "robots are numbered 1, 2, 3");
}

TEST(CageJsonTest, FixedAxisAnglesInDegreesFollowSeedEquation4) {
  Json doc = BaseDoc();
  doc["bars"][2]["X_CageRebar"] = {{"xyz_mm", {2000, 2000, 500}}, {"rxyz_deg", {30, -20, 110}}};
  const auto r = Read(doc);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  const double d = std::numbers::pi / 180.0;
  const Eigen::Matrix3d R = geometry::RotX(30 * d) * geometry::RotY(-20 * d) * geometry::RotZ(110 * d);
  EXPECT_LE(geometry::RotationAngle(r.cage->bars[2].X_CageRebar.rotation(), R), 1e-12);
  EXPECT_NEAR(r.cage->bars[2].X_CageRebar.translation().x(), 2.0, 1e-12);
  // Radians in a degree file are a unit error; both forms at once are ambiguous.
  doc["bars"][2]["X_CageRebar"] = {{"xyz_mm", {0, 0, 0}}, {"rxyz_rad", {0.1, 0, 0}}};
  ExpectError(Read(doc), "/bars/2/X_CageRebar/rxyz_rad", "declares");
  doc["bars"][2]["X_CageRebar"] = {
      {"xyz_mm", {0, 0, 0}}, {"rxyz_deg", {0, 0, 0}}, {"quat_wxyz", {1, 0, 0, 0}}};
  ExpectError(Read(doc), "/bars/2/X_CageRebar", "not both");
}

// ---- Every problem kind, with its pointer.

TEST(CageJsonProblemsTest, NotValidJsonGivesLineAndColumn) {
  const auto r = ReadCageJson("{\n  \"format\": \"rebarcell-cage\",\n  \"version\": ,\n}");
  ASSERT_EQ(r.problems.size(), 1u) << Describe(r.problems);
  EXPECT_FALSE(r.cage);
  EXPECT_EQ(r.problems[0].where, "");
  EXPECT_NE(r.problems[0].message.find("line 3, column 14"), std::string::npos)
      << r.problems[0].message;
  EXPECT_NE(r.problems[0].message.find("not valid JSON"), std::string::npos);
  ExpectError(ReadCageJson(""), "", "line 1, column 1");
  ExpectError(ReadCageJson("{} trailing"), "", "line 1, column 4");
}

TEST(CageJsonProblemsTest, NanAndInfinityAreRejected) {
  std::string text = BaseDoc().dump(2);
  const std::string key = "\"diameter_mm\": 10";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  for (const std::string bad : {"NaN", "Infinity", "-Infinity", "nan", "inf"}) {
    std::string t = text;
    t.replace(at, key.size(), "\"diameter_mm\": " + bad);
    const auto r = ReadCageJson(t);
    ExpectError(r, "", "NaN and Infinity are not allowed");
  }
  std::string t = text;
  t.replace(at, key.size(), "\"diameter_mm\": 1e999");
  const auto r = ReadCageJson(t);
  ExpectError(r, "", "out of range");
  // The line of the overflowing number.
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(t.begin(), t.begin() +
                                                                    static_cast<long>(at), '\n'));
  ExpectError(r, "", "line " + std::to_string(line) + ",");
}

TEST(CageJsonProblemsTest, HugeLengthAfterConversionIsOutOfRange) {
  Json doc = BaseDoc();
  doc["bars"][0]["centerline"]["points_mm"][1][0] = 1e300;
  ExpectError(Read(doc), "/bars/0/centerline/points_mm/1/0", "out of range");
}

TEST(CageJsonProblemsTest, UnknownOrMissingUnits) {
  Json doc = BaseDoc();
  doc["units"]["length"] = "inch";
  doc["units"]["angle"] = "grad";
  auto r = Read(doc);
  ExpectError(r, "/units/length", "unknown length unit 'inch'");
  ExpectError(r, "/units/angle", "unknown angle unit 'grad'");
  doc.erase("units");
  ExpectError(Read(doc), "/units", "missing");
  doc = BaseDoc();
  doc["units"].erase("angle");
  ExpectError(Read(doc), "/units/angle", "missing");
}

TEST(CageJsonProblemsTest, FieldSuffixMustMatchDeclaredUnit) {
  Json doc = BaseDoc();
  doc["bars"][0].erase("diameter_mm");
  doc["bars"][0]["diameter_m"] = 0.01;
  ExpectError(Read(doc), "/bars/0/diameter_m", "name it 'diameter_mm'");
  doc["bars"][0]["diameter_mm"] = 10;
  ExpectError(Read(doc), "/bars/0/diameter_m", "both");
  doc = BaseDoc();
  doc["bars"][1].erase("diameter_mm");
  ExpectError(Read(doc), "/bars/1/diameter_mm", "missing required field");
}

TEST(CageJsonProblemsTest, EmptyOrDegenerateCentreline) {
  Json doc = BaseDoc();
  doc["bars"][0]["centerline"]["points_mm"] = Json::array();
  doc["bars"][0]["centerline"]["bend_radii_mm"] = Json::array();
  doc["bars"][1]["centerline"]["points_mm"] = {{5, 5, 5}, {5, 5, 5}, {5, 5, 5}};
  doc["bars"][1]["centerline"]["bend_radii_mm"] = {0, 0, 0};
  doc["bars"][2]["centerline"]["points_mm"] = {{1, 2, 3}};
  doc["bars"][2]["centerline"]["bend_radii_mm"] = {0};
  const auto r = Read(doc);
  ExpectError(r, "/bars/0/centerline/points_mm", "empty centreline");
  ExpectError(r, "/bars/1/centerline/points_mm", "fewer than 2 distinct");
  ExpectError(r, "/bars/2/centerline/points_mm", "fewer than 2 distinct");
  doc = BaseDoc();
  doc["bars"][0].erase("centerline");
  ExpectError(Read(doc), "/bars/0/centerline", "missing");
  doc = BaseDoc();
  doc["bars"][0]["centerline"]["bend_radii_mm"] = {0, 0, 0};
  ExpectError(Read(doc), "/bars/0/centerline/bend_radii_mm", "one radius per point");
  doc["bars"][0]["centerline"]["bend_radii_mm"] = {0, -1};
  ExpectError(Read(doc), "/bars/0/centerline/bend_radii_mm/1", "negative");
}

TEST(CageJsonProblemsTest, BendBelowMandrelMinimumIsAWarning) {
  Json doc = BaseDoc();
  // phi 8: mandrel 4 x 8 = 32 mm, centreline radius 16 + 4 = 20 mm. 19 mm is too tight.
  doc["bars"][2]["centerline"]["bend_radii_mm"] = {0, 19, 20, 0};
  auto r = Read(doc);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  EXPECT_NE(FindProblem(r, "/bars/2/centerline/bend_radii_mm/1", Severity::kWarning,
                        "below the mandrel minimum 20 mm"),
            nullptr)
      << Describe(r.problems);
  EXPECT_EQ(FindProblem(r, "/bars/2/centerline/bend_radii_mm/2", Severity::kWarning), nullptr);
  // phi 20 (> 16 mm): 7 phi mandrel, centreline radius 70 + 10 = 80 mm.
  doc["bars"][2]["diameter_mm"] = 20;
  doc["bars"][2]["centerline"]["bend_radii_mm"] = {0, 79, 80, 0};
  r = Read(doc);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  EXPECT_NE(FindProblem(r, "/bars/2/centerline/bend_radii_mm/1", Severity::kWarning, "7φ"),
            nullptr)
      << Describe(r.problems);
  EXPECT_EQ(FindProblem(r, "/bars/2/centerline/bend_radii_mm/2", Severity::kWarning), nullptr);
}

TEST(CageJsonProblemsTest, BendThatDoesNotFitItsLegs) {
  Json doc = BaseDoc();
  // Two 90 degree bends of 150 mm radius on a 200 mm middle leg: 150 + 150 > 200.
  doc["bars"][2]["centerline"]["bend_radii_mm"] = {0, 150, 150, 0};
  ExpectError(Read(doc), "/bars/2/centerline/bend_radii_mm", "do not fit on their legs");
}

TEST(CageJsonProblemsTest, DiameterMustBePositiveAndPlausible) {
  Json doc = BaseDoc();
  doc["bars"][0]["diameter_mm"] = 0;
  doc["bars"][1]["diameter_mm"] = -8;
  doc["bars"][2]["diameter_mm"] = 8000;
  const auto r = Read(doc);
  ExpectError(r, "/bars/0/diameter_mm", "must be positive");
  ExpectError(r, "/bars/1/diameter_mm", "must be positive");
  ExpectError(r, "/bars/2/diameter_mm", "more than 100 mm");
}

TEST(CageJsonProblemsTest, DuplicateIds) {
  Json doc = BaseDoc();
  doc["bars"][2]["id"] = 0;
  doc["supplementary"]["ties"][1]["id"] = 3;
  const auto r = Read(doc);
  ExpectError(r, "/bars/2/id", "duplicate bar id 0 (also at /bars/0)");
  ExpectError(r, "/supplementary/ties/1/id", "duplicate tie id 3");
  doc = BaseDoc();
  doc["bars"][0]["id"] = -1;
  ExpectError(Read(doc), "/bars/0/id", "must not be negative");
  doc["bars"][0]["id"] = 1.5;
  ExpectError(Read(doc), "/bars/0/id", "expected a non-negative integer id");
}

TEST(CageJsonProblemsTest, DuplicateKeysInAnObject) {
  std::string text = BaseDoc().dump(2);
  const std::string key = "\"mark\": \"B-1\",";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "\"mark\": \"B-2\", ");
  ExpectError(ReadCageJson(text), "/bars/1/mark", "duplicate key");
}

TEST(CageJsonProblemsTest, SupplementaryDataNamingMissingBarsOrTies) {
  Json doc = BaseDoc();
  auto& s = doc["supplementary"];
  s["grips"][0]["bar"] = 99;
  s["ties"][0]["bar_a"] = 42;
  s["ties"][1]["bar_b"] = 0;  // same as bar_a
  s["tie_instructions"][0]["tie_order"] = {3, 17};
  s["tie_instructions"][0]["releases"][0]["before_tie"] = 18;
  s["tie_instructions"][1]["bar"] = 55;
  const auto r = Read(doc);
  ExpectError(r, "/supplementary/grips/0/bar", "no bar with that id");
  ExpectError(r, "/supplementary/ties/0/bar_a", "no bar with that id");
  ExpectError(r, "/supplementary/ties/1/bar_b", "two different bars");
  ExpectError(r, "/supplementary/tie_instructions/0/tie_order/1", "no tie with that id");
  ExpectError(r, "/supplementary/tie_instructions/0/releases/0/before_tie", "not in this");
  ExpectError(r, "/supplementary/tie_instructions/1/bar", "no bar with that id");
}

TEST(CageJsonProblemsTest, InstallationOrderMissesOrRepeatsABar) {
  Json doc = BaseDoc();
  doc["supplementary"]["installation_order"] = {0, 7, 0};
  auto r = Read(doc);
  ExpectError(r, "/supplementary/installation_order/2", "appears twice");
  ExpectError(r, "/supplementary/installation_order", "misses 1 bar(s): bar B-1 (id 1)");
  doc["supplementary"]["installation_order"] = {0, 7, 1, 12};
  ExpectError(Read(doc), "/supplementary/installation_order/3", "no bar with that id");
}

TEST(CageJsonProblemsTest, TiesAndGripsAreNotRepeated) {
  Json doc = BaseDoc();
  doc["supplementary"]["grips"][1]["robot"] = 1;  // robot 1 on bar 0 twice
  doc["supplementary"]["tie_instructions"][1]["tie_order"] = {4, 3};  // tie 3 already in [0]
  const auto r = Read(doc);
  ExpectError(r, "/supplementary/grips/1", "twice");
  ExpectError(r, "/supplementary/tie_instructions/1/tie_order/1", "already made");
}

TEST(CageJsonProblemsTest, OverlappingBarsAreListedByMark) {
  Json doc = BaseDoc();
  // Lower B-1 onto A-1: centreline distance 5 mm, radii 5 + 4 = 9 mm, overlap 4 mm > 1 mm.
  doc["bars"][1]["X_CageRebar"]["xyz_mm"] = {500, 0, 40};
  auto r = Read(doc);
  ExpectError(r, "/bars/1", "bar A-1 (id 0) and bar B-1 (id 1) overlap by 4 mm");
  // An overlap within the 1 mm contact tolerance is a contact, not a problem.
  doc["bars"][1]["X_CageRebar"]["xyz_mm"] = {500, 0, 43.5};
  r = Read(doc);
  EXPECT_TRUE(r.cage.has_value()) << Describe(r.problems);
  // A tighter tolerance from the caller reports it.
  CageReadOptions strict;
  strict.contact_tolerance_m = 0.0001;
  ExpectError(ReadCageJson(doc.dump(), strict), "/bars/1", "overlap by 0.5 mm");
}

TEST(CageJsonProblemsTest, UnknownShapeKind) {
  Json doc = BaseDoc();
  doc["bars"][0]["shape"] = "zigzag";
  ExpectError(Read(doc), "/bars/0/shape", "unknown shape kind 'zigzag'");
}

TEST(CageJsonProblemsTest, NonUnitQuaternion) {
  Json doc = BaseDoc();
  doc["bars"][0]["X_CageRebar"]["quat_wxyz"] = {0.9, 0, 0, 0};
  doc["supplementary"]["ties"][0]["X_CageTie"]["quat_wxyz"] = {0, 0, 0, 0};
  const auto r = Read(doc);
  ExpectError(r, "/bars/0/X_CageRebar/quat_wxyz", "not a unit quaternion: |q| = 0.9");
  ExpectError(r, "/supplementary/ties/0/X_CageTie/quat_wxyz", "not a unit quaternion");
}

TEST(CageJsonProblemsTest, WrongJsonTypes) {
  Json doc = BaseDoc();
  doc["bars"][0]["diameter_mm"] = "10";
  doc["bars"][1]["centerline"]["points_mm"][1] = {1, 2};
  doc["bars"][2]["mark"] = 5;
  doc["supports"][0]["size_mm"] = {50, true, 30};
  doc["supplementary"]["grips"] = Json::object();
  doc["name"] = Json::array();
  const auto r = Read(doc);
  ExpectError(r, "/bars/0/diameter_mm", "expected a number, got string");
  ExpectError(r, "/bars/1/centerline/points_mm/1", "expected an array of 3 numbers");
  ExpectError(r, "/bars/2/mark", "expected a string, got number");
  ExpectError(r, "/supports/0/size_mm/1", "expected a number, got boolean");
  ExpectError(r, "/supplementary/grips", "expected an array, got object");
  ExpectError(r, "/name", "expected a string, got array");
  ExpectError(ReadCageJson("[1, 2]"), "", "expected a JSON object at the top level");
  doc = BaseDoc();
  doc["bars"] = {{"id", 1}};
  ExpectError(Read(doc), "/bars", "expected an array of bars");
  doc["bars"] = Json::array();
  ExpectError(Read(doc), "/bars", "at least one bar");
}

TEST(CageJsonProblemsTest, FormatVersionAndUnknownFields) {
  Json doc = BaseDoc();
  doc["version"] = 2;
  doc["format"] = "something-else";
  doc["bars"][0]["diamter_mm"] = 10;  // a typo is a warning, and the missing field an error
  doc["bars"][0].erase("diameter_mm");
  const auto r = Read(doc);
  ExpectError(r, "/version", "unsupported version 2");
  ExpectError(r, "/format", "not a cage file");
  ExpectError(r, "/bars/0/diameter_mm", "missing");
  EXPECT_NE(FindProblem(r, "/bars/0/diamter_mm", Severity::kWarning, "unknown field"), nullptr)
      << Describe(r.problems);
}

TEST(CageJsonProblemsTest, PointerTokensAreEscaped) {
  Json doc = BaseDoc();
  doc["bars"][0]["a/b~c"] = 1;
  const auto r = Read(doc);
  EXPECT_NE(FindProblem(r, "/bars/0/a~1b~0c", Severity::kWarning, "unknown field"), nullptr)
      << Describe(r.problems);
}

TEST(CageJsonProblemsTest, RandomlyDamagedFilesNeverCrashAndAlwaysSayWhy) {
  constexpr std::uint64_t kSeed = 77;
  std::mt19937_64 rng(kSeed);
  const std::string base = BaseDoc().dump(1);
  const std::string alphabet = "{}[],:\"0123456789.eE-+ntfalsruNI/~\\x";
  for (int k = 0; k < 3000; ++k) {
    std::string t = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = static_cast<std::size_t>(rng() % t.size());
      switch (rng() % 3) {
        case 0: t.erase(at, 1 + rng() % 8); break;
        case 1: t.insert(at, 1, alphabet[rng() % alphabet.size()]); break;
        default: t[at] = alphabet[rng() % alphabet.size()]; break;
      }
    }
    const auto r = ReadCageJson(t);
    if (r.cage) {
      EXPECT_FALSE(HasErrors(r.problems)) << "seed " << kSeed << " case " << k;
    } else {
      ASSERT_TRUE(HasErrors(r.problems)) << "seed " << kSeed << " case " << k;
    }
    for (const auto& p : r.problems) {
      EXPECT_FALSE(p.message.empty()) << "seed " << kSeed << " case " << k;
    }
  }
}

TEST(CageJsonProblemsTest, EveryProblemIsReportedAtOnce) {
  Json doc = BaseDoc();
  doc["bars"][0]["diameter_mm"] = -1;
  doc["bars"][1]["shape"] = "zigzag";
  doc["bars"][2]["X_CageRebar"]["quat_wxyz"] = {2, 0, 0, 0};
  doc["supplementary"]["installation_order"] = {0, 7};
  doc["units"]["angle"] = "gon";
  const auto r = Read(doc);
  EXPECT_FALSE(r.cage);
  ExpectError(r, "/bars/0/diameter_mm");
  ExpectError(r, "/bars/1/shape");
  ExpectError(r, "/bars/2/X_CageRebar/quat_wxyz");
  ExpectError(r, "/supplementary/installation_order", "misses");
  ExpectError(r, "/units/angle");
}


// ---- Every reference cage.

TEST(CageJsonReferenceTest, EveryReferenceCageRoundTripsInBothUnitsWithoutProblems) {
  std::vector<std::pair<std::string, std::string>> cages;
  for (const auto& n : model::ReferenceCageNames()) cages.emplace_back(n, "");
  cages.emplace_back("rc3", "helix");
  ASSERT_GE(cages.size(), 7u);
  for (const auto& [name, variant] : cages) {
    const std::string what = name + (variant.empty() ? "" : " " + variant);
    const model::Cage c = model::GenerateReferenceCage(name, variant);
    for (LengthUnit unit : {LengthUnit::kMetre, LengthUnit::kMillimetre}) {
      CageWriteOptions o;
      o.length = unit;
      const std::string text = WriteCageJson(c, o);
      const auto r = ReadCageJson(text);
      ASSERT_TRUE(r.cage.has_value()) << what << "\n" << Describe(r.problems);
      EXPECT_TRUE(r.problems.empty()) << what << "\n" << Describe(r.problems);
      ExpectSameCage(c, *r.cage, unit == LengthUnit::kMetre ? 0.0 : 1e-15);
      ExpectSameText(WriteCageJson(*r.cage, o), text, what + " " + std::string(ToString(unit)));
    }
  }
}

// ---- The schema and the documented example.

std::string ReadSourceFile(const std::string& relative) {
  std::ifstream in(std::string(REBARCELL_SOURCE_DIR) + "/" + relative, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A structural check against the JSON Schema (no validator package is available): follows
// $ref, and checks type, const, enum, required, oneOf/anyOf of alternatives, properties, items
// and additionalProperties: false. Enough to keep the schema, the writer and the doc in step.
class StructuralChecker {
 public:
  explicit StructuralChecker(Json root) : root_(std::move(root)) {}

  std::vector<std::string> Check(const Json& value) {
    errors_.clear();
    Visit(root_, value, "");
    return errors_;
  }

 private:
  const Json& Resolve(const Json& schema) const {
    if (!schema.contains("$ref")) return schema;
    const std::string ref = schema["$ref"].get<std::string>();
    EXPECT_EQ(ref.rfind("#/$defs/", 0), 0u) << ref;
    return Resolve(root_["$defs"][ref.substr(8)]);
  }
  static bool TypeMatches(const std::string& type, const Json& v) {
    if (type == "object") return v.is_object();
    if (type == "array") return v.is_array();
    if (type == "string") return v.is_string();
    if (type == "integer") return v.is_number_integer();
    if (type == "number") return v.is_number();
    if (type == "boolean") return v.is_boolean();
    return false;
  }
  // True when `value` passes `schema` (errors go to a scratch list).
  bool Passes(const Json& schema, const Json& value, const std::string& ptr) {
    std::vector<std::string> saved;
    saved.swap(errors_);
    Visit(schema, value, ptr);
    const bool ok = errors_.empty();
    errors_.swap(saved);
    return ok;
  }
  void Visit(const Json& schema_in, const Json& v, const std::string& ptr) {
    const Json& schema = Resolve(schema_in);
    if (schema.contains("type") && !TypeMatches(schema["type"].get<std::string>(), v)) {
      errors_.push_back(ptr + ": not of type " + schema["type"].get<std::string>());
      return;
    }
    if (schema.contains("const") && schema["const"] != v) errors_.push_back(ptr + ": not const");
    if (schema.contains("enum")) {
      const auto& e = schema["enum"];
      if (std::find(e.begin(), e.end(), v) == e.end()) errors_.push_back(ptr + ": not in enum");
    }
    if (v.is_object()) {
      for (const auto& k : schema.value("required", Json::array())) {
        if (!v.contains(k.get<std::string>())) {
          errors_.push_back(ptr + ": missing required key " + k.get<std::string>());
        }
      }
      const Json props = schema.value("properties", Json::object());
      for (auto it = v.begin(); it != v.end(); ++it) {
        if (props.contains(it.key())) {
          Visit(props[it.key()], it.value(), ptr + "/" + it.key());
        } else if (schema.contains("additionalProperties") &&
                   schema["additionalProperties"] == false) {
          errors_.push_back(ptr + ": key " + it.key() + " not allowed by the schema");
        }
      }
    }
    if (v.is_array() && schema.contains("items")) {
      for (std::size_t i = 0; i < v.size(); ++i) {
        Visit(schema["items"], v[i], ptr + "/" + std::to_string(i));
      }
    }
    if (schema.contains("oneOf")) {
      int passed = 0;
      for (const auto& alt : schema["oneOf"]) passed += Passes(alt, v, ptr) ? 1 : 0;
      if (passed != 1) {
        errors_.push_back(ptr + ": " + std::to_string(passed) + " of the oneOf alternatives hold");
      }
    }
    if (schema.contains("not") && Passes(schema["not"], v, ptr)) {
      errors_.push_back(ptr + ": matches a 'not' schema");
    }
    if (schema.contains("anyOf")) {
      bool any = false;
      for (const auto& alt : schema["anyOf"]) any = any || Passes(alt, v, ptr);
      if (!any) errors_.push_back(ptr + ": none of the anyOf alternatives hold");
    }
  }

  Json root_;
  std::vector<std::string> errors_;
};

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& e : v) s += e + "\n";
  return s;
}

Json Schema() {
  const std::string text = ReadSourceFile("api/schemas/cage.schema.json");
  EXPECT_FALSE(text.empty()) << "api/schemas/cage.schema.json not found";
  return Json::parse(text);
}

// The JSON block that follows the <!-- cage-json-example --> marker in the format doc.
std::string DocExample() {
  const std::string doc = ReadSourceFile("docs/formats/cage-json.md");
  const auto marker = doc.find("<!-- cage-json-example -->");
  EXPECT_NE(marker, std::string::npos) << "example marker missing in docs/formats/cage-json.md";
  const auto start = doc.find("```json\n", marker);
  const auto end = doc.find("```", start + 8);
  EXPECT_NE(start, std::string::npos);
  EXPECT_NE(end, std::string::npos);
  return doc.substr(start + 8, end - start - 8);
}

TEST(CageJsonSchemaTest, SchemaIsDraft202012WithTheTopLevelKeys) {
  const Json schema = Schema();
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  for (const char* k : {"format", "version", "units", "bars"}) {
    const auto& req = schema["required"];
    EXPECT_NE(std::find(req.begin(), req.end(), k), req.end()) << k;
  }
  // Every $ref resolves.
  std::vector<std::string> refs;
  std::function<void(const Json&)> walk = [&](const Json& j) {
    if (j.is_object()) {
      if (j.contains("$ref")) refs.push_back(j["$ref"].get<std::string>());
      for (const auto& [k, v] : j.items()) walk(v);
    } else if (j.is_array()) {
      for (const auto& v : j) walk(v);
    }
  };
  walk(schema);
  EXPECT_GT(refs.size(), 10u);
  for (const auto& r : refs) {
    ASSERT_EQ(r.rfind("#/$defs/", 0), 0u) << r;
    EXPECT_TRUE(schema["$defs"].contains(r.substr(8))) << r;
  }
}

TEST(CageJsonSchemaTest, DocExampleFollowsTheSchemaAndReadsWithoutProblems) {
  const std::string example = DocExample();
  const Json doc = Json::parse(example);
  StructuralChecker checker(Schema());
  EXPECT_EQ(Join(checker.Check(doc)), "");
  const auto r = ReadCageJson(example);
  ASSERT_TRUE(r.cage.has_value()) << Describe(r.problems);
  EXPECT_TRUE(r.problems.empty()) << Describe(r.problems);
  EXPECT_EQ(r.cage->bars.size(), 3u);
  EXPECT_EQ(r.cage->supplementary->grips.size(), 4u);
}

TEST(CageJsonSchemaTest, WrittenFilesFollowTheSchemaInBothUnits) {
  StructuralChecker checker(Schema());
  for (LengthUnit unit : {LengthUnit::kMetre, LengthUnit::kMillimetre}) {
    CageWriteOptions o;
    o.length = unit;
    EXPECT_EQ(Join(checker.Check(Json::parse(WriteCageJson(HandMadeCage(), o)))), "");
  }
  // And the checker does catch a file that breaks the schema.
  Json bad = BaseDoc();
  bad["bars"][0].erase("shape");
  bad["bars"][1]["diameter_m"] = 0.008;  // both suffixes
  const std::string errors = Join(checker.Check(bad));
  EXPECT_NE(errors.find("/bars/0: missing required key shape"), std::string::npos) << errors;
  EXPECT_NE(errors.find("/bars/1: 2 of the oneOf alternatives hold"), std::string::npos) << errors;
}


TEST(CageJsonSchemaTest, WrittenReferenceCagesFollowTheSchema) {
  StructuralChecker checker(Schema());
  for (const auto& name : model::ReferenceCageNames()) {
    const Json doc = Json::parse(WriteCageJson(model::GenerateReferenceCage(name)));
    EXPECT_EQ(Join(checker.Check(doc)), "") << name;
  }
}

}  // namespace
}  // namespace rebarcell::formats
