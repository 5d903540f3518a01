#include "core/planning/rrt_connect.h"

#include <algorithm>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

namespace rebarcell::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// OMPL's console output is process-wide; silence it once (it carries no results).
void QuietOmplOnce() {
  static std::once_flag once;
  std::call_once(once, [] { ompl::msg::setLogLevel(ompl::msg::LOG_ERROR); });
}

// A state sampler that draws only from the caller's generator (never ompl::RNG). Not
// thread-safe; owned by one planner in one thread.
class SeededSampler final : public ob::StateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, const Uniform01* uniform, Eigen::VectorXd lower,
                Eigen::VectorXd upper)
      : ob::StateSampler(space), uniform_(uniform), lower_(std::move(lower)),
        upper_(std::move(upper)) {}

  void sampleUniform(ob::State* state) override {
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    for (Eigen::Index i = 0; i < lower_.size(); ++i) {
      v[i] = lower_[i] + (upper_[i] - lower_[i]) * (*uniform_)();
    }
  }

  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const double* c = near->as<ob::RealVectorStateSpace::StateType>()->values;
    for (Eigen::Index i = 0; i < lower_.size(); ++i) {
      const double lo = std::max(lower_[i], c[i] - distance);
      const double hi = std::min(upper_[i], c[i] + distance);
      v[i] = lo + (hi - lo) * (*uniform_)();
    }
  }

  void sampleGaussian(ob::State* state, const ob::State* mean, double std_dev) override {
    // Not used by RRT-Connect; a uniform box of two standard deviations keeps it seeded.
    sampleUniformNear(state, mean, 2.0 * std_dev);
  }

 private:
  const Uniform01* uniform_;
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
};

Eigen::VectorXd ToEigen(const ob::State* s, int dim) {
  const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
  return Eigen::Map<const Eigen::VectorXd>(v, dim);
}

// Motion validation by the caller's own checker at its collision resolution (not OMPL's
// discrete validator, whose resolution is a fraction of the space extent).
class CallbackMotionValidator final : public ob::MotionValidator {
 public:
  CallbackMotionValidator(const ob::SpaceInformationPtr& si, const MotionValidFn* fn, int dim)
      : ob::MotionValidator(si), fn_(fn), dim_(dim) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = (*fn_)(ToEigen(s1, dim_), ToEigen(s2, dim_));
    if (ok) ++valid_; else ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    // RRT-Connect does not use the last valid state; report the start conservatively.
    const bool ok = checkMotion(s1, s2);
    if (!ok) {
      if (last_valid.first != nullptr) si_->copyState(last_valid.first, s1);
      last_valid.second = 0.0;
    }
    return ok;
  }

 private:
  const MotionValidFn* fn_;
  int dim_;
};

}  // namespace

RrtResult PlanRrtConnect(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                         const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                         const StateValidFn& state_valid, const MotionValidFn& motion_valid,
                         const Uniform01& uniform01, const RrtParams& params,
                         const StopToken& stop) {
  const int dim = static_cast<int>(lower.size());
  if (dim == 0 || upper.size() != dim || start.size() != dim || goal.size() != dim) {
    throw std::logic_error("PlanRrtConnect: expected bounds and states of one size, got " +
                           std::to_string(lower.size()) + "/" + std::to_string(upper.size()) +
                           "/" + std::to_string(start.size()) + "/" +
                           std::to_string(goal.size()));
  }
  QuietOmplOnce();
  RrtResult result;

  auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(dim));
  ob::RealVectorBounds bounds(static_cast<unsigned>(dim));
  for (int i = 0; i < dim; ++i) {
    // OMPL rejects empty intervals; a fixed joint gets a tiny one and is sampled at its value.
    bounds.setLow(static_cast<unsigned>(i), lower[i]);
    bounds.setHigh(static_cast<unsigned>(i), std::max(upper[i], lower[i] + 1e-12));
  }
  space->setBounds(bounds);
  const Uniform01* uniform = &uniform01;
  space->setStateSamplerAllocator([uniform, lower, upper](const ob::StateSpace* s) {
    return std::make_shared<SeededSampler>(s, uniform, lower, upper);
  });

  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker([&state_valid, dim](const ob::State* s) {
    return state_valid(ToEigen(s, dim));
  });
  si->setMotionValidator(std::make_shared<CallbackMotionValidator>(si, &motion_valid, dim));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> s_start(space), s_goal(space);
  for (int i = 0; i < dim; ++i) {
    s_start[static_cast<unsigned>(i)] = start[i];
    s_goal[static_cast<unsigned>(i)] = goal[i];
  }
  pdef->setStartAndGoalStates(s_start, s_goal);

  auto planner = std::make_shared<og::RRTConnect>(si);
  planner->setRange(params.range);
  planner->setProblemDefinition(pdef);
  // Exhaustive nearest neighbours: OMPL's default (GNAT) picks pivots with its own ompl::RNG.
  // This also runs the planner's setup().
  planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();

  std::int64_t iterations = 0;
  bool cancelled = false;
  const ob::PlannerTerminationCondition ptc([&]() {
    if (stop.stop_requested()) {
      cancelled = true;
      return true;
    }
    return ++iterations > params.max_iterations;
  });
  const ob::PlannerStatus status = planner->solve(ptc);
  result.iterations = std::min<std::int64_t>(iterations, params.max_iterations);
  result.cancelled = cancelled;
  if (status == ob::PlannerStatus::EXACT_SOLUTION) {
    auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
    for (std::size_t i = 0; i < path->getStateCount(); ++i) {
      result.path.push_back(ToEigen(path->getState(i), dim));
    }
    // OMPL may return the exact start and goal states as copies: pin them to the inputs.
    result.path.front() = start;
    result.path.back() = goal;
    result.solved = true;
  }
  return result;
}

