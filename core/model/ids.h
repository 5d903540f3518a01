#pragma once
// Typed integer ids, so that one kind of id cannot be passed for another.

#include <compare>
#include <cstdint>
#include <functional>

namespace rebarcell::model {

template <typename Tag>
class TypedId {
 public:
  constexpr TypedId() = default;
  constexpr explicit TypedId(std::int64_t value) : value_(value) {}
  constexpr std::int64_t value() const { return value_; }
  constexpr bool is_valid() const { return value_ >= 0; }
  friend constexpr auto operator<=>(const TypedId&, const TypedId&) = default;

 private:
  std::int64_t value_ = -1;
};

struct RebarIdTag {};
struct TieIdTag {};
using RebarId = TypedId<RebarIdTag>;
using TieId = TypedId<TieIdTag>;

}  // namespace rebarcell::model

template <typename Tag>
struct std::hash<rebarcell::model::TypedId<Tag>> {
  std::size_t operator()(const rebarcell::model::TypedId<Tag>& id) const noexcept {
    return std::hash<std::int64_t>{}(id.value());
  }
};
