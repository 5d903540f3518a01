#pragma once
// The program bytes the server approved, from what GET /cells/{cell}/next-program returns.
// The route embeds a JSON program as a JSON value (the server re-serializes it, with its own
// member order), so the cell rebuilds the exact bytes of program JSON (docs/formats/
// program-json.md: members in the documented order, numbers in shortest round-trip form, a line
// break before each bar and at the end) and then checks them: their SHA-256 must be the
// server's content_hash, and the file's own content hash must match (formats::ReadProgramJson).
// A rebuild that differs by one byte fails the check; nothing unverified is ever executed.

#include <string>

namespace rebarcell::cell {

// Program JSON bytes in the canonical form from any JSON text with the same members and values.
// Throws std::runtime_error on a member that program JSON does not have, or on text that is not
// JSON. Thread-safe.
std::string CanonicalProgramText(const std::string& json_text);

// Lower-case hex SHA-256 of `bytes`. Thread-safe.
std::string Sha256Hex(const std::string& bytes);

}  // namespace rebarcell::cell
