// Zero-order Sugeno system of eq. (27)-(28). See include/duav/fuzzy.hpp.
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "duav/error.hpp"
#include "duav/fuzzy.hpp"

namespace duav {

double TriangularMf::degree(double x) const {
  // The peak test comes first so that a degenerate side (left == peak or peak == right, a
  // right-angled triangle) still reaches 1 at its peak instead of 0/0.
  if (x == peak) return 1.0;
  if (x < peak) return x <= left ? 0.0 : (x - left) / (peak - left);
  return x >= right ? 0.0 : (right - x) / (right - peak);
}

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument("SugenoSystem: " + what);
}

}  // namespace

SugenoSystem::SugenoSystem(SugenoParams params) : params_(std::move(params)) {
  const auto& mfs = params_.inputs;
  require(!mfs.empty(), "at least one membership function is needed");
  require(params_.outputs.size() == mfs.size(),
          "one rule consequent per membership function is needed (" + std::to_string(mfs.size()) +
              " functions, " + std::to_string(params_.outputs.size()) + " outputs)");
  for (std::size_t n = 0; n < mfs.size(); ++n) {
    const auto& mf = mfs[n];
    const std::string which = "membership function " + std::to_string(n + 1);
    require(std::isfinite(mf.left) && std::isfinite(mf.peak) && std::isfinite(mf.right),
            which + " has a non-finite breakpoint");
    require(mf.left <= mf.peak && mf.peak <= mf.right,
            which + " must satisfy left <= peak <= right");
    require(mf.left < mf.right, which + " has zero width");
    require(std::isfinite(params_.outputs[n]),
            "output " + std::to_string(n + 1) + " is not finite");
    if (n > 0) {
      // Shoulders extend the first function to the left and the last to the right; that only
      // makes sense when the functions are ordered along the input axis.
      require(mf.peak > mfs[n - 1].peak, which + " must peak after the previous one (ascending)");
      require(mf.left >= mfs[n - 1].left && mf.right >= mfs[n - 1].right,
              which + " must not start or end before the previous one (ascending)");
    }
  }
}

double SugenoSystem::degree(std::size_t n, double x) const {
  const auto& mf = params_.inputs[n];
  if (params_.shoulders) {
    if (n == 0 && x <= mf.peak) return 1.0;
    if (n + 1 == params_.inputs.size() && x >= mf.peak) return 1.0;
  }
  return mf.degree(x);
}

double SugenoSystem::evaluate_into(double x, double* degrees_out) const {
  double weight_sum = 0.0;
  double weighted = 0.0;
  for (std::size_t n = 0; n < params_.inputs.size(); ++n) {
    const double mu = degree(n, x);
    degrees_out[n] = mu;
    weight_sum += mu;
    weighted += mu * params_.outputs[n];
  }
  // Eq. (27)-(28) are 0/0 when no rule fires: possible only without shoulders, outside the
  // support, or for a non-finite input. The result is then undefined and reported as NaN rather
  // than invented; a controller passes it on, and the command chain holds the last command.
  if (!(weight_sum > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return weighted / weight_sum;
}

SugenoResult SugenoSystem::evaluate(double x) const {
  SugenoResult result;
  result.degrees.resize(params_.inputs.size());
  result.value = evaluate_into(x, result.degrees.data());
  return result;
}

}  // namespace duav
