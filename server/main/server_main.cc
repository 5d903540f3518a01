// rebarcell-server: the planning service (REST API, WebSocket stream, dashboard, job workers).
//   rebarcell-server [--db PATH] [--port P] [--web DIR] [--workers N] [--dev-open] ...
//   rebarcell-server token create --db PATH --role engineer|viewer|cell [--cell NAME] [--label L]
// See docs/api.md ("Running the server").
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "api/job_runner.h"
#include "core/formats/cell_json.h"
#include "api/service.h"
#include "server/server.h"
#include "server/worker_pool.h"
#include "storage/sqlite_store.h"

namespace {

constexpr const char* kUsage =
    "usage: rebarcell-server [options]\n"
    "       rebarcell-server token create --db PATH --role engineer|viewer|cell [--cell NAME] [--label TEXT]\n"
    "\n"
    "options:\n"
    "  --db PATH            SQLite database (default ./var/rebarcell.db; the folder is created)\n"
    "  --address A          listen address (default 127.0.0.1)\n"
    "  --port P             listen port (default 8080; 0 = any free port)\n"
    "  --port-file PATH     write the bound port to PATH once listening\n"
    "  --web DIR            dashboard files to serve (default ./web when it exists)\n"
    "  --cell PATH          cell description to serve (default cells/default.json when it exists)\n"
    "  --workers N          planning job workers (default 2; 0 = none)\n"
    "  --io-threads N       network threads (default 2)\n"
    "  --max-connections N  open connection cap (default 1024)\n"
    "  --allow-origin O     extra Origin allowed to open the WebSocket stream (repeatable)\n"
    "  --access-log PATH    access log file, '-' for stderr (default), 'off' for none\n"
    "  --lease-ms N         job lease (default 30000); --heartbeat-ms N (default lease/3)\n"
    "  --rescue-ms N        period of the expired-lease rescuer (default 5000)\n"
    "  --dev-open           LOCAL DEMOS ONLY: requests without a token act with every role\n";

struct Args {
  std::vector<std::string> v;
  std::size_t i = 0;
  bool more() const { return i < v.size(); }
  std::string next(const std::string& flag) {
    if (i >= v.size()) {
      std::fprintf(stderr, "rebarcell-server: %s needs a value\n", flag.c_str());
      std::exit(2);
    }
    return v[i++];
  }
};

long ToLong(const std::string& flag, const std::string& text, long lo, long hi) {
  char* end = nullptr;
  const long n = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || n < lo || n > hi) {
    std::fprintf(stderr, "rebarcell-server: %s expects an integer from %ld to %ld, got '%s'\n", flag.c_str(), lo, hi,
                 text.c_str());
    std::exit(2);
  }
  return n;
}

