// The layout's buffers (taskqp/problem/layout.py: the box, the hard rows, each level's
// rows and the offsets between levels), bound once per layout compilation and read by
// the cascade and the weighted QP at every step. The kernel's and the step's bindings
// both bind them through this.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kernel/cascade.hpp"
#include "kernel/index_arrays.hpp"

namespace taskqp {

using InVector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InRows = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

inline Eigen::Map<const VectorXd> map_vector(const InVector& a) {
  return {a.data(), static_cast<Eigen::Index>(a.shape(0))};
}

inline Eigen::Map<const RowMatrixXd> map_rows(const InRows& a) {
  return {a.data(), static_cast<Eigen::Index>(a.shape(0)), static_cast<Eigen::Index>(a.shape(1))};
}

struct LayoutBuffers {
  InVector lb, ub, d, l, u, b, w, li, ui, ci;
  InRows E, C, A, Ai;
  std::vector<int64_t> eq, in;  // where each level starts in A and in Ai, and the end
  std::unique_ptr<HardRows> hard;
  std::vector<LevelRows> levels;
  std::unique_ptr<LevelRows> all;  // every level's rows at once, for the weighted QP

  // Keeps the arrays (Python cannot free them while bound) and checks their shapes;
  // `who` starts the errors ("taskqp kernel", "taskqp step").
  void bind(const char* who, InVector lb_, InVector ub_, InRows E_, InVector d_, InRows C_,
            InVector l_, InVector u_, InRows A_, InVector b_, InVector w_, IndexArray eq_,
            InRows Ai_, InVector li_, InVector ui_, InVector ci_, IndexArray in_) {
    lb = lb_, ub = ub_, E = E_, d = d_, C = C_, l = l_, u = u_, A = A_, b = b_, w = w_;
    Ai = Ai_, li = li_, ui = ui_, ci = ci_;
    const size_t n = lb.shape(0);
    if (ub.shape(0) != n || E.shape(1) != n || C.shape(1) != n || A.shape(1) != n ||
        Ai.shape(1) != n || d.shape(0) != E.shape(0) || l.shape(0) != C.shape(0) ||
        u.shape(0) != C.shape(0) || b.shape(0) != A.shape(0) || w.shape(0) != A.shape(0) ||
        li.shape(0) != Ai.shape(0) || ui.shape(0) != Ai.shape(0) ||
        ci.shape(0) != Ai.shape(0) || eq_.shape(0) != in_.shape(0) || eq_.shape(0) < 1) {
      const std::string what = std::string(who) + ": the layout's buffers have inconsistent shapes";
      throw nb::value_error(what.c_str());
    }
    eq = indices(eq_);
    in = indices(in_);
    hard = std::make_unique<HardRows>(HardRows{map_vector(lb), map_vector(ub), map_rows(E),
                                               map_vector(d), map_rows(C), map_vector(l),
                                               map_vector(u)});
    levels.clear();
    const auto Ar = map_rows(A);
    const auto Air = map_rows(Ai);
    for (size_t k = 0; k + 1 < eq.size(); ++k) {
      const Eigen::Index s = eq[k], m = eq[k + 1] - eq[k], si = in[k], mi = in[k + 1] - in[k];
      if (s < 0 || m < 0 || s + m > Ar.rows() || si < 0 || mi < 0 || si + mi > Air.rows()) {
        const std::string what = std::string(who) + ": level offsets outside the layout's rows";
        throw nb::value_error(what.c_str());
      }
      levels.push_back(LevelRows{Ar.middleRows(s, m), map_vector(b).segment(s, m),
                                 map_vector(w).segment(s, m), Air.middleRows(si, mi),
                                 map_vector(li).segment(si, mi), map_vector(ui).segment(si, mi),
                                 map_vector(ci).segment(si, mi)});
    }
    all = std::make_unique<LevelRows>(LevelRows{Ar, map_vector(b), map_vector(w), Air,
                                                map_vector(li), map_vector(ui), map_vector(ci)});
  }
};

}  // namespace taskqp
