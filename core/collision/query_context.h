#pragma once
// Per-thread scratch for collision queries: buffers for posed bodies, the held bar and results.
// The broadphase structure (a static AABB tree over the world's fixed bodies and bar capsules)
// is part of the immutable world and shared by every context.

#include <memory>

#include "core/collision/collision_world.h"

namespace rebarcell::collision {

// Which checker answers the queries made with a context. Both give exactly the same answers
// (the conformance suite in tests/core/collision checks it); the brute-force checker tests
// every pair with no broadphase and is the reference in tests.
enum class CheckerKind {
  kBroadphase,  // the world's static AABB tree over the fixed bodies and bars; AABB tests elsewhere
  kBruteForce,  // every pair, narrowphase only
};

// Mutable state for queries against one world. NOT thread-safe: use one context per thread
// (creating one only sizes a few buffers: cheap). Keeps the world's data alive.
// Movable, not copyable.
class QueryContext {
 public:
  explicit QueryContext(const CollisionWorld& world, CheckerKind kind = CheckerKind::kBroadphase);
  ~QueryContext();
  QueryContext(QueryContext&&) noexcept;
  QueryContext& operator=(QueryContext&&) noexcept;
  QueryContext(const QueryContext&) = delete;
  QueryContext& operator=(const QueryContext&) = delete;

  CheckerKind kind() const { return kind_; }
  // The world this context was made for; queries check they are given the same world.
  const CollisionWorld& world() const { return world_; }

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  CollisionWorld world_;
  CheckerKind kind_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rebarcell::collision
