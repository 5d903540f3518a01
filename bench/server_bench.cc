// bench_server: starts rebarcell-server (one io thread) and measures the twin read with wrk,
// batched event ingestion, WebSocket fan-out latency and memory over a soak. See bench/server.md.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <map>
#include <sstream>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "core/model/reference_cages.h"
#include "storage/sqlite_store.h"

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using json = nlohmann::json;
using namespace rebarcell;

const std::string kBinary = std::string(REBARCELL_BINARY_DIR) + "/bin/rebarcell-server";

struct Setup {
  std::string viewer, cell;
  std::int64_t cage = 0, execution = 0;
  std::size_t bars = 0;
};

Setup Prepare(const std::string& db) {
  storage::SqliteOptions o;
  o.path = db;
  auto store = std::move(storage::OpenSqliteStore(o)).value();
  Setup s;
  s.viewer = store->CreateToken(storage::Role::kViewer, std::nullopt, "bench").value().token;
  const auto cell = store->EnsureCell("cell-1").value();
  s.cell = store->CreateToken(storage::Role::kCell, cell.id, "bench").value().token;
  const auto rc6 = model::GenerateReferenceCage("rc6");
  storage::NewCageVersion v;
  v.media_type = "application/json";
  v.original = "{\"generated\":\"rc6\"}";
  v.cage_document = v.original;
  v.import_report = "{}";
  v.bar_count = static_cast<int>(rc6.bars.size());
  auto cage = store->CreateCage("rc6", v).value();
  s.cage = cage.id.value();
  s.bars = rc6.bars.size();
  storage::NewPlan p;  // fixture plan: bars and tie counts of rc6 (no planner in this build)
  p.cage_version = cage.latest.id;
  p.document = "{\"bench_fixture_plan\":\"rc6\"}";
  p.report = "{}";
  std::map<std::int64_t, int> ties;
  if (rc6.supplementary) {
    for (const auto& ti : rc6.supplementary->tie_instructions) ties[ti.bar.value()] = static_cast<int>(ti.tie_order.size());
  }
  for (const auto& b : rc6.bars) p.bars.push_back({b.id, std::max(2, ties[b.id.value()])});
  // Bar 0 takes the ingestion load: a very large tie count so that tie_done stays valid.
  p.bars[0].ties_total = 100000000;
  auto plan = store->InsertPlan(p).value();
  (void)store->ApprovePlan(plan.id, plan.content_hash, "bench").value();
  auto program = store->PutProgram(plan.id, storage::ProgramFormat::kJson, "{}").value();
  s.execution = store->StartExecution(program.id, cell.id).value().id.value();
  (void)store->IngestCellEvents(storage::ExecutionId(s.execution),
                                {{1, storage::CellEventKind::kBarPicked, p.bars[0].bar, {}, "", ""},
                                 {2, storage::CellEventKind::kBarPlaced, p.bars[0].bar, {}, "", ""}})
      .value();
  return s;
}

