#pragma once
// SHA-256 (FIPS 180-4), for content hashes, ETags and hashed API tokens. No crypto library is in
// the package list; this is a small, dependency-free implementation checked against the NIST
// test vectors (tests/storage/sha256_test.cc). On x86-64 CPUs with the SHA extensions the
// compression function runs on them (chosen once, at start-up, from CPUID); the digest is the
// same.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace rebarcell::storage {

// Incremental SHA-256. Not thread-safe (a value type); one per thread.
class Sha256 {
 public:
  Sha256();
  // Feeds `data` (any bytes). Must not be called after Finish.
  void Update(std::string_view data);
  // The 32-byte digest; the object must not be used afterwards.
  std::array<std::uint8_t, 32> Finish();

 private:
  void Blocks(const std::uint8_t* p, std::size_t n);  // n blocks of 64 bytes
  void Block(const std::uint8_t* p);                   // one block, portable C++
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buf_{};
  std::size_t buf_len_ = 0;
  std::uint64_t total_len_ = 0;
};

// Lower-case hex of the SHA-256 of `data` (64 characters). Thread-safe.
std::string Sha256Hex(std::string_view data);

namespace internal {
// Whether this CPU has the SHA extensions (and Sha256 uses them).
bool Sha256HasShaExtensions();
// Tests: true makes every Sha256 use the portable code (to compare both). Not thread-safe.
void Sha256UsePortableOnly(bool portable_only);
}  // namespace internal

}  // namespace rebarcell::storage
