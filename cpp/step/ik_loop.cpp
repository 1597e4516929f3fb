// The IK loop of taskqp/ik/solve.py in C++ (ik_loop.hpp). Names follow the Python
// (_Progress, _Run.evaluate, _line_search, _StallTest, _attempt, _stop_reason).
#include "step/ik_loop.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "rows/se3.hpp"

namespace taskqp {
namespace {

// ik/solve.py: IMPROVEMENT, AT_LIMIT, LINE_SEARCH_STEPS.
constexpr double kImprovement = 0.05;
constexpr double kAtLimit = 1e-4;
constexpr int kLineSearchSteps = 6;

struct Progress {
  size_t rank = 0;
  double score = 0.0;
  bool converged = false;
  bool better_than(const Progress& other, double by = 0.0) const {
    if (rank != other.rank) return rank > other.rank;
    return score < (1.0 - by) * other.score;
  }
};

struct Point {
  Eigen::VectorXd q;
  Progress progress;
  std::vector<double> errors;
};

double norm_of(const double* x, const bool* keep) {
  double s = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (keep[i]) s += x[i] * x[i];
  }
  return std::sqrt(s);
}

class Run {
 public:
  Run(StepRobot& robot, const std::vector<IkGoal>& goals, const std::vector<int>& order)
      : robot_(robot), goals_(goals), order_(order) {
    for (const IkGoal& g : goals) com_ = com_ || g.com;
  }

  // _Run.point: move to q (kinematics once), measure every goal, keep the best.
  Point point(const Eigen::VectorXd& q) {
    robot_.kinematics(q, com_);
    Point p;
    p.q = q;
    std::map<int, bool> within;
    std::map<int, double> scores;
    for (int lv : order_) within[lv] = true;
    for (const IkGoal& g : goals_) {
      double residual = 0.0;
      auto add = [&](double value, double tol) {
        p.errors.push_back(value);
        if (!(value <= tol)) within[g.level] = false;
      };
      if (g.com) {
        const Eigen::Vector3d e = robot_.com() - g.target.block<3, 1>(0, 3);
        add(e.norm(), g.tol_p);
        for (int i = 0; i < 3; ++i) residual += (g.cost[i] * e[i]) * (g.cost[i] * e[i]);
      } else {
        // err = target⁻¹ · frame (pin.SE3.actInv), as Goal.measure reads it.
        const Eigen::Matrix4d M = robot_.frame_placement(g.frame);
        const Matrix3 Rt = g.target.block<3, 3>(0, 0);
        const Matrix3 R = Rt.transpose() * M.block<3, 3>(0, 0);
        const Vector3 p_err = Rt.transpose() * (M.block<3, 1>(0, 3) - g.target.block<3, 1>(0, 3));
        const bool any_p = g.p_axes[0] || g.p_axes[1] || g.p_axes[2];
        const bool any_r = g.r_axes[0] || g.r_axes[1] || g.r_axes[2];
        if (any_p) add(norm_of(p_err.data(), g.p_axes), g.tol_p);
        if (any_r) {
          const Vector3 w = log3(R);
          add(norm_of(w.data(), g.r_axes), g.tol_r);
        }
        const Vector6 e = log6(R, p_err);
        for (int i = 0; i < 6; ++i) residual += (g.cost[i] * e[i]) * (g.cost[i] * e[i]);
      }
      auto it = scores.find(g.level);
      if (it == scores.end()) {
        scores[g.level] = 0.0 + residual;
      } else {
        it->second += residual;
      }
    }
    p.progress = Progress{order_.size(), 0.0, true};
    for (size_t rank = 0; rank < order_.size(); ++rank) {
      if (!within[order_[rank]]) {
        auto it = scores.find(order_[rank]);
        p.progress = Progress{rank, it == scores.end() ? 0.0 : it->second, false};
        break;
      }
    }
    if (!best_ || p.progress.better_than(best_->progress)) best_ = p;
    return p;
  }

  const Point& best() const { return *best_; }