pid_t StartServer(const std::string& dir, const std::string& db, std::uint16_t& port) {
  const std::string port_file = dir + "/port";
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string log = dir + "/server.log";
    const std::string access = dir + "/access.log";
    if (!std::freopen(log.c_str(), "w", stderr)) _exit(126);
    if (!std::freopen("/dev/null", "w", stdout)) _exit(126);
    execl(kBinary.c_str(), kBinary.c_str(), "--db", db.c_str(), "--port", "0", "--port-file", port_file.c_str(),
          "--io-threads", "1", "--workers", "0", "--access-log", access.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 400 && port == 0; ++i) {
    std::ifstream in(port_file);
    int p = 0;
    if (in >> p) port = static_cast<std::uint16_t>(p);
    else std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  return pid;
}

long RssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

double NowMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::int64_t ParseTimeMs(const std::string& t) {  // "2026-12-13T08:00:00.123Z"
  std::tm tm{};
  int ms = 0;
  std::sscanf(t.c_str(), "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour, &tm.tm_min,
              &tm.tm_sec, &ms);
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<std::int64_t>(timegm(&tm)) * 1000 + ms;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

struct WrkResult {
  double rps = 0, p50_ms = 0, p99_ms = 0;
  std::string raw;
};

double ToMs(const std::string& value) {
  double x = std::atof(value.c_str());
  if (value.find("us") != std::string::npos) return x / 1000;
  if (value.find("ms") != std::string::npos) return x;
  if (value.find('s') != std::string::npos) return x * 1000;
  return x;
}

WrkResult RunWrk(std::uint16_t port, const std::string& target, const std::string& token, int seconds) {
  const std::string cmd = "wrk -t1 -c32 -d" + std::to_string(seconds) + "s --latency -H 'Authorization: Bearer " +
                          token + "' http://127.0.0.1:" + std::to_string(port) + target + " 2>&1";
  WrkResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) r.raw += buf;
  pclose(p);
  std::istringstream in(r.raw);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string a, b;
    ls >> a >> b;
    if (a == "Requests/sec:") r.rps = std::atof(b.c_str());
    if (a == "50%") r.p50_ms = ToMs(b);
    if (a == "99%") r.p99_ms = ToMs(b);
  }
  return r;
}

// Posts batches of `batch` tie_done events on a keep-alive connection until `stop`.
void Ingest(std::uint16_t port, const Setup& s, std::atomic<std::int64_t>& next_seq, int batch,
            std::atomic<bool>& stop, std::atomic<std::int64_t>& acked, std::atomic<int>& errors) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::flat_buffer buffer;
  while (!stop) {
    json events = json::array();
    const auto first = next_seq.fetch_add(batch);
    for (int k = 0; k < batch; ++k) events.push_back({{"cell_seq", first + k}, {"kind", "tie_done"}, {"bar", 0}, {"tie", first + k}});
    http::request<http::string_body> req{http::verb::post, "/api/v1/executions/" + std::to_string(s.execution) + "/events", 11};
    req.set(http::field::host, "127.0.0.1");
    req.set(http::field::authorization, "Bearer " + s.cell);
    req.set(http::field::content_type, "application/json");
    req.body() = json{{"events", events}}.dump();
    req.prepare_payload();
    beast::error_code ec;
    http::write(stream, req, ec);
    http::response<http::string_body> res;
    if (!ec) http::read(stream, buffer, res, ec);
    if (ec || res.result_int() != 200) {
      ++errors;
      if (ec) return;
      continue;
    }
    acked += batch;
  }
}

struct FanOut {
  std::mutex mutex;
  std::vector<double> latencies_ms;
  std::atomic<int> connected{0};
};

void StreamClient(std::uint16_t port, const std::string& token, FanOut& out, std::atomic<bool>& stop) {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::error_code ec;
  ws.handshake("127.0.0.1", "/api/v1/stream?topics=twin&access_token=" + token, ec);
  if (ec) return;
  ++out.connected;
  std::vector<double> local;
  beast::flat_buffer buffer;
  std::function<void()> read = [&] {
    ws.async_read(buffer, [&](beast::error_code e, std::size_t) {
      if (e) return;
      const double now = NowMs();
      auto m = json::parse(beast::buffers_to_string(buffer.data()), nullptr, false);
      buffer.consume(buffer.size());
      if (m.is_object() && m.contains("time")) local.push_back(now - static_cast<double>(ParseTimeMs(m["time"])));
      read();
    });
  };
  read();
  while (!stop) ioc.run_for(std::chrono::milliseconds(100));
  beast::get_lowest_layer(ws).close();
  ioc.restart();
  ioc.run_for(std::chrono::milliseconds(100));
  std::lock_guard lock(out.mutex);
  out.latencies_ms.insert(out.latencies_ms.end(), local.begin(), local.end());
}

}  // namespace

