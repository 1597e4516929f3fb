// Whether the hard rows hold at the cascade's answer, measured as the Python
// formulations judge it (taskqp/problem/hard.py, unit_violation): each row of
// E v = d and l ≤ C v ≤ u divided by max(‖row‖, 1), so that a row of norm below 1
// (a collision pair the joints barely move) is judged in its own units. The step
// returns it with the cascade's outcome, so that Python does not form A v again.
#pragma once

#include "kernel/cascade.hpp"

namespace taskqp {

// The largest excess of the hard rows at v (0 if they hold or there are none).
double hard_rows_violation(const HardRows& hard, const Eigen::VectorXd& v);

}  // namespace taskqp