 private:
  StepRobot& robot_;
  const std::vector<IkGoal>& goals_;
  const std::vector<int>& order_;
  bool com_ = false;
  std::optional<Point> best_;
};

// _StallTest.
struct StallTest {
  StallTest(const Progress& start, int64_t window, const std::vector<int64_t>& iq,
            const std::vector<double>& lo, const std::vector<double>& hi)
      : best(start), window(window), limit_window(std::max<int64_t>(1, (window + 1) / 2)),
        iq(iq), lo(lo), hi(hi) {}
  Progress best;
  int64_t stale = 0, at_limit = 0, window, limit_window;
  const std::vector<int64_t>& iq;
  const std::vector<double>& lo;
  const std::vector<double>& hi;

  void rejected() { stale = window; }
  bool stalled(const Point& at) {
    if (at.progress.better_than(best, kImprovement)) {
      best = at.progress, stale = 0, at_limit = 0;
    } else {
      ++stale;
      bool near = false;
      for (size_t j = 0; j < iq.size() && !near; ++j) {
        const double x = at.q[iq[j]];
        near = std::min(x - lo[j], hi[j] - x) < kAtLimit;
      }
      at_limit = near ? at_limit + 1 : 0;
    }
    return stale >= window || at_limit >= limit_window;
  }
};

}  // namespace

IkOutcome ik_loop(StepRobot& robot, const std::vector<IkGoal>& goals,
                  const std::vector<int>& level_order, const std::vector<int64_t>& iq,
                  const std::vector<double>& lo, const std::vector<double>& hi,
                  int64_t draws, const IkDraw& draw, const Eigen::VectorXd& q0,
                  const IkBudget& budget, const IkVelocity& velocity) {
  IkOutcome out;
  Run run(robot, goals, level_order);
  Point at = run.point(q0);
  int64_t iterations = 0, restarts = 0;
  std::optional<IkReason> reason;
  if (at.progress.converged) reason = IkReason::kConverged;
  Eigen::VectorXd v(robot.nv());
  while (!reason) {
    // _attempt
    StallTest stall(at.progress, budget.stall_iterations, iq, lo, hi);
    while (iterations < budget.max_iterations) {
      if (!velocity(at.q, v)) {
        out.aborted = true;
        return out;
      }
      ++iterations;
      std::optional<Point> accepted;
      const int tries = budget.line_search ? kLineSearchSteps : 1;
      for (int k = 0; k < tries; ++k) {
        Point trial = run.point(robot.integrate(at.q, v, budget.dt * std::ldexp(1.0, -k)));
        if (!budget.line_search || trial.progress.better_than(at.progress)) {
          accepted = std::move(trial);
          break;
        }
      }
      if (!accepted) {
        stall.rejected();
      } else {
        at = std::move(*accepted);
      }
      if (at.progress.converged || stall.stalled(at)) break;
    }
    // _stop_reason (the loop's velocity never fails here: a failing step aborts above).
    if (at.progress.converged) {
      reason = IkReason::kConverged;
    } else if (iterations >= budget.max_iterations) {
      reason = IkReason::kMaxIterations;
    } else if (restarts >= budget.max_restarts || restarts >= draws) {
      reason = IkReason::kStalled;
    } else {
      at = run.point(draw(restarts));
      ++restarts;
      if (at.progress.converged) reason = IkReason::kConverged;
    }
  }
  const Point& end = *reason == IkReason::kConverged ? at : run.best();
  out.q = end.q;
  out.success = end.progress.converged;
  out.errors = end.errors;
  out.reason = *reason;
  out.iterations = iterations;
  out.restarts = restarts;
  return out;
}

