// The kernel's cascade and weighted QP, made and destroyed where they are compiled.
//
// The solvers are built for the machine's own vector instructions (-march=native),
// the step's other files for any x86-64 (they share Pinocchio's types with
// libpinocchio). Eigen aligns its heap blocks to the widest vector the file is
// compiled for, by its own scheme when malloc's alignment falls short, so a matrix
// allocated on one side must be freed on the same side: these functions keep
// every allocation and release of a solver's memory in native code.
#pragma once

#include <memory>

#include "kernel/cascade.hpp"
#include "kernel/weighted.hpp"

namespace taskqp {

struct CascadeDeleter {
  void operator()(Cascade* p) const;
};
struct WeightedDeleter {
  void operator()(Weighted* p) const;
};
using CascadePtr = std::unique_ptr<Cascade, CascadeDeleter>;
using WeightedPtr = std::unique_ptr<Weighted, WeightedDeleter>;

CascadePtr make_cascade(const CascadeSettings& settings);
WeightedPtr make_weighted(double damping, double tolerance, bool fast_path);

// The weighted residuals ‖diag(w)(A v − b)‖ of each level (offsets into A's rows).
void level_residuals(const LevelRows& all, const VectorXd& v, const int64_t* offsets,
                     size_t levels, double* out);

}  // namespace taskqp
