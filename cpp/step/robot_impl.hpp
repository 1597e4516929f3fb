// StepRobot's Pinocchio side, for the files that compute on it (step.cpp,
// model_transfer.cpp). Every Pinocchio call takes Eigen::VectorXd / MatrixXd, the
// types libpinocchio_default instantiates (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION),
// so the algorithms are not compiled again here.
#pragma once

#include <pinocchio/fwd.hpp>  // first: Boost.MPL's limits before any Boost header
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <memory>

#include "step/robot.hpp"

namespace taskqp {

struct StepRobot::Impl {
  explicit Impl(std::shared_ptr<const pinocchio::Model> m)
      : shared(std::move(m)), model(*shared), data(model) {}
  std::shared_ptr<const pinocchio::Model> shared;
  const pinocchio::Model& model;
  pinocchio::Data data;
  Eigen::VectorXd q;  // the configuration of the last kinematics
};

}  // namespace taskqp