namespace {

// NumPy's SeedSequence (numpy/random/bit_generator.pyx) and PCG64 (pcg64.h).
constexpr uint32_t kInitA = 0x43b0d7e5, kMultA = 0x931e8875;
constexpr uint32_t kInitB = 0x8b51f9dd, kMultB = 0x58f38ded;
constexpr uint32_t kMixL = 0xca01f9dd, kMixR = 0x4973f715;
constexpr int kXShift = 16;
constexpr size_t kPool = 4;
constexpr unsigned __int128 kPcgMult =
    (static_cast<unsigned __int128>(0x2360ED051FC65DA4ULL) << 64) | 0x4385DF649FCCF645ULL;

uint32_t hashmix(uint32_t value, uint32_t& hash) {
  value ^= hash;
  hash *= kMultA;
  value *= hash;
  value ^= value >> kXShift;
  return value;
}

uint32_t mix(uint32_t x, uint32_t y) {
  uint32_t r = kMixL * x - kMixR * y;
  r ^= r >> kXShift;
  return r;
}

}  // namespace

SeededUniform::SeededUniform(const std::vector<uint32_t>& entropy,
                             const std::vector<uint32_t>& spawn_key) {
  // SeedSequence.get_assembled_entropy, then mix_entropy into the pool.
  std::vector<uint32_t> words = entropy;
  if (!spawn_key.empty() && words.size() < kPool) words.resize(kPool, 0u);
  words.insert(words.end(), spawn_key.begin(), spawn_key.end());
  uint32_t pool[kPool];
  uint32_t hash = kInitA;
  for (size_t i = 0; i < kPool; ++i) pool[i] = hashmix(i < words.size() ? words[i] : 0u, hash);
  for (size_t src = 0; src < kPool; ++src) {
    for (size_t dst = 0; dst < kPool; ++dst) {
      if (src != dst) pool[dst] = mix(pool[dst], hashmix(pool[src], hash));
    }
  }
  for (size_t src = kPool; src < words.size(); ++src) {
    for (size_t dst = 0; dst < kPool; ++dst) pool[dst] = mix(pool[dst], hashmix(words[src], hash));
  }
  // generate_state(4, np.uint64): 8 words, read as 4 little-endian 64-bit words.
  uint32_t state[8];
  uint32_t hash_b = kInitB;
  for (size_t i = 0; i < 8; ++i) {
    uint32_t v = pool[i % kPool];
    v ^= hash_b;
    hash_b *= kMultB;
    v *= hash_b;
    v ^= v >> kXShift;
    state[i] = v;
  }
  uint64_t w[4];
  for (size_t i = 0; i < 4; ++i) {
    w[i] = static_cast<uint64_t>(state[2 * i]) | (static_cast<uint64_t>(state[2 * i + 1]) << 32);
  }
  // pcg64_set_seed: pcg_setseq_128_srandom_r(state = w0:w1, sequence = w2:w3).
  const unsigned __int128 init = (static_cast<unsigned __int128>(w[0]) << 64) | w[1];
  const unsigned __int128 seq = (static_cast<unsigned __int128>(w[2]) << 64) | w[3];
  state_ = 0;
  inc_ = (seq << 1u) | 1u;
  step();
  state_ += init;
  step();
}

void SeededUniform::step() { state_ = state_ * kPcgMult + inc_; }

double SeededUniform::next() {
  step();  // pcg_setseq_128_xsl_rr_64_random_r
  const uint64_t x = static_cast<uint64_t>(state_ >> 64) ^ static_cast<uint64_t>(state_);
  const unsigned rot = static_cast<unsigned>(state_ >> 122);
  const uint64_t out = (x >> rot) | (x << ((64u - rot) & 63u));
  return static_cast<double>(out >> 11) * (1.0 / 9007199254740992.0);
}

Eigen::VectorXd restart_start(const Eigen::VectorXd& q_ref, const std::vector<int64_t>& iq,
                              const std::vector<double>& lo, const std::vector<double>& hi,
                              double spread, SeededUniform& uniform) {
  Eigen::VectorXd q = q_ref;
  for (size_t j = 0; j < iq.size(); ++j) {
    // volatile: each product rounded before its sum, as NumPy's separate operations do.
    volatile double scaled = (hi[j] - lo[j]) * uniform.next();
    const double u = lo[j] + scaled;
    if (spread == 1.0) {
      q[iq[j]] = u;
    } else {
      const double x = q[iq[j]];
      volatile double moved = spread * (u - x);
      q[iq[j]] = x + moved;
    }
  }
  return q;
}

}  // namespace taskqp
