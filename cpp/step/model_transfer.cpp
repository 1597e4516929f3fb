#include "step/model_transfer.hpp"

#include <pinocchio/serialization/model.hpp>

namespace taskqp {

pinocchio::Model model_from_string(const std::string& text) {
  pinocchio::Model model;
  model.loadFromString(text);
  return model;
}

}  // namespace taskqp