int main(int argc, char** argv) {
  // --soak-seconds N (default 120, the 2-minute soak of issue [SRV]; shorter for a quick look).
  int soak_s = 120;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--soak-seconds") soak_s = std::clamp(std::atoi(argv[i + 1]), 10, 600);
  }
  char tmpl[] = "/tmp/rbc-bench-server-XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  const std::string dir = tmpl;
  const std::string db = dir + "/bench.db";
  if (!std::filesystem::exists(kBinary)) {
    std::fprintf(stderr, "bench_server: %s is not built\n", kBinary.c_str());
    return 1;
  }
  const Setup s = Prepare(db);
  std::uint16_t port = 0;
  const pid_t pid = StartServer(dir, db, port);
  if (port == 0) {
    std::fprintf(stderr, "bench_server: the server did not start (see %s/server.log)\n", dir.c_str());
    return 1;
  }
  std::printf("server: 1 io thread, access log on, rc6 twin with %zu bars\n", s.bars);
  const std::string twin = "/api/v1/cages/" + std::to_string(s.cage) + "/twin";

  // 1. Twin reads with wrk.
  RunWrk(port, twin, s.viewer, 2);  // warm-up
  const auto w = RunWrk(port, twin, s.viewer, 10);
  std::printf("twin GET (wrk -t1 -c32 -d10s): %.0f requests/s, p50 %.2f ms, p99 %.2f ms  [target >= 10000/s, p99 < 10 ms: %s]\n",
              w.rps, w.p50_ms, w.p99_ms, (w.rps >= 10000 && w.p99_ms < 10) ? "met" : "NOT met");
  if (w.rps == 0) std::printf("wrk output:\n%s\n", w.raw.c_str());

  // 2. Ingestion.
  std::atomic<std::int64_t> next_seq{3};
  {
    std::atomic<bool> stop{false};
    std::atomic<std::int64_t> acked{0};
    std::atomic<int> errors{0};
    std::vector<std::thread> clients;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 4; ++i) clients.emplace_back(Ingest, port, std::cref(s), std::ref(next_seq), 100, std::ref(stop), std::ref(acked), std::ref(errors));
    std::this_thread::sleep_for(std::chrono::seconds(5));
    stop = true;
    for (auto& t : clients) t.join();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eps = static_cast<double>(acked.load()) / secs;
    std::printf("event ingestion (4 clients, batches of 100, synchronous=FULL): %.0f events/s, %.1f commits/s, %d errors  [target >= 2000/s: %s]\n",
                eps, eps / 100, errors.load(), eps >= 2000 ? "met" : "NOT met");
  }

  // 3. Fan-out to 20 streams.
  {
    FanOut out;
    std::atomic<bool> stop{false};
    std::vector<std::thread> streams;
    for (int i = 0; i < 20; ++i) streams.emplace_back(StreamClient, port, s.viewer, std::ref(out), std::ref(stop));
    for (int i = 0; i < 100 && out.connected < 20; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::atomic<bool> stop_producer{false};
    std::atomic<std::int64_t> acked{0};
    std::atomic<int> errors{0};
    std::thread producer([&] {
      // ~100 single-event batches per second.
      net::io_context ioc;
      beast::tcp_stream stream(ioc);
      stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
      beast::flat_buffer buffer;
      while (!stop_producer) {
        const auto seq = next_seq.fetch_add(1);
        http::request<http::string_body> req{http::verb::post, "/api/v1/executions/" + std::to_string(s.execution) + "/events", 11};
        req.set(http::field::host, "127.0.0.1");
        req.set(http::field::authorization, "Bearer " + s.cell);
        req.set(http::field::content_type, "application/json");
        req.body() = json{{"events", json::array({{{"cell_seq", seq}, {"kind", "tie_done"}, {"bar", 0}, {"tie", seq}}})}}.dump();
        req.prepare_payload();
        beast::error_code ec;
        http::write(stream, req, ec);
        http::response<http::string_body> res;
        if (!ec) http::read(stream, buffer, res, ec);
        if (ec) return;
        ++acked;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    std::this_thread::sleep_for(std::chrono::seconds(5));
    stop_producer = true;
    producer.join();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    stop = true;
    for (auto& t : streams) t.join();
    const double p50 = Percentile(out.latencies_ms, 0.5), p99 = Percentile(out.latencies_ms, 0.99);
    std::printf("fan-out to %d streams: %zu deliveries of %lld events, latency p50 %.1f ms, p99 %.1f ms  [target p99 < 50 ms: %s]\n",
                out.connected.load(), out.latencies_ms.size(), static_cast<long long>(acked.load()), p50, p99,
                p99 < 50 ? "met" : "NOT met");
  }

  // 4. Soak: everything at once for `soak_s` seconds (wrk in runs of at most 30 s), RSS every
  // second. Flat = the RSS at the end within 10 % of the RSS after a 10 s warm-up, and the
  // least-squares slope over the second half under 1 % of that RSS per minute.
  {
    std::atomic<bool> stop{false};
    FanOut out;
    std::vector<std::thread> streams;
    for (int i = 0; i < 20; ++i) streams.emplace_back(StreamClient, port, s.viewer, std::ref(out), std::ref(stop));
    std::atomic<std::int64_t> acked{0};
    std::atomic<int> errors{0};
    std::thread ingest(Ingest, port, std::cref(s), std::ref(next_seq), 100, std::ref(stop), std::ref(acked), std::ref(errors));
    std::vector<long> rss;
    std::atomic<bool> sampling{true};
    std::thread sampler([&] {
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; sampling; ++i) {
        rss.push_back(RssKb(pid));
        std::this_thread::sleep_until(t0 + std::chrono::seconds(i + 1));
      }
    });
    double requests = 0;
    for (int left = soak_s; left > 0; left -= 30) {
      const auto run = RunWrk(port, twin, s.viewer, std::min(left, 30));
      requests += run.rps * std::min(left, 30);
    }
    sampling = false;
    sampler.join();
    stop = true;
    ingest.join();
    for (auto& t : streams) t.join();
    const std::size_t warm = std::min<std::size_t>(10, rss.empty() ? 0 : rss.size() - 1);
    const long first = rss.empty() ? 0 : rss[warm];
    const long last = rss.empty() ? 0 : rss.back();
    const long peak = rss.empty() ? 0 : *std::max_element(rss.begin(), rss.end());
    const double growth = first > 0 ? 100.0 * static_cast<double>(last - first) / static_cast<double>(first) : 0;
    // Slope of RSS over the second half (KiB per minute), least squares.
    double slope = 0;
    {
      const std::size_t a = rss.size() / 2, n = rss.size() - a;
      if (n >= 3) {
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (std::size_t i = a; i < rss.size(); ++i) {
          const double x = static_cast<double>(i), y = static_cast<double>(rss[i]);
          sx += x; sy += y; sxx += x * x; sxy += x * y;
        }
        const double dn = static_cast<double>(n);
        slope = 60.0 * (dn * sxy - sx * sy) / (dn * sxx - sx * sx);
      }
    }
    const double slope_pct = first > 0 ? 100.0 * slope / static_cast<double>(first) : 0;
    const bool flat = std::abs(growth) < 10 && slope_pct < 1;
    std::printf("soak %d s (wrk twin %.0f requests in total + ingestion %lld events + 20 streams): RSS after 10 s %ld KiB, end %ld KiB, peak %ld KiB, growth %.1f %%, second-half slope %.0f KiB/min (%.2f %%/min)  [target flat (|growth| < 10 %%, slope < 1 %%/min): %s]\n",
                soak_s, requests, static_cast<long long>(acked.load()), first, last, peak, growth, slope, slope_pct,
                flat ? "met" : "NOT met");
    if (soak_s < 120) std::printf("(soak shortened to %d s from the 2-minute target by --soak-seconds)\n", soak_s);
    std::printf("RSS samples (KiB, 1 s apart):");
    for (auto v : rss) std::printf(" %ld", v);
    std::printf("\n");
  }
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  std::printf("server stopped on SIGTERM: %s\n", WIFEXITED(status) && WEXITSTATUS(status) == 0 ? "clean exit 0" : "abnormal");
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}
