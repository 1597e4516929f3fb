// Python bindings of the compiled collision scene (module taskqp._collision), with
// nanobind. A module of its own: it links coal, which the rest of the kernel does
// not need, so an install whose coal does not match leaves the kernel untouched.
#include <coal/config.hh>
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <vector>

#include "kernel/index_arrays.hpp"
#include "collision/coal_scene.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using taskqp::CoalScene;
using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using InIdx = taskqp::IndexArray;
using Out1 = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using CMat = Eigen::Ref<const Eigen::MatrixXd>;

using taskqp::index_array;
using taskqp::indices;

// shapes: (kind, params, points) per shape, robot shapes first (see ShapeSpec).
using Shapes = std::vector<std::tuple<int, std::vector<double>, CoalScene::Points>>;

void make_scene(CoalScene* self, const Shapes& shapes, const InIdx& slot_of, const In3& local,
                const InIdx& first, const InIdx& second, const CoalScene::Points& centres_joint,
                const Eigen::VectorXd& radii, double gjk_tolerance, int epa_max_iterations) {
  std::vector<taskqp::ShapeSpec> specs;
  for (const auto& [kind, params, points] : shapes) specs.push_back({kind, params, points});
  if (local.shape(1) != 4 || local.shape(2) != 4) {
    throw nb::value_error("taskqp collision: local placements must be (shapes, 4, 4)");
  }
  std::vector<Eigen::Matrix4d> placements;
  for (size_t g = 0; g < local.shape(0); ++g) {
    placements.push_back(
        Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(local.data() + 16 * g));
  }
  new (self) CoalScene(specs, indices(slot_of), placements, indices(first), indices(second),
                       centres_joint, radii, gjk_tolerance, epa_max_iterations);
}

}  // namespace

NB_MODULE(_collision, m) {
  m.doc() = "taskqp's compiled collision scene: coal shapes, broad phase, damper rows";
  m.attr("COAL_VERSION") = COAL_VERSION;

  nb::class_<CoalScene>(m, "CoalScene")
      .def("__init__", &make_scene, "shapes"_a, "slot_of"_a, "local"_a, "first"_a, "second"_a, "centres_joint"_a,
           "radii"_a, "gjk_tolerance"_a, "epa_max_iterations"_a)
      .def("set_obstacle", &CoalScene::set_obstacle, "k"_a, "pose"_a, "centre"_a, "radius"_a,
           "Obstacle k's world pose (4 x 4) and bounding ball (m).")
      .def(
          "place",
          [](CoalScene& self, const In3& H) {
            if (H.shape(1) != 4 || H.shape(2) != 4) {
              throw nb::value_error("taskqp collision: placements must be (joints, 4, 4)");
            }
            self.place(H.data(), static_cast<Eigen::Index>(H.shape(0)));
          },
          "placements"_a, "The joints' world placements (joints, 4, 4).")
      .def("raise_budget", &CoalScene::raise_budget, "lo"_a, "hi"_a, "bound"_a)
      .def(
          "candidates",
          [](CoalScene& self, double limit) { return index_array(self.candidates(limit)); },
          "limit"_a, "Pairs whose lower bound is below limit (m), in increasing order.")
      .def("lower_bounds", &CoalScene::lower_bounds, "A lower bound of every pair's distance (m).")
      .def_prop_ro("centres", [](const CoalScene& self) { return CoalScene::Points(self.centres()); })
      .def(
          "distances",
          [](CoalScene& self, const InIdx& pairs) { return self.distances(indices(pairs)); },
          "pairs"_a, "Signed distances (m) of the pairs; their witnesses are kept.")
      .def(
          "witness",
          [](const CoalScene& self, Eigen::Index k) {
            double d = 0.0;
            Eigen::Vector3d p1, p2, n;
            self.witness(k, d, p1, p2, n);
            return nb::make_tuple(d, p1, p2, n);
          },
          "k"_a, "Pair k's last (distance, nearest point 1, nearest point 2, normal).")
      .def(
          "damper_rows",
          [](const CoalScene& self, const InIdx& pairs, const CMat& J_world, const In2& support,
             double ds, double di, double xi, Out2 A, Out1 lower) {
            const size_t m = pairs.shape(0);
            if (J_world.rows() != 6 || static_cast<int64_t>(A.shape(1)) != J_world.cols() ||
                static_cast<int64_t>(support.shape(1)) != J_world.cols() ||
                static_cast<Eigen::Index>(support.shape(0)) != self.pairs() || A.shape(0) < m ||
                lower.shape(0) < m) {
              throw nb::value_error("taskqp collision: damper_rows arrays of the wrong size");
            }
            taskqp::check_indices(pairs, self.pairs(), "taskqp collision: damper_rows");
            const std::vector<int64_t> p = indices(pairs);
            const Eigen::Map<const CoalScene::RowMatrix> sd(
                support.data(), static_cast<Eigen::Index>(support.shape(0)),
                static_cast<Eigen::Index>(support.shape(1)));
            self.damper_rows(p, J_world, sd, ds, di, xi, A.data(), lower.data());
          },
          "pairs"_a, "J_world"_a, "support_difference"_a, "ds"_a, "di"_a, "xi"_a, "A"_a,
          "lower"_a, "The damper rows of the pairs (their last distances) into A and lower.");
}