std::unique_ptr<rebarcell::storage::Store> OpenStore(const std::string& db) {
  namespace fs = std::filesystem;
  const fs::path path(db);
  if (path.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  rebarcell::storage::SqliteOptions options;
  options.path = db;
  auto store = rebarcell::storage::OpenSqliteStore(options);
  if (!store) {
    std::fprintf(stderr, "rebarcell-server: cannot open database %s: %s\n", db.c_str(), store.error().message.c_str());
    std::exit(1);
  }
  return std::move(store).value();
}

int TokenCreate(Args& args) {
  std::string db = "var/rebarcell.db", role_name, cell_name, label;
  while (args.more()) {
    const std::string a = args.next("");
    if (a == "--db") db = args.next(a);
    else if (a == "--role") role_name = args.next(a);
    else if (a == "--cell") cell_name = args.next(a);
    else if (a == "--label") label = args.next(a);
    else {
      std::fprintf(stderr, "rebarcell-server token create: unknown option '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  const auto role = rebarcell::storage::ParseRole(role_name);
  if (!role) {
    std::fprintf(stderr, "rebarcell-server token create: --role must be engineer, viewer or cell\n");
    return 2;
  }
  if ((*role == rebarcell::storage::Role::kCell) != !cell_name.empty()) {
    std::fprintf(stderr, "rebarcell-server token create: --cell NAME is required for --role cell and only for it\n");
    return 2;
  }
  auto store = OpenStore(db);  // no RequeueRunningJobs: a server may be running on this file
  std::optional<rebarcell::storage::CellId> cell;
  if (!cell_name.empty()) {
    auto c = store->EnsureCell(cell_name);
    if (!c) {
      std::fprintf(stderr, "rebarcell-server token create: cell '%s': %s\n", cell_name.c_str(), c.error().message.c_str());
      return 1;
    }
    cell = c->id;
  }
  auto token = store->CreateToken(*role, cell, label);
  if (!token) {
    std::fprintf(stderr, "rebarcell-server token create: %s\n", token.error().message.c_str());
    return 1;
  }
  std::printf("token %lld created: role %s%s%s (stored hashed; shown once)\n",
              static_cast<long long>(token->info.id.value()), role_name.c_str(),
              cell_name.empty() ? "" : ", cell ", cell_name.c_str());
  std::printf("%s\n", token->token.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rebarcell;
  Args args{std::vector<std::string>(argv + 1, argv + argc)};
  if (args.v.size() >= 2 && args.v[0] == "token" && args.v[1] == "create") {
    args.i = 2;
    return TokenCreate(args);
  }
  std::string db = "var/rebarcell.db", port_file, access_log = "-";
  server::ServerOptions options;
  options.port = 8080;
  api::ServiceOptions service_options;
  api::JobRunnerOptions runner_options;
  bool heartbeat_given = false;
  int workers = 2;
  long rescue_ms = 5000;
  if (std::filesystem::is_directory("web")) options.web_dir = "web";
  std::string cell_path = std::filesystem::exists("cells/default.json") ? "cells/default.json" : "";
  while (args.more()) {
    const std::string a = args.next("");
    if (a == "--db") db = args.next(a);
    else if (a == "--address") options.address = args.next(a);
    else if (a == "--port") options.port = static_cast<std::uint16_t>(ToLong(a, args.next(a), 0, 65535));
    else if (a == "--port-file") port_file = args.next(a);
    else if (a == "--web") options.web_dir = args.next(a);
    else if (a == "--cell") cell_path = args.next(a);
    else if (a == "--workers") workers = static_cast<int>(ToLong(a, args.next(a), 0, 256));
    else if (a == "--io-threads") options.io_threads = static_cast<int>(ToLong(a, args.next(a), 1, 64));
    else if (a == "--max-connections") options.max_connections = static_cast<std::size_t>(ToLong(a, args.next(a), 1, 1000000));
    else if (a == "--allow-origin") service_options.allowed_origins.push_back(args.next(a));
    else if (a == "--access-log") access_log = args.next(a);
    else if (a == "--lease-ms") runner_options.lease = std::chrono::milliseconds(ToLong(a, args.next(a), 100, 86400000));
    else if (a == "--heartbeat-ms") {
      runner_options.heartbeat = std::chrono::milliseconds(ToLong(a, args.next(a), 10, 86400000));
      heartbeat_given = true;
    } else if (a == "--rescue-ms") rescue_ms = ToLong(a, args.next(a), 10, 86400000);
    else if (a == "--dev-open") service_options.dev_open = true;
    else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      std::fprintf(stderr, "rebarcell-server: unknown option '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (!heartbeat_given) runner_options.heartbeat = runner_options.lease / 3;
  if (runner_options.heartbeat >= runner_options.lease) {
    std::fprintf(stderr, "rebarcell-server: --heartbeat-ms must be shorter than --lease-ms\n");
    return 2;
  }
  std::FILE* log = stderr;
  if (access_log == "off") log = nullptr;
  else if (access_log != "-") {
    log = std::fopen(access_log.c_str(), "a");
    if (!log) {
      std::fprintf(stderr, "rebarcell-server: cannot open access log %s\n", access_log.c_str());
      return 1;
    }
  }
  options.access_log = log;

  if (!cell_path.empty()) {
    // Its "extends" resolved: the server serves and plans in the whole cell.
    formats::CellFileText cell = formats::ReadCellFileText(cell_path);
    if (!cell.text) {
      std::fprintf(stderr, "rebarcell-server: cannot read cell description %s:\n", cell_path.c_str());
      for (const auto& p : cell.problems) std::fprintf(stderr, "  %s: %s\n", p.where.c_str(), p.message.c_str());
      return 1;
    }
    service_options.cell_document = std::move(*cell.text);
  }
  auto store = OpenStore(db);
  if (auto requeued = store->RequeueRunningJobs()) {
    if (!requeued->empty()) std::fprintf(stderr, "rebarcell-server: requeued %zu job(s) left running by the previous process\n", requeued->size());
  } else {
    std::fprintf(stderr, "rebarcell-server: cannot requeue running jobs: %s\n", requeued.error().message.c_str());
    return 1;
  }
  if (service_options.dev_open) {
    std::fprintf(stderr, "rebarcell-server: WARNING --dev-open: requests without a token act with every role. Local demos only.\n");
  }
  api::Service service(*store, service_options);
  runner_options.cell_document = service_options.cell_document;
  api::JobRunner runner(*store, service.metrics(), runner_options);
  server::Server http(options, service);
  try {
    http.StopOnSignals();
    http.Start();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rebarcell-server: %s\n", e.what());
    return 1;
  }
  const std::string worker_prefix = "pid" + std::to_string(::getpid());
  server::WorkerPool pool(runner, service.hub(), workers, worker_prefix, std::chrono::milliseconds(rescue_ms));
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    { std::ofstream(tmp) << http.port() << "\n"; }
    std::filesystem::rename(tmp, port_file);
  }
  std::printf("rebarcell-server listening on http://%s:%u (db %s, %d worker(s))\n", options.address.c_str(),
              static_cast<unsigned>(http.port()), db.c_str(), workers);
  std::fflush(stdout);
  while (!http.stopping()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  pool.Stop();  // stop claiming; a running job is left running and requeued at the next start
  http.Wait();
  std::fprintf(stderr, "rebarcell-server: stopped\n");
  if (log && log != stderr) std::fclose(log);
  return 0;
}
