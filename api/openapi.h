#pragma once
// The OpenAPI 3.1 document of the REST API (served at /api/v1/openapi.json). Written by hand,
// separately from the route table (Service::Routes()); tests/api/openapi_test.cc checks that
// both describe the same routes and statuses, both ways.

#include <string>

namespace rebarcell::api {

// The document as JSON text. Deterministic. Thread-safe.
std::string OpenApiDocument();

}  // namespace rebarcell::api
