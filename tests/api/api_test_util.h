#pragma once
// Helpers for the api tests: a temporary store, a Service over it, tokens per role and a
// Call() that goes through Service::Dispatch without sockets.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "api/service.h"
#include "storage/sqlite_store.h"

namespace rebarcell::api::testing {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "rbc-api-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A fresh store + service with one token per role (cell tokens for "cell-1" and "cell-2").
class ApiFixture : public ::testing::Test {
 protected:
  void SetUp() override { Open(ServiceOptions{}); }

  void Open(ServiceOptions options) {
    service_.reset();
    store_.reset();
    storage::SqliteOptions o;
    o.path = dir_.File("api.db");
    o.read_connections = 2;
    auto s = storage::OpenSqliteStore(o);
    ASSERT_TRUE(s.ok()) << s.error().message;
    store_ = std::move(s).value();
    service_ = std::make_unique<Service>(*store_, options);
    auto make = [&](storage::Role role, const std::string& cell) {
      std::optional<storage::CellId> id;
      if (!cell.empty()) id = store_->EnsureCell(cell).value().id;
      return store_->CreateToken(role, id, "test").value().token;
    };
    viewer_ = make(storage::Role::kViewer, "");
    engineer_ = make(storage::Role::kEngineer, "");
    cell1_ = make(storage::Role::kCell, "cell-1");
    cell2_ = make(storage::Role::kCell, "cell-2");
  }

  Response Call(const std::string& method, const std::string& target, const std::string& token,
                const std::string& body = "", std::map<std::string, std::string> headers = {}) {
    return Dispatch(method, target, token, body, std::move(headers)).response;
  }

  DispatchResult Dispatch(const std::string& method, const std::string& target, const std::string& token,
                          const std::string& body = "", std::map<std::string, std::string> headers = {}) {
    Request r;
    r.method = method;
    r.target = target;
    r.body = body;
    for (auto& [k, v] : headers) r.headers[k] = v;
    if (!token.empty()) r.headers["Authorization"] = "Bearer " + token;
    if (!body.empty() && !r.headers.count("Content-Type")) r.headers["Content-Type"] = "application/json";
    return service_->Dispatch(r);
  }

  static nlohmann::json Json(const Response& r) { return nlohmann::json::parse(r.body, nullptr, false); }

  static std::string Header(const Response& r, const std::string& name) {
    auto it = r.headers.find(name);
    return it == r.headers.end() ? "" : it->second;
  }

  TempDir dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<Service> service_;
  std::string viewer_, engineer_, cell1_, cell2_;
};

}  // namespace rebarcell::api::testing
