// SHA-256 against the FIPS 180-4 / NIST CAVP example vectors.
#include "storage/sha256.h"

#include <gtest/gtest.h>

#include <string>

namespace rebarcell::storage {
namespace {

TEST(Sha256Test, MatchesNistVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1'000'000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256Test, IncrementalEqualsOneShotForEverySplit) {
  std::string data;
  for (int i = 0; i < 200; ++i) data += static_cast<char>((i * 37 + 11) & 0xff);
  const std::string expected = Sha256Hex(data);
  for (std::size_t cut = 0; cut <= data.size(); cut += 7) {
    Sha256 s;
    s.Update(std::string_view(data).substr(0, cut));
    s.Update(std::string_view(data).substr(cut));
    const auto d = s.Finish();
    std::string hex;
    for (auto b : d) {
      static constexpr char kHex[] = "0123456789abcdef";
      hex += kHex[b >> 4];
      hex += kHex[b & 15];
    }
    EXPECT_EQ(hex, expected) << "cut at " << cut;
  }
}

TEST(Sha256Test, PaddingBoundaries) {
  // 55, 56 and 64 bytes straddle the one-block/two-block padding boundary.
  EXPECT_EQ(Sha256Hex(std::string(55, 'a')),
            "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(Sha256Hex(std::string(56, 'a')),
            "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  EXPECT_EQ(Sha256Hex(std::string(64, 'a')),
            "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
}

// The SHA extensions and the portable code give the same digest for every length around the
// block and padding boundaries, for data fed whole and in pieces, and for a few MB.
TEST(Sha256Test, ShaExtensionsEqualThePortableCode) {
  if (!internal::Sha256HasShaExtensions()) GTEST_SKIP() << "this CPU has no SHA extensions";
  std::uint64_t x = 0x9e3779b97f4a7c15ULL;  // splitmix64, seed fixed
  auto next = [&] {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  std::string data(3 * 1024 * 1024 + 17, '\0');
  for (char& c : data) c = static_cast<char>(next() & 0xff);
  auto both = [](std::string_view d, std::size_t piece) {
    std::string hex[2];
    for (int portable = 0; portable < 2; ++portable) {
      internal::Sha256UsePortableOnly(portable == 1);
      Sha256 s;
      for (std::size_t at = 0; at < d.size(); at += piece) s.Update(d.substr(at, piece));
      for (auto b : s.Finish()) {
        static constexpr char kHex[] = "0123456789abcdef";
        hex[portable] += kHex[b >> 4];
        hex[portable] += kHex[b & 15];
      }
    }
    internal::Sha256UsePortableOnly(false);
    return std::make_pair(hex[0], hex[1]);
  };
  for (std::size_t n = 0; n <= 300; ++n) {
    const auto [ni, portable] = both(std::string_view(data).substr(0, n), 1 << 20);
    EXPECT_EQ(ni, portable) << n << " bytes";
  }
  for (std::size_t piece : {1u, 63u, 64u, 65u, 1000u, 1u << 20}) {
    const auto [ni, portable] = both(data, piece);
    EXPECT_EQ(ni, portable) << data.size() << " bytes in pieces of " << piece;
  }
  EXPECT_EQ(Sha256Hex(std::string(1'000'000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

}  // namespace
}  // namespace rebarcell::storage
