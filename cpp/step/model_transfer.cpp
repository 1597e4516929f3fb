// The model read back from Pinocchio's text serialization, in a translation unit of
// its own: the serialization headers (Boost archives over every joint type) are the
// slowest part of the step module to compile, and nothing else needs them.
// pinocchio/fwd.hpp first: it sets Boost.MPL's limits before any Boost header is read
// (the serialization header includes Boost's variant before it; pin 3.8 needs this).
#include <pinocchio/fwd.hpp>
#include <pinocchio/serialization/model.hpp>

#include "step/robot_impl.hpp"

namespace taskqp {

StepRobot::StepRobot(const std::string& serialized, bool binary_file) {
  auto model = std::make_shared<pinocchio::Model>();
  if (binary_file) {
    model->loadFromBinary(serialized);
  } else {
    model->loadFromString(serialized);
  }
  impl_ = std::make_unique<Impl>(std::move(model));
}

}  // namespace taskqp
