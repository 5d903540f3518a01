#pragma once
// JSON encodings of the store's rows for the REST API (field names with units, ids as numbers,
// times as RFC 3339 UTC strings). nlohmann-json stays in the .cc file: these return text.

#include <string>

#include "storage/types.h"

namespace rebarcell::api {

// "2026-12-13T08:00:00.123Z".
std::string FormatTime(storage::Timestamp t);

// The stream message of one event: {"seq","topic","entity","time","data"}; `data` is the
// payload as JSON when it parses, else a JSON string.
std::string EncodeEvent(const storage::Event& event);

// A strong ETag for a plan: its content hash, plus the approval id once approved (so that an
// If-Match taken before an approval is stale afterwards).
std::string PlanEtag(const storage::Plan& plan);

}  // namespace rebarcell::api
