// The WebSocket stream over loopback: replay from the database then live with no gap and no
// duplicate, resume after a disconnect, topic filters, slow clients closed and resuming, the
// upgrade's auth and Origin checks, 1001 at shutdown.
#include <gtest/gtest.h>

#include "tests/server/server_test_util.h"

namespace rebarcell::server {
namespace {

using testing::Http;
using testing::json;
using testing::ServerFixture;
using testing::WsClient;

// Events for bars [first, last): picked, placed, then `ties` tie_done each; cell_seq from `seq`.
std::string Batch(int first, int last, int ties, std::int64_t& seq) {
  json events = json::array();
  for (int b = first; b < last; ++b) {
    events.push_back({{"cell_seq", seq++}, {"kind", "bar_picked"}, {"bar", b}});
    events.push_back({{"cell_seq", seq++}, {"kind", "bar_placed"}, {"bar", b}});
    for (int t = 0; t < ties; ++t) events.push_back({{"cell_seq", seq++}, {"kind", "tie_done"}, {"bar", b}, {"tie", b * 100 + t}});
  }
  return json{{"events", events}}.dump();
}

class StreamTest : public ServerFixture {
 protected:
  void Configure(ServerOptions& o, api::ServiceOptions&) override { o.ws_queue_limit = 50; }

  void Post(const std::string& body) {
    auto r = Http(port_, "POST", "/api/v1/executions/" + std::to_string(execution_) + "/events", cell1_, body);
    ASSERT_EQ(r.status, 200) << r.body;
  }
  std::int64_t LastSeq() { return store_->LastEventSeq().value().value(); }

  static void ExpectContiguous(const std::vector<json>& messages, std::int64_t first) {
    for (std::size_t i = 0; i < messages.size(); ++i) {
      ASSERT_EQ(messages[i]["seq"].get<std::int64_t>(), first + static_cast<std::int64_t>(i)) << "message " << i;
    }
  }

  std::int64_t execution_ = 0;
  std::int64_t cell_seq_ = 1;
};

TEST_F(StreamTest, ReplaysFromTheDatabaseThenLiveWithoutGapOrDuplicate) {
  execution_ = MakeRunningExecution(40, 2);
  Post(Batch(0, 5, 2, cell_seq_));
  const auto before = LastSeq();
  WsClient ws(port_, "/api/v1/stream?after=0", viewer_);
  ASSERT_EQ(ws.refused_status, 0);
  auto replay = ws.NextN(static_cast<std::size_t>(before));
  ASSERT_EQ(replay.size(), static_cast<std::size_t>(before));
  ExpectContiguous(replay, 1);
  for (int round = 0; round < 5; ++round) Post(Batch(5 + round * 2, 7 + round * 2, 2, cell_seq_));
  const auto after = LastSeq();
  auto live = ws.NextN(static_cast<std::size_t>(after - before));
  ASSERT_EQ(live.size(), static_cast<std::size_t>(after - before));
  ExpectContiguous(live, before + 1);
  EXPECT_FALSE(ws.Next(std::chrono::milliseconds(300)).has_value()) << "nothing extra";
}

TEST_F(StreamTest, ResumesAfterADisconnectWithNoGap) {
  execution_ = MakeRunningExecution(40, 2);
  std::int64_t last = 0;
  {
    WsClient ws(port_, "/api/v1/stream?after=0", viewer_);
    Post(Batch(0, 3, 2, cell_seq_));
    auto got = ws.NextN(static_cast<std::size_t>(LastSeq()));
    ASSERT_FALSE(got.empty());
    ExpectContiguous(got, 1);
    last = got.back()["seq"];
    ws.Close();
  }
  Post(Batch(3, 8, 2, cell_seq_));  // while disconnected
  WsClient again(port_, "/api/v1/stream?after=" + std::to_string(last), viewer_);
  Post(Batch(8, 10, 2, cell_seq_));  // after reconnecting
  const auto want = static_cast<std::size_t>(LastSeq() - last);
  auto rest = again.NextN(want);
  ASSERT_EQ(rest.size(), want);
  ExpectContiguous(rest, last + 1);
}

TEST_F(StreamTest, TopicFilterSendsOnlyThoseTopics) {
  execution_ = MakeRunningExecution(10, 1);
  WsClient ws(port_, "/api/v1/stream?after=0&topics=twin", viewer_);
  Post(Batch(0, 2, 1, cell_seq_));
  auto all = store_->ReadEventsAfter(storage::EventSeq(0), {"twin"}, 1000).value();
  ASSERT_FALSE(all.empty());
  auto got = ws.NextN(all.size());
  ASSERT_EQ(got.size(), all.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i]["topic"], "twin");
    EXPECT_EQ(got[i]["seq"].get<std::int64_t>(), all[i].seq.value());
  }
}

