// BVBS writer: the checksum against the guideline's records (notes rebar-formats.md §2.4), the
// outside-dimension legs of §2.6, and self-consistency of every record written for rc1 and rc6.
#include "core/formats/bvbs.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model/reference_cages.h"

namespace rebarcell::formats {
namespace {

// The records of notes §2.4, whose printed checksums were recomputed there.
const std::vector<std::string> kGuidelineRecords = {
    "BF2D@HjTestPDF@r417@ia@p1@l1000@n10@e0.888@d12@gB500A@s48@v@Gl400@w90@l600@w0@C72@",
    "BF2D@HjTestPDF@r417@ia@p1@l800@n10@e0.710@d12@gB500A@s48@v@Gl100@w180@l600@w180@l100@w0@C71@",
    "BF2D@HjTestPDF@r417@ia@p1@l1224@n10@e1.087@d12@gB500A@s48@v@Gl100@w90@l300@w45@l424@w-45@"
    "l300@w-90@l100@w0@C82@",
    "BF2D@HjTestPDF@r417@ia@p1@l1428@n10@e1.268@d12@gB500A@s48@v@Gl400@w0@r400@w90@w0@l400@w0@C79@",
    "BF3D@HjTestPDF@r417@ia@p1@l1500@n10@e1.332@d12@gB500A@s48@v@Gx294@y0@z0@x0@y288@z0@x0@y0@"
    "z288@x0@y-288@z0@x294@y0@z0@C82@",
    "BFWE@HjTestPDF@r417@ia@p1@l32856@n10@e29.176@d12@gB500A@s48@v@Gl340@w90@l340@w90@l340@w90@"
    "l340@w90@n6@g100@n12@g200@n6@g100@C69@",
    "BF2D@HjAssemblato@rTrave 3-6@i@p1@l1323@n3@e0,520@d8@g@s32@v@Gl90@w135@l300@w90@l300@w90@"
    "l300@w90@l300@w135@l90@w0@C91@",
};

// A parsed record: group, header and geometry fields in order as (identifier, value).
struct Parsed {
  std::string group;
  std::vector<std::pair<char, std::string>> header;
  std::vector<std::pair<char, std::string>> geometry;
  int printed_checksum = -1;
  int computed_checksum = -2;
};

Parsed Parse(const std::string& record) {
  Parsed p;
  const std::size_t c = record.rfind("@C");
  EXPECT_NE(c, std::string::npos) << record;
  if (c == std::string::npos) return p;
  p.computed_checksum = BvbsChecksum(std::string_view(record).substr(0, c + 2));
  p.printed_checksum = std::atoi(record.c_str() + c + 2);
  p.group = record.substr(0, 4);
  char block = 0;
  std::size_t pos = 4;
  while (pos < c) {
    EXPECT_EQ(record[pos], '@') << record << " at " << pos;
    ++pos;
    if (pos >= c) break;
    if (std::isupper(static_cast<unsigned char>(record[pos]))) block = record[pos++];
    if (pos >= c) break;
    const std::size_t end = record.find('@', pos);
    const std::string field = record.substr(pos, end - pos);
    (block == 'H' ? p.header : p.geometry).emplace_back(field[0], field.substr(1));
    pos = end;
  }
  return p;
}

std::string HeaderValue(const Parsed& p, char id) {
  for (const auto& [k, v] : p.header) {
    if (k == id) return v;
  }
  ADD_FAILURE() << "no header field " << id;
  return "";
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find("\r\n", pos);
    EXPECT_NE(end, std::string::npos) << "record without CRLF at " << pos;
    if (end == std::string::npos) break;
    lines.push_back(text.substr(pos, end - pos));
    EXPECT_EQ(lines.back().find('\n'), std::string::npos);
    pos = end + 2;
  }
  return lines;
}

TEST(BvbsChecksum, HandExample) { EXPECT_EQ(BvbsChecksum("abcde@C"), 78); }

TEST(BvbsChecksum, GuidelineRecords) {
  for (const auto& record : kGuidelineRecords) {
    const Parsed p = Parse(record);
    EXPECT_EQ(p.computed_checksum, p.printed_checksum) << record;
  }
  EXPECT_EQ(Parse(kGuidelineRecords[0]).printed_checksum, 72);
  EXPECT_EQ(Parse(kGuidelineRecords[6]).printed_checksum, 91);
}

model::Rebar BarFromVertices(std::vector<Eigen::Vector3d> vertices_m, double radius_m,
                             double diameter_m) {
  model::Rebar bar;
  bar.id = model::RebarId(1);
  bar.mark = "1";
  bar.diameter_m = diameter_m;
  bar.grade = "B500A";
  bar.centerline_Rebar.vertices = std::move(vertices_m);
  bar.centerline_Rebar.bend_radius_m.assign(bar.centerline_Rebar.vertices.size(), radius_m);
  return bar;
}

TEST(WriteBvbs, StraightBarRecord) {
  model::Cage cage;
  cage.bars.push_back(BarFromVertices({{0, 0, 0}, {1.0, 0, 0}}, 0.0, 0.012));
  const std::string out = WriteBvbs(cage, {"TestPDF", "417", "a"});
  const std::string body = "BF2D@HjTestPDF@r417@ia@p1@l1000@n1@e0.888@d12@gB500A@s48@v@Gl1000@w0@C";
  EXPECT_EQ(out, body + std::to_string(BvbsChecksum(body)) + "@\r\n");
}

TEST(WriteBvbs, WorkedExampleOutsideDimensions) {
  // Centreline 370 / R25 90 deg / 756 / R25 90 deg / 370, d = 10: vertex-to-vertex legs are
  // 370 + 25, 756 + 2 * 25, 370 + 25.
  model::Cage cage;
  cage.bars.push_back(BarFromVertices(
      {{0, 0, 0}, {0.395, 0, 0}, {0.395, 0.806, 0}, {0, 0.806, 0}}, 0.025, 0.010));
  const auto lines = Lines(WriteBvbs(cage, {}));
  ASSERT_EQ(lines.size(), 1u);
  const Parsed p = Parse(lines[0]);
  EXPECT_EQ(p.group, "BF2D");
  const std::vector<std::pair<char, std::string>> want = {
      {'l', "400"}, {'w', "90"}, {'l', "816"}, {'w', "90"}, {'l', "400"}, {'w', "0"}};
  EXPECT_EQ(p.geometry, want) << lines[0];
  EXPECT_EQ(HeaderValue(p, 'l'), "1616");
  EXPECT_EQ(HeaderValue(p, 's'), "40");
  EXPECT_EQ(HeaderValue(p, 'd'), "10");
  EXPECT_EQ(p.computed_checksum, p.printed_checksum);
}

TEST(WriteBvbs, SignedAnglesForZigzag) {
  model::Cage cage;
  cage.bars.push_back(
      BarFromVertices({{0, 0, 0}, {0.3, 0, 0}, {0.3, 0.3, 0}, {0.6, 0.3, 0}}, 0.0, 0.010));
  const Parsed p = Parse(Lines(WriteBvbs(cage, {}))[0]);
  ASSERT_EQ(p.geometry.size(), 6u);
  EXPECT_EQ(p.geometry[1].second, "90");
  EXPECT_EQ(p.geometry[3].second, "-90");
}

TEST(WriteBvbs, NonPlanarBarIsBf3d) {
  model::Cage cage;
  cage.bars.push_back(BarFromVertices(
      {{0, 0, 0}, {0.3, 0, 0}, {0.3, 0.3, 0}, {0.3, 0.3, 0.3}}, 0.0, 0.012));
  const Parsed p = Parse(Lines(WriteBvbs(cage, {}))[0]);
  EXPECT_EQ(p.group, "BF3D");
  ASSERT_EQ(p.geometry.size(), 9u);
  EXPECT_EQ(p.geometry[0], (std::pair<char, std::string>{'x', "306"}));  // sharp 90 deg: + d/2 at the bend end
  EXPECT_EQ(p.computed_checksum, p.printed_checksum);
}

TEST(WriteBvbs, BadInputThrows) {
  model::Cage cage;
  cage.bars.push_back(BarFromVertices({{0, 0, 0}, {1.0, 0, 0}}, 0.0, 0.012));
  EXPECT_THROW(WriteBvbs(cage, {"a@b", "", ""}), std::invalid_argument);
  model::Cage bad_mark = cage;
  bad_mark.bars[0].mark = "x@y";
  EXPECT_THROW(WriteBvbs(bad_mark, {}), std::invalid_argument);
  model::Cage no_geometry = cage;
  no_geometry.bars[0].centerline_Rebar.vertices[1] = {0, 0, 0};
  EXPECT_THROW(WriteBvbs(no_geometry, {}), std::invalid_argument);
  model::Cage bad_order = cage;
  bad_order.supplementary.emplace();
  bad_order.supplementary->installation_order = {model::RebarId(99)};
  EXPECT_THROW(WriteBvbs(bad_order, {}), std::invalid_argument);
}

void CheckCage(const std::string& name) {
  const model::Cage cage = model::GenerateReferenceCage(name);
  const auto lines = Lines(WriteBvbs(cage, {"proj", "plan-1", "a"}));
  ASSERT_EQ(lines.size(), cage.bars.size()) << name;
  std::vector<const model::Rebar*> order;
  if (cage.supplementary && !cage.supplementary->installation_order.empty()) {
    for (auto id : cage.supplementary->installation_order) order.push_back(cage.FindBar(id));
  } else {
    for (const auto& b : cage.bars) order.push_back(&b);
  }
  ASSERT_EQ(order.size(), lines.size()) << name;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::string& line = lines[k];
    const model::Rebar& bar = *order[k];
    const Parsed p = Parse(line);
    EXPECT_EQ(p.computed_checksum, p.printed_checksum) << line;
    EXPECT_TRUE(p.group == "BF2D" || p.group == "BF3D") << line;
    EXPECT_EQ(HeaderValue(p, 'p'), bar.label()) << line;
    EXPECT_EQ(HeaderValue(p, 'n'), "1") << line;
    const long total = std::stol(HeaderValue(p, 'l'));
    if (p.group == "BF2D") {
      long sum = 0;
      for (const auto& [id, value] : p.geometry) {
        if (id == 'l') sum += std::stol(value);
      }
      EXPECT_EQ(total, sum) << line;
      EXPECT_EQ(p.geometry.back(), (std::pair<char, std::string>{'w', "0"})) << line;
    } else {
      ASSERT_EQ(p.geometry.size() % 3, 0u) << line;
      double sum = 0;
      for (std::size_t g = 0; g < p.geometry.size(); g += 3) {
        sum += std::hypot(std::stod(p.geometry[g].second), std::stod(p.geometry[g + 1].second),
                          std::stod(p.geometry[g + 2].second));
      }
      // Leg vector components are rounded to whole mm: at most 0.87 mm per leg, plus 0.5 mm for
      // the rounding of each leg length summed into `l`.
      EXPECT_NEAR(static_cast<double>(total), sum, 1.4 * static_cast<double>(p.geometry.size() / 3))
          << line;
    }
    if (bar.shape == model::ShapeKind::kStraight) {
      EXPECT_EQ(p.group, "BF2D") << line;
      EXPECT_EQ(p.geometry.size(), 2u) << line;
    }
    // Outside dimensions are never shorter than the developed centreline length.
    EXPECT_GE(static_cast<double>(total) + 1.0, bar.length_m() * 1000.0) << line;
  }
}

TEST(WriteBvbs, Rc1RecordsAreConsistent) { CheckCage("rc1"); }
TEST(WriteBvbs, Rc6RecordsAreConsistent) { CheckCage("rc6"); }

}  // namespace
}  // namespace rebarcell::formats
