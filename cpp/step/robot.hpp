// The robot a step runs on, with Pinocchio kept out of this header: the bindings
// (and anything else that includes it) compile without Pinocchio's headers, which
// are most of the step module's build time.
#pragma once

#include <Eigen/Dense>

#include <memory>
#include <string>

namespace taskqp {

// The model handed over from Python (shared, never changed) and data of its own. A
// copy shares the model and gets new data, so each Step (each solver, each thread)
// computes on its own.
class StepRobot {
 public:
  // From pin.Model.saveToString(); throws std::exception when the text is not a model
  // of this Pinocchio version (model_transfer.cpp).
  // binary_file: `serialized` is the path of a file of pin.Model.saveToBinary(path)
  // instead (Pinocchio 3's text archives cannot read back an infinite limit).
  explicit StepRobot(const std::string& serialized, bool binary_file = false);
  StepRobot(const StepRobot& other);
  StepRobot& operator=(const StepRobot&) = delete;
  ~StepRobot();

  int nq() const;
  int nv() const;
  int nframes() const;
  // Joint Jacobians and frame placements at q (forward kinematics included), and the
  // centre of mass with its Jacobian when `com` (as pin.jacobianCenterOfMass(..., False)).
  void kinematics(const Eigen::Ref<const Eigen::VectorXd>& q, bool com);
  Eigen::Matrix4d frame_placement(int frame) const;  // data.oMf[frame], after kinematics
  Eigen::MatrixXd joint_jacobian() const;             // data.J (6 x nv)
  Eigen::Vector3d com() const;
  Eigen::MatrixXd com_jacobian() const;
  Eigen::VectorXd integrate(const Eigen::Ref<const Eigen::VectorXd>& q,
                            const Eigen::Ref<const Eigen::VectorXd>& v, double dt) const;

  struct Impl;  // robot_impl.hpp
  Impl& impl() { return *impl_; }
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace taskqp