TEST_F(StreamTest, ASlowClientIsClosedAndResumesBySeq) {
  execution_ = MakeRunningExecution(60, 8);
  const auto start = LastSeq();
  WsClient slow(port_, "/api/v1/stream", viewer_);  // live only
  ASSERT_EQ(slow.refused_status, 0);
  // One batch of 200 events is one commit: more than the client's queue (50) at once.
  Post(Batch(0, 20, 8, cell_seq_));
  std::vector<json> got;
  while (auto m = slow.Next()) got.push_back(json::parse(*m));
  EXPECT_EQ(slow.close_code(), 1013) << "closed as a slow consumer";
  EXPECT_FALSE(slow.timed_out());
  const std::int64_t resume = got.empty() ? start : got.back()["seq"].get<std::int64_t>();
  if (!got.empty()) {
    ExpectContiguous(got, start + 1);
  }
  WsClient again(port_, "/api/v1/stream?after=" + std::to_string(resume), viewer_);
  const auto want = static_cast<std::size_t>(LastSeq() - resume);
  auto rest = again.NextN(want);
  ASSERT_EQ(rest.size(), want);
  ExpectContiguous(rest, resume + 1);
}

// The status of an upgrade request (101 when accepted), read with a plain HTTP client.
int UpgradeStatus(std::uint16_t port, const std::string& target, const std::string& token, const std::string& origin = "") {
  testing::HttpClient c(port);
  std::map<std::string, std::string> h = {{"Connection", "Upgrade"},
                                          {"Upgrade", "websocket"},
                                          {"Sec-WebSocket-Version", "13"},
                                          {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}};
  if (!origin.empty()) h["Origin"] = origin;
  return c.Send("GET", target, token, "", h).status;
}

TEST_F(StreamTest, UpgradeChecksTokenRoleAndOrigin) {
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/stream", ""), 401);
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/stream", cell1_), 403);
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/stream", viewer_, "http://evil.example"), 403);
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/stream?after=x", viewer_), 400);
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/stream", viewer_, "http://127.0.0.1:" + std::to_string(port_)), 101);
  EXPECT_EQ(UpgradeStatus(port_, "/api/v1/elsewhere", viewer_), 404);
  EXPECT_EQ(WsClient(port_, "/api/v1/stream?access_token=" + viewer_).refused_status, 0);
  EXPECT_NE(WsClient(port_, "/api/v1/stream").refused_status, 0);
  EXPECT_EQ(Http(port_, "GET", "/api/v1/stream", viewer_).status, 426);
}

TEST_F(StreamTest, ShutdownClosesStreamsWithGoingAway) {
  WsClient ws(port_, "/api/v1/stream?after=0", viewer_);
  ASSERT_EQ(ws.refused_status, 0);
  ws.NextN(static_cast<std::size_t>(LastSeq()));
  server_->Stop();
  while (ws.Next(std::chrono::seconds(5))) {
  }
  EXPECT_EQ(ws.close_code(), 1001);
  EXPECT_FALSE(ws.timed_out());
  server_->Wait();
}

}  // namespace
}  // namespace rebarcell::server
