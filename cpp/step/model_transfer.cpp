// The model read back from Pinocchio's text serialization, in a translation unit of
// its own: the serialization headers (Boost archives over every joint type) are the
// slowest part of the step module to compile, and nothing else needs them.
#include <pinocchio/serialization/model.hpp>

#include "step/robot_impl.hpp"

namespace taskqp {

StepRobot::StepRobot(const std::string& serialized) {
  auto model = std::make_shared<pinocchio::Model>();
  model->loadFromString(serialized);
  impl_ = std::make_unique<Impl>(std::move(model));
}

}  // namespace taskqp
