// The key QL-Smooth Observation and QL-Smooth Action share (paper ref. [7]): their smoothing rate.
// Each algorithm declares its own threshold (qlsmooth_obs.cpp, qlsmooth_act.cpp).
#include "xsq/core/algorithm_registry.hpp"

namespace xsq {

XSQ_REGISTER_KEYS(algorithm_key_rank(AlgorithmSection::Paper),
                  {
                      {"smooth.beta", ValueType::Double, 0.2,
                       "QL-Smooth smoothing rate beta, in [0, 1]", Range::closed(0, 1)},
                  })

}  // namespace xsq
