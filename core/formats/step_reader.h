#pragma once
// Reader for ISO 10303-21 ("STEP physical file", the text form of IFC). One linear pass over
// the bytes indexes every entity instance (#id = TYPE(...);) without copying it; attributes are
// decoded lazily, one list level at a time, as views into the caller's buffer. No recursion on
// file content: nesting depth is bounded (kStepMaxNesting), and problems are capped so that
// garbage input costs linear time and bounded memory.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/formats/problem.h"

namespace rebarcell::formats {

// Deepest list nesting accepted inside one entity (IFC needs at most 4).
inline constexpr int kStepMaxNesting = 32;

enum class StepKind {
  kNull,     // $
  kDerived,  // *
  kInteger,
  kReal,
  kString,   // '...'
  kEnum,     // .NAME.
  kBinary,   // "..."
  kRef,      // #123
  kList,     // ( ... )
  kTyped,    // IFCPARAMETERVALUE(0.5)
};

// A view on one attribute value inside the file buffer. Cheap to copy; valid while the buffer
// lives. Decoding functions return nullopt when the value has another kind or is malformed.
class StepValue {
 public:
  StepValue() = default;
  StepValue(StepKind kind, std::string_view text) : kind_(kind), text_(text) {}

  StepKind kind() const { return kind_; }
  std::string_view text() const { return text_; }
  bool is_null() const { return kind_ == StepKind::kNull || kind_ == StepKind::kDerived; }

  // Integer or real as double; nullopt when not a number, not finite or out of range.
  std::optional<double> AsNumber() const;
  std::optional<std::int64_t> AsInteger() const;
  std::optional<std::uint64_t> AsRef() const;
  // Enumeration name without the dots, e.g. "MILLI", "T".
  std::optional<std::string_view> AsEnum() const;
  // .T. / .F. (.U. gives nullopt).
  std::optional<bool> AsBool() const;
  // String decoded to UTF-8 (doubled quotes, \X\hh, \X2\...\X0\, \S\c, \\).
  std::optional<std::string> AsString() const;
  // For kTyped: the type name (as written) and the single inner value.
  std::string_view type_name() const;
  std::optional<StepValue> TypedInner() const;
  // For kList: the items. Returns false (and sets *error) when not a list or malformed.
  bool Items(std::vector<StepValue>& out, std::string* error = nullptr) const;

 private:
  StepKind kind_ = StepKind::kNull;
  std::string_view text_;
};

// Splits the text between an entity's (or a list's) outer parentheses into its values.
// Returns false with a message in *error when the text is malformed or nested too deeply.
bool SplitStepValues(std::string_view inner, std::vector<StepValue>& out, std::string* error);

// One indexed entity instance. `args` is the text between the outer parentheses (for a complex
// instance "#1=(A(..)B(..));" it is the whole "A(..)B(..)" and `type` is kComplexType).
struct StepEntity {
  std::uint64_t id = 0;
  std::string_view args;
  std::uint32_t type = 0;  // index into StepFile::type_name()
  std::uint32_t line = 0;  // 1-based line of the '#'
};

struct StepParseOptions {
  // At most this many problems are recorded; the rest are counted in one summary problem.
  std::size_t max_problems = 100;
};

// The indexed file. Immutable after Parse; thread-safe for concurrent reads. Refers into the
// buffer given to Parse, which must outlive it.
class StepFile {
 public:
  static constexpr std::uint32_t kComplexType = 0;

  // Parses the header and indexes every DATA section. Never throws on bad input: every problem
  // goes to `problems` (where = "line N" or "line N, #id TYPE"). A truncated file keeps the
  // entities read before the cut and reports an error.
  static StepFile Parse(std::string_view bytes, std::vector<Problem>& problems,
                        const StepParseOptions& options = {});

  // Header: FILE_SCHEMA identifiers, FILE_NAME fields, FILE_DESCRIPTION descriptions.
  const std::vector<std::string>& schemas() const { return schemas_; }
  const std::string& file_name() const { return file_name_; }
  const std::string& preprocessor_version() const { return preprocessor_version_; }
  const std::string& originating_system() const { return originating_system_; }
  const std::vector<std::string>& descriptions() const { return descriptions_; }
  // True when the DATA section and the file end were found.
  bool complete() const { return complete_; }

  const std::vector<StepEntity>& entities() const { return entities_; }
  // nullptr when no instance has that id.
  const StepEntity* Find(std::uint64_t id) const;
  // Upper-case type name, "(complex)" for complex instances.
  const std::string& TypeName(const StepEntity& e) const { return type_names_[e.type]; }
  // Type index for an upper-case name, or nullopt when no instance of that type exists.
  std::optional<std::uint32_t> TypeIndex(std::string_view upper_name) const;
  bool IsType(const StepEntity& e, std::string_view upper_name) const;
  // All instances of a type, in file order.
  std::vector<const StepEntity*> OfType(std::string_view upper_name) const;
  // Top-level attributes of an entity. False with *error when malformed or complex.
  bool Attributes(const StepEntity& e, std::vector<StepValue>& out, std::string* error) const;
  // "line N, #id TYPE" for problems.
  std::string Where(const StepEntity& e) const;
  std::size_t byte_size() const { return byte_size_; }

 private:
  std::vector<std::string> schemas_;
  std::string file_name_, preprocessor_version_, originating_system_;
  std::vector<std::string> descriptions_;
  bool complete_ = false;
  std::size_t byte_size_ = 0;
  std::vector<StepEntity> entities_;
  std::vector<std::string> type_names_;
  std::unordered_map<std::string, std::uint32_t> type_by_name_;
  // id -> index into entities_: dense table when ids are compact, sorted pairs otherwise.
  std::vector<std::uint32_t> dense_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> sparse_;

  friend class StepParser;
};

}  // namespace rebarcell::formats
