// Private to the core: the one instantiation of Eigen's SVD on inline matrices (in linalg.cpp),
// which every unit calls instead of compiling its own: Eigen's JacobiSVD is the slowest template
// of the core to compile.
#pragma once

#include "elregion/types.hpp"

namespace elregion {

// The SVD of a finite J = U diag(s) Vᵀ, s decreasing; `options` are Eigen's (ComputeThinU,
// ComputeThinV), U and V written when asked for (nullptr: not wanted).
void jacobi_svd(const MatJ& J, unsigned int options, VecJ& s, MatJ* U, MatJ* V);

}  // namespace elregion