std::vector<Eigen::VectorXd> ShortcutPath(std::vector<Eigen::VectorXd> path,
                                          const MotionValidFn& motion_valid,
                                          const Uniform01& uniform01, int attempts) {
  for (int a = 0; a < attempts && path.size() > 2; ++a) {
    const auto n = static_cast<double>(path.size());
    std::size_t i = static_cast<std::size_t>(uniform01() * n);
    std::size_t j = static_cast<std::size_t>(uniform01() * n);
    i = std::min(i, path.size() - 1);
    j = std::min(j, path.size() - 1);
    if (i > j) std::swap(i, j);
    if (j - i < 2) continue;
    if (motion_valid(path[i], path[j])) {
      path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1),
                 path.begin() + static_cast<std::ptrdiff_t>(j));
    }
  }
  // Greedy pass: from each kept state, jump to the farthest state reachable directly.
  std::vector<Eigen::VectorXd> out;
  out.push_back(path.front());
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t next = i + 1;
    for (std::size_t j = path.size() - 1; j > i + 1; --j) {
      if (motion_valid(path[i], path[j])) {
        next = j;
        break;
      }
    }
    out.push_back(path[next]);
    i = next;
  }
  return out;
}

std::vector<Eigen::VectorXd> ShortcutPathPartial(std::vector<Eigen::VectorXd> path,
                                                 const MotionValidFn& motion_valid,
                                                 const Uniform01& uniform01, int attempts,
                                                 const Eigen::VectorXd& inv_speed) {
  auto edge_len = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return ((b - a).cwiseAbs().cwiseProduct(inv_speed)).maxCoeff();
  };
  // The point at arc length `t` of the path with cumulative lengths `cum`: its edge and state.
  auto locate = [&](const std::vector<double>& cum, double t, std::size_t& edge) {
    edge = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), t) - cum.begin());
    edge = std::clamp<std::size_t>(edge == 0 ? 0 : edge - 1, 0, path.size() - 2);
    const double l = cum[edge + 1] - cum[edge];
    const double f = l > 0.0 ? std::clamp((t - cum[edge]) / l, 0.0, 1.0) : 0.0;
    return Eigen::VectorXd(path[edge] + f * (path[edge + 1] - path[edge]));
  };
  for (int a = 0; a < attempts && path.size() > 2; ++a) {
    std::vector<double> cum(path.size(), 0.0);
    for (std::size_t i = 1; i < path.size(); ++i) cum[i] = cum[i - 1] + edge_len(path[i - 1], path[i]);
    const double total = cum.back();
    if (!(total > 0.0)) break;
    double t1 = uniform01() * total;
    double t2 = uniform01() * total;
    if (t1 > t2) std::swap(t1, t2);
    std::size_t e1 = 0, e2 = 0;
    const Eigen::VectorXd p1 = locate(cum, t1, e1);
    const Eigen::VectorXd p2 = locate(cum, t2, e2);
    if (e1 == e2) continue;  // on one straight edge already
    if (!motion_valid(p1, p2)) continue;
    std::vector<Eigen::VectorXd> next(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(e1 + 1));
    if ((p1 - next.back()).cwiseAbs().maxCoeff() > 0.0) next.push_back(p1);
    if ((p2 - path[e2 + 1]).cwiseAbs().maxCoeff() > 0.0) next.push_back(p2);
    next.insert(next.end(), path.begin() + static_cast<std::ptrdiff_t>(e2 + 1), path.end());
    path = std::move(next);
  }
  return ShortcutPath(std::move(path), motion_valid, uniform01, 0);
}

}  // namespace rebarcell::planning
