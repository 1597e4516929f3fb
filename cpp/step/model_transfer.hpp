// A Pinocchio model handed over from Python as Pinocchio's own text serialization
// (pin.Model.saveToString()), read back by the C++ library of the same version.
//
// Kept in a translation unit of its own: the serialization headers (Boost
// archives over every joint type) take most of the step module's build time, and
// nothing else needs them.
#pragma once

#include <pinocchio/multibody/model.hpp>

#include <string>

namespace taskqp {

// Throws std::exception when the text is not a model of this Pinocchio version.
pinocchio::Model model_from_string(const std::string& text);

}  // namespace taskqp
