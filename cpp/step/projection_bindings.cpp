// Python bindings of the projection (step/projection.hpp): taskqp._step.Projection,
// added to the module by bindings.cpp's one call of bind_projection.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <string>
#include <vector>

#include "kernel/index_arrays.hpp"
#include "step/projection.hpp"
#include "step/robot.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using taskqp::Index;
using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Out1 = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Flags2 = nb::ndarray<const uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using InIdx = taskqp::IndexArray;
using Q = Eigen::Ref<const Eigen::VectorXd>;

[[noreturn]] void bad(const char* what) {
  throw nb::value_error((std::string("taskqp projection: ") + what).c_str());
}

void make(taskqp::Projection* self, const taskqp::StepRobot& robot, int64_t m, InIdx starts, Flags2 kept,
                         InIdx support, InIdx offsets, InIdx frame_ids, InIdx com_starts,
                         Flags2 com_kept, InIdx segments) {
  const size_t k = starts.shape(0), c = com_starts.shape(0);
  const int64_t nv = robot.nv();
  if (kept.shape(0) != k || kept.shape(1) != 6 || offsets.shape(0) != k + 1 ||
      frame_ids.shape(0) != k || com_kept.shape(0) != c || com_kept.shape(1) != 3 ||
      segments.shape(0) % 3 != 0 || m < 0) {
    bad("arrays of the wrong size");
  }
  auto inside = [&](int64_t start, size_t count) {
    if (start < 0 || start + static_cast<int64_t>(count) > m) bad("a block outside the rows");
  };
  std::vector<taskqp::FrameBlock> blocks(k);
  for (size_t i = 0; i < k; ++i) {
    blocks[i].start = starts.data()[i];
    for (int r = 0; r < 6; ++r) {
      if (kept.data()[6 * i + r]) blocks[i].rows.push_back(r);
    }
    inside(blocks[i].start, blocks[i].rows.size());
    const int64_t a = offsets.data()[i], b = offsets.data()[i + 1];
    if (a < 0 || b < a || b > static_cast<int64_t>(support.shape(0))) bad("support offsets");
    for (int64_t s = a; s < b; ++s) {
      if (support.data()[s] < 0 || support.data()[s] >= nv) bad("support column");
      blocks[i].support.push_back(support.data()[s]);
    }
    if (frame_ids.data()[i] < 0 || frame_ids.data()[i] >= robot.nframes()) bad("frame id");
  }
  std::vector<taskqp::ComBlock> coms(c);
  for (size_t i = 0; i < c; ++i) {
    coms[i].start = com_starts.data()[i];
    for (int r = 0; r < 3; ++r) {
      if (com_kept.data()[3 * i + r]) coms[i].rows.push_back(r);
    }
    inside(coms[i].start, coms[i].rows.size());
  }
  std::vector<std::array<Index, 3>> segs(segments.shape(0) / 3);
  for (size_t i = 0; i < segs.size(); ++i) {
    for (int j = 0; j < 3; ++j) segs[i][j] = segments.data()[3 * i + j];
    if (segs[i][0] < 0 || segs[i][1] < segs[i][0] || segs[i][2] < segs[i][1] || segs[i][2] > m) {
      bad("a task's row segment");
    }
  }
  std::vector<int64_t> ids(frame_ids.data(), frame_ids.data() + k);
  new (self) taskqp::Projection(robot, std::move(blocks), std::move(ids), std::move(coms),
                                std::move(segs), m);
}

nb::tuple correct(taskqp::Projection& self, const Q& q, const Q& v, double dt, In1 lower,
                  In1 upper, In3 frame_targets, In2 com_targets, In1 row_target,
                  double tolerance, int max_iterations, double eps, Out1 v_out) {
  const Index nv = v.size();
  if (static_cast<Index>(lower.shape(0)) != nv || static_cast<Index>(upper.shape(0)) != nv ||
      static_cast<Index>(v_out.shape(0)) != nv ||
      static_cast<Index>(frame_targets.shape(0)) != self.frames() ||
      frame_targets.shape(1) != 4 || frame_targets.shape(2) != 4 ||
      static_cast<Index>(com_targets.shape(0)) != self.coms() || com_targets.shape(1) != 3 ||
      (row_target.shape(0) != 0 && static_cast<Index>(row_target.shape(0)) != self.rows())) {
    bad("arrays of the wrong size");
  }
  taskqp::ProjectionSettings s{tolerance, max_iterations, eps};
  taskqp::ProjectionOutcome out;
  {
    nb::gil_scoped_release release;
    out = self.correct(q, v, dt, lower.data(), upper.data(), frame_targets.data(),
                       com_targets.data(), row_target.shape(0) ? row_target.data() : nullptr, s,
                       v_out.data());
  }
  return nb::make_tuple(out.iterations, out.position, out.orientation, out.initial_position,
                        out.initial_orientation, out.converged, out.failed, out.limited);
}

}  // namespace

void bind_projection(nb::module_& m) {
  nb::class_<taskqp::Projection>(m, "Projection")
      .def("__init__", &make,
           "robot"_a, "m"_a, "starts"_a, "kept"_a, "support"_a, "support_offsets"_a,
           "frame_ids"_a, "com_starts"_a, "com_kept"_a, "segments"_a,
           "The hard frame and CoM constraints' rows (frames first, m in all): frame blocks "
           "(first row, kept rows of 6, support columns, frame id), CoM blocks (first row, "
           "kept rows of 3), and per task (start, mid, stop) of its position and orientation "
           "rows, flattened.")
      .def("correct", &correct, "q"_a, "v"_a, "dt"_a, "lower"_a, "upper"_a, "frame_targets"_a,
           "com_targets"_a, "row_target"_a, "tolerance"_a, "max_iterations"_a, "eps"_a,
           "v_out"_a,
           "Project q ⊕ v dt onto the constraints (GIL released): (iterations, position and "
           "orientation residual after, the same before, converged, failed, limited tangent "
           "indices); v_out holds the corrected velocity when iterations > 0.");
}
