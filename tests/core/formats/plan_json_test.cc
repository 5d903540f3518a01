// Plan JSON: write -> read -> write gives the same bytes and values; every problem comes with
// its JSON pointer; the content hash is stable, ignores the report and changes with a waypoint;
// joints that stay put in a segment are written once (version 2), and version 1 files still read.
#include "core/formats/plan_json.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry/random_generator.h"

namespace rebarcell::formats {
namespace {

PlanDocument SampleDocument() {
  geometry::RandomGenerator rng(42);
  PlanDocument doc;
  doc.cell_name = "default";
  doc.cell_hash = "fnv1a64:00112233445566ff";
  doc.cage_name = "rc1 \"beam\"\n";  // escapes
  doc.cage_hash = "fnv1a64:aabbccddeeff0011";
  doc.seed = 18446744073709551615ULL;  // largest uint64
  doc.timing.speed_override = 0.5;
  doc.timing.tie_dwell_s = 1.0;
  for (int b = 0; b < 3; ++b) {
    planning::BarPlan plan;
    plan.bar = model::RebarId(10 + b);
    plan.seed = rng.NextU64();
    plan.status = b == 2 ? planning::PlanStatus::kNoTieConfiguration : planning::PlanStatus::kSuccess;
    if (b == 2) {
      plan.message = "tie 5 unreachable, q = [0.1, ...]";
      plan.failed_tie = model::TieId(5);
    }
    const planning::SegmentKind kinds[] = {planning::SegmentKind::kTransport,
                                           planning::SegmentKind::kTie};
    for (planning::SegmentKind kind : kinds) {
      if (b == 2) break;
      planning::Segment seg;
      seg.kind = kind;
      seg.motion = kind == planning::SegmentKind::kTie ? planning::MotionKind::kFreeSpace
                                                       : planning::MotionKind::kBarCarry;
      if (kind == planning::SegmentKind::kTie) {
        seg.tie = model::TieId(3 + b);
        seg.robot = 2;
        seg.tie_contact = true;
        seg.bar_in_place = true;
      } else {
        seg.robot = 0;
        seg.gripping = {0, 1};
      }
      // Transport: every joint and the bar move. Tie: only robot 2 (joints 9..17) moves, the
      // bar stays in its place.
      const bool tie = kind == planning::SegmentKind::kTie;
      for (int i = 0; i < 5; ++i) {
        planning::Waypoint w;
        for (int j = 0; j < planning::kCellDof; ++j) w.q[j] = rng.Uniform(-3.0, 3.0);
        w.X_CellBar = geometry::RigidTransform::FromFixedAxisAngles(
            rng.Uniform(-3, 3), rng.Uniform(-1.5, 1.5), rng.Uniform(-3, 3),
            Eigen::Vector3d(rng.Uniform(0, 4), rng.Uniform(0, 2), 1e-20));
        if (tie && i > 0) {
          const planning::Waypoint& first = seg.waypoints.front();
          for (int j = 0; j < planning::kCellDof; ++j) {
            if (j < 9 || j >= 18) w.q[j] = first.q[j];
          }
          w.X_CellBar = first.X_CellBar;
        }
        seg.waypoints.push_back(w);
      }
      plan.segments.push_back(seg);
    }
    std::array<kinematics::JointLimits, planning::kCellDof> limits{};
    for (auto& l : limits) l = {-4.0, 4.0, 2.0, 5.0};
    std::vector<std::optional<int>> dwell(plan.segments.size());
    if (plan.segments.size() == 2) dwell[1] = 2;
    const planning::TimedBarPlan timed =
        planning::TimeParameterizeSegments(limits, plan.segments, dwell, doc.timing);
    doc.bars.push_back(MakePlanJsonBar(plan, "M-" + std::to_string(b), timed, b == 1));
  }
  doc.report = {3, 2, 1, 1, false, 12.345, 20.5, 42.0, 1234.5};
  return doc;
}

TEST(PlanJson, RoundTripGivesIdenticalBytesAndValues) {
  const PlanDocument doc = SampleDocument();
  const std::string text = WritePlanJson(doc);
  const PlanReadResult read = ReadPlanJson(text);
  for (const Problem& p : read.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(read.document);
  EXPECT_EQ(WritePlanJson(*read.document), text);
  EXPECT_EQ(read.content_hash, PlanContentHash(doc));
  const PlanDocument& d = *read.document;
  EXPECT_EQ(d.cage_name, doc.cage_name);
  EXPECT_EQ(d.seed, doc.seed);
  EXPECT_EQ(d.joint_names, doc.joint_names);
  ASSERT_EQ(d.bars.size(), 3u);
  for (std::size_t b = 0; b < 3; ++b) {
    const PlanJsonBar& x = d.bars[b];
    const PlanJsonBar& y = doc.bars[b];
    EXPECT_EQ(x.bar, y.bar);
    EXPECT_EQ(x.mark, y.mark);
    EXPECT_EQ(x.status, y.status);
    EXPECT_EQ(x.message, y.message);
    EXPECT_EQ(x.seed, y.seed);
    EXPECT_EQ(x.failed_tie, y.failed_tie);
    EXPECT_EQ(x.reused, y.reused);
    EXPECT_EQ(x.cycle_time_s, y.cycle_time_s);
    ASSERT_EQ(x.segments.size(), y.segments.size());
    for (std::size_t s = 0; s < x.segments.size(); ++s) {
      const PlanJsonSegment& a = x.segments[s];
      const PlanJsonSegment& c = y.segments[s];
      EXPECT_EQ(a.kind, c.kind);
      EXPECT_EQ(a.motion, c.motion);
      EXPECT_EQ(a.tie, c.tie);
      EXPECT_EQ(a.robot, c.robot);
      EXPECT_EQ(a.gripping, c.gripping);
      EXPECT_EQ(a.bar_in_place, c.bar_in_place);
      EXPECT_EQ(a.tie_contact, c.tie_contact);
      EXPECT_EQ(a.dwell_waypoint, c.dwell_waypoint);
      ASSERT_EQ(a.waypoints.size(), c.waypoints.size());
      for (std::size_t i = 0; i < a.waypoints.size(); ++i) {
        EXPECT_EQ(a.waypoints[i].t_s, c.waypoints[i].t_s);
        EXPECT_EQ(a.waypoints[i].q, c.waypoints[i].q);  // bit-exact doubles
        EXPECT_EQ(a.waypoints[i].bar_xyz_m, c.waypoints[i].bar_xyz_m);
        EXPECT_EQ(a.waypoints[i].bar_quat_wxyz, c.waypoints[i].bar_quat_wxyz);
      }
    }
    ASSERT_EQ(x.tie_events.size(), y.tie_events.size());
    for (std::size_t e = 0; e < x.tie_events.size(); ++e) {
      EXPECT_EQ(x.tie_events[e].tie, y.tie_events[e].tie);
      EXPECT_EQ(x.tie_events[e].t_s, y.tie_events[e].t_s);
    }
  }
  EXPECT_EQ(d.bars[0].tie_events.size(), 1u);
  EXPECT_EQ(d.report.bars_failed, 1);
  EXPECT_EQ(d.report.planning_wall_s, 12.345);
  EXPECT_EQ(d.report.ties_per_hour, 1234.5);
}

TEST(PlanJson, HashIsStableIgnoresReportAndChangesWithAWaypoint) {
  PlanDocument doc = SampleDocument();
  const std::string h = PlanContentHash(doc);
  EXPECT_EQ(h.size(), 8u + 16u);
  EXPECT_EQ(h.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(PlanContentHash(SampleDocument()), h);
  doc.report.planning_wall_s = 99.0;  // wall clock: not hashed
  doc.report.verified = true;
  EXPECT_EQ(PlanContentHash(doc), h);
  PlanDocument changed = doc;
  changed.bars[1].segments[0].waypoints[3].q[17] =
      std::nextafter(changed.bars[1].segments[0].waypoints[3].q[17], 10.0);
  EXPECT_NE(PlanContentHash(changed), h);
  changed = doc;
  changed.bars[0].segments[1].waypoints[0].t_s += 1e-3;
  EXPECT_NE(PlanContentHash(changed), h);
  // The reader checks the stated hash against the bytes.
  std::string text = WritePlanJson(doc);
  const std::size_t at = text.find("\"mark\":\"M-1\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 12, "\"mark\":\"M-9\"");
  const PlanReadResult read = ReadPlanJson(text);
  EXPECT_FALSE(read.document);
  ASSERT_EQ(read.problems.size(), 1u);
  EXPECT_EQ(read.problems[0].where, "/content_hash");
}

bool HasProblemAt(const PlanReadResult& r, const std::string& where) {
  return std::any_of(r.problems.begin(), r.problems.end(),
                     [&](const Problem& p) { return p.where == where; });
}

TEST(PlanJson, ReportsEveryProblemWithItsPointer) {
  std::string text = WritePlanJson(SampleDocument());
  auto replace = [&](const std::string& from, const std::string& to) {
    const std::size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  replace("\"version\":2", "\"version\":7");
  replace("\"kind\":\"tie\"", "\"kind\":\"dance\"");
  replace("\"robot\":3", "\"robot\":4");
  replace("\"gripping\":[1,2]", "\"gripping\":[1,\"2\"]");
  replace("\"unit\":\"rad\"", "\"unit\":\"deg\"");
  replace("\"speed_override\":0.5", "\"speed_override\":1.5");
  replace("\"quat_wxyz\":[", "\"quat_wxyz\":[2,");
  replace("\"bars_total\":3", "\"bars_total\":-3");
  const PlanReadResult r = ReadPlanJson(text);
  EXPECT_FALSE(r.document);
  for (const char* where : {"/version", "/bars/0/segments/1/kind", "/bars/0/segments/1/robot",
                            "/bars/0/segments/0/gripping/1", "/joints/3/unit",
                            "/timing/speed_override",
                            "/bars/0/segments/0/bar/0/quat_wxyz",
                            "/report/bars_total", "/content_hash"}) {
    EXPECT_TRUE(HasProblemAt(r, where)) << where;
  }
  for (const Problem& p : r.problems) {
    EXPECT_FALSE(p.message.empty());
    EXPECT_EQ(p.severity, Severity::kError);
  }

  // Missing members, wrong sizes, times going backwards.
  text = WritePlanJson(SampleDocument());
  replace("\"seed\":18446744073709551615,", "");
  replace("\"q_first\":[", "\"q_first\":[0,");
  replace("\"t_s\":[0,", "\"t_s\":[90,");
  replace("\"moving\":[9,", "\"moving\":[9,9,");
  replace("\"cage\":{\"name\"", "\"cage\":{\"nam\"");
  const PlanReadResult r2 = ReadPlanJson(text);
  EXPECT_FALSE(r2.document);
  EXPECT_TRUE(HasProblemAt(r2, "/seed"));
  EXPECT_TRUE(HasProblemAt(r2, "/bars/0/segments/0/q_first"));
  EXPECT_TRUE(HasProblemAt(r2, "/bars/0/segments/0/t_s/1"));
  EXPECT_TRUE(HasProblemAt(r2, "/bars/0/segments/1/moving/1"));
  EXPECT_TRUE(HasProblemAt(r2, "/cage/name"));

  // Not JSON, not an object.
  EXPECT_FALSE(ReadPlanJson("{\"format\":").problems.empty());
  EXPECT_TRUE(HasProblemAt(ReadPlanJson("[]"), ""));
  EXPECT_TRUE(HasProblemAt(ReadPlanJson("{}"), "/format"));
}

TEST(PlanJson, EmptyHashWrongFormatAndOddKeysAreProblems) {
  std::string text = WritePlanJson(SampleDocument());
  const std::size_t at = text.find("\"content_hash\":\"fnv1a64:");
  ASSERT_NE(at, std::string::npos);
  text.replace(at + 16, 24, "");  // "content_hash":""
  EXPECT_TRUE(HasProblemAt(ReadPlanJson(text), "/content_hash"));
  text = WritePlanJson(SampleDocument());
  text.replace(text.find("\"rebarcell.plan\""), 16, "\"\"");
  text.replace(text.find("\"version\":2"), 11, "\"version\":0");
  text.replace(0, 1, "{\"a/b~c\":1,");
  const PlanReadResult r = ReadPlanJson(text);
  EXPECT_TRUE(HasProblemAt(r, "/format"));
  EXPECT_TRUE(HasProblemAt(r, "/version"));
  EXPECT_TRUE(HasProblemAt(r, "/a~1b~0c"));  // RFC 6901 escaping
}

// Nothing crashes on input: every truncation, random byte changes (seeded), deep nesting.
TEST(PlanJson, DamagedInputGivesProblemsNeverACrash) {
  const std::string text = WritePlanJson(SampleDocument());
  for (std::size_t n = 0; n < text.size(); n += 13) {
    const PlanReadResult r = ReadPlanJson(std::string_view(text).substr(0, n));
    EXPECT_FALSE(r.document) << "prefix " << n;
    EXPECT_FALSE(r.problems.empty()) << "prefix " << n;
  }
  // A changed byte in the hashed part breaks the JSON, a check, or the content hash, so no
  // document comes back; a change in the report may still read, but never crashes.
  const std::size_t hashed_end = text.find(",\"content_hash\"");
  ASSERT_NE(hashed_end, std::string::npos);
  geometry::RandomGenerator rng(7);
  int rejected = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bad = text;
    const std::size_t at = static_cast<std::size_t>(rng.NextU64() % hashed_end);
    bad[at] = static_cast<char>(rng.NextU64() % 256);
    if (bad == text) continue;
    const PlanReadResult r = ReadPlanJson(bad);
    EXPECT_FALSE(r.document) << "seed 7, trial " << trial << ", byte " << at;
    EXPECT_FALSE(r.problems.empty()) << "seed 7, trial " << trial;
    ++rejected;
  }
  EXPECT_GT(rejected, 250);
  for (std::size_t at = hashed_end; at < text.size(); ++at) {
    std::string bad = text;
    bad[at] = 'x';
    const PlanReadResult r = ReadPlanJson(bad);
    if (!r.document) {
      EXPECT_FALSE(r.problems.empty()) << "byte " << at;
    }
  }
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  EXPECT_FALSE(ReadPlanJson(deep).problems.empty());
  EXPECT_FALSE(ReadPlanJson(std::string(100000, '{')).problems.empty());
}

// Version 2: a segment's joints that never leave their first value are written once, in
// "q_first", and a bar that stays put once; the rest per waypoint.
TEST(PlanJson, JointsThatStayPutAreWrittenOnce) {
  const std::string text = WritePlanJson(SampleDocument());
  // The tie segment of bar 0: robot 2's nine joints move, the bar is one pose.
  const std::size_t tie = text.find("\"kind\":\"tie\"");
  ASSERT_NE(tie, std::string::npos);
  const std::string seg = text.substr(tie, text.find("\"kind\":", tie + 1) - tie);
  EXPECT_NE(seg.find("\"moving\":[9,10,11,12,13,14,15,16,17],"), std::string::npos) << seg;
  EXPECT_NE(seg.find("\"bar\":{\"xyz_m\":"), std::string::npos) << seg;
  // The transport segment: all 27 joints move and the bar has a pose per waypoint.
  const std::size_t carry = text.find("\"kind\":\"transport\"");
  ASSERT_NE(carry, std::string::npos);
  EXPECT_NE(text.find("\"moving\":[0,1,2,", carry), std::string::npos);
  EXPECT_NE(text.find("\"bar\":[{\"xyz_m\":", carry), std::string::npos);
}

// A version 1 file (every waypoint with its 27 joints and the bar's pose) reads to the same
// values; written again it is version 2.
TEST(PlanJson, ReadsVersion1) {
  const std::string q0 = "[1,2.7,2.05,0,-0.5,0.8,0,-1.9,0,2.8,2.7,2.05,0,-0.5,0.8,0,-1.9,0,4.6,2.7,2.05,0,-0.5,0.8,0,-1.9,0]";
  const std::string q1 = "[1,2.7,2.05,0,-0.5,0.8,0,-1.9,0,2.8,2.7,2.05,0.25,-0.5,0.8,0,-1.9,0,4.6,2.7,2.05,0,-0.5,0.8,0,-1.9,0]";
  std::string joints;
  const std::array<std::string, planning::kCellDof> names = DefaultJointNames();
  for (int j = 0; j < planning::kCellDof; ++j) {
    joints += std::string(j ? "," : "") + "{\"name\":\"" + names[j] + "\",\"unit\":\"" +
              (j % 9 < 3 ? "m" : "rad") + "\"}";
  }
  const std::string bar = "{\"xyz_m\":[2.425,3.05,0.95],\"quat_wxyz\":[1,0,0,0]}";
  std::string text =
      "{\"format\":\"rebarcell.plan\",\"version\":1,\"cell\":{\"name\":\"default\",\"hash\":\"\"},"
      "\"cage\":{\"name\":\"mini\",\"hash\":\"\"},\"seed\":1,\"joints\":[" + joints + "],"
      "\"timing\":{\"speed_override\":0.5,\"tie_dwell_s\":1},\"bars\":[{\"bar_id\":0,\"mark\":\"B-1\","
      "\"status\":\"success\",\"message\":\"planned\",\"seed\":1,\"failed_tie\":null,"
      "\"failed_waypoint\":null,\"blocking_bar\":null,\"reused\":false,\"cycle_time_s\":0.5,"
      "\"tying_time_s\":0,\"segments\":[{\"kind\":\"home\",\"motion\":\"joint\",\"tie_id\":null,"
      "\"robot\":2,\"gripping\":[],\"bar_in_place\":false,\"tie_contact\":false,"
      "\"dwell_waypoint\":null,\"dwell_s\":0,\"waypoints\":[{\"t_s\":0,\"q\":" + q0 + ",\"bar\":" + bar +
      "},{\"t_s\":0.5,\"q\":" + q1 + ",\"bar\":" + bar + "}]}],\"tie_events\":[]}],";
  text += "\"content_hash\":\"" + FileContentHash(text) + "\",\n\"report\":{\"bars_total\":1,"
          "\"bars_planned\":1,\"bars_failed\":0,\"bars_reused\":0,\"verified\":true,"
          "\"planning_wall_s\":1,\"planning_cpu_s\":1,\"cycle_time_s\":0.5,\"ties_per_hour\":0}}\n";
  const PlanReadResult read = ReadPlanJson(text);
  for (const Problem& p : read.problems) ADD_FAILURE() << p.where << ": " << p.message;
  ASSERT_TRUE(read.document);
  const PlanJsonSegment& s = read.document->bars.at(0).segments.at(0);
  ASSERT_EQ(s.waypoints.size(), 2u);
  EXPECT_EQ(s.waypoints[1].t_s, 0.5);
  EXPECT_EQ(s.waypoints[1].q[12], 0.25);
  EXPECT_EQ(s.waypoints[0].q[12], 0.0);
  EXPECT_EQ(s.waypoints[1].q[18], 4.6);
  EXPECT_EQ(s.waypoints[1].bar_xyz_m.x(), 2.425);
  const std::string v2 = WritePlanJson(*read.document);
  EXPECT_NE(v2.find("\"version\":2,"), std::string::npos);
  EXPECT_NE(v2.find("\"moving\":[12],\"q_moving\":[[0],[0.25]],\"bar\":{"), std::string::npos) << v2;
  const PlanReadResult again = ReadPlanJson(v2);
  ASSERT_TRUE(again.document);
  EXPECT_EQ(again.document->bars[0].segments[0].waypoints[1].q, s.waypoints[1].q);
  // A version 1 waypoint with a bad time is reported where it is.
  std::string bad = text;
  bad.replace(bad.find("\"t_s\":0.5"), 9, "\"t_s\":-1");
  EXPECT_TRUE(HasProblemAt(ReadPlanJson(bad), "/bars/0/segments/0/waypoints/1/t_s"));
}

TEST(PlanJson, WriterRejectsNonFiniteAndMismatchedTiming) {
  PlanDocument doc = SampleDocument();
  doc.bars[0].segments[0].waypoints[0].q[0] = std::nan("");
  EXPECT_THROW(WritePlanJson(doc), std::invalid_argument);
  planning::BarPlan plan;
  plan.segments.resize(1);
  EXPECT_THROW(MakePlanJsonBar(plan, "", planning::TimedBarPlan{}), std::invalid_argument);
}

}  // namespace
}  // namespace rebarcell::formats
