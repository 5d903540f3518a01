#pragma once
// Result<T>: a value or an Error, for storage operations that can fail because of the environment
// (busy database, disk full, corruption) or because of the request (not found, stale hash).
// C++20 has no std::expected; this is the small subset we need.

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace rebarcell::storage {

// Why a storage operation failed. The api maps these to HTTP statuses; each is documented with
// the status it usually becomes.
enum class ErrorCode {
  kNotFound,         // the row does not exist (404)
  kConflict,         // a uniqueness rule or a concurrent change refused the write (409)
  kStale,            // a compare-and-set saw a different value than expected (412)
  kInvalidState,     // the row is in a state that does not allow this operation (409)
  kInUse,            // something that must be kept depends on the row (409)
  kLeaseLost,        // a worker no longer owns the job's lease (the job was requeued)
  kInvalidArgument,  // the caller passed a value storage refuses (400/422)
  kBusy,             // the database stayed locked longer than busy_timeout (503 + Retry-After)
  kCorrupt,          // the database file is damaged or not a database (refuse to start)
  kSchemaTooNew,     // the file was written by a newer program (refuse to start)
  kIoError,          // the operating system refused a read or write (disk full, I/O) (503)
  kInternal,         // anything else SQLite reported; the message says what (500)
};

// Stable lower-case name of an error code ("not_found", ...), for logs and problem+json.
const char* ToString(ErrorCode code);

// An error with a message a person can act on (which row, which value, what SQLite said).
struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

// A value of type T or an Error. Not thread-safe (a plain value type).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  // The value; throws std::logic_error when called on an error (a caller's bug).
  T& value() & { Check(); return std::get<0>(v_); }
  const T& value() const& { Check(); return std::get<0>(v_); }
  // On an rvalue the value is moved out and returned by value, so that
  // `for (auto& x : store.List(...).value())` does not dangle.
  T value() && { Check(); return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  // The error; throws std::logic_error when called on a value.
  const Error& error() const {
    if (ok()) throw std::logic_error("Result::error() called on a value");
    return std::get<1>(v_);
  }

 private:
  void Check() const {
    if (!ok()) {
      throw std::logic_error(std::string("Result::value() called on error: ") +
                             std::get<1>(v_).message);
    }
  }
  std::variant<T, Error> v_;
};

// Success without a value, or an Error.
template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT: implicit by design
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const {
    if (ok_) throw std::logic_error("Result::error() called on success");
    return error_;
  }

 private:
  Error error_;
  bool ok_ = true;
};

}  // namespace rebarcell::storage
