#pragma once
// A single-input zero-order Sugeno fuzzy system: triangular membership functions, one rule per
// membership function ("IF x is M_n THEN y = y_n", Table 2), and weighted-average
// defuzzification, eq. (27)-(28):  y = sum_n mu_n(x) y_n / sum_n mu_n(x).

#include <array>
#include <vector>

namespace duav {

/// Triangle with feet at `left` and `right` and peak at `peak` (left <= peak <= right).
/// With shoulders enabled the system treats its first function as 1 below its peak and its last
/// as 1 above its peak, so that every input has at least one rule firing.
struct TriangularMf {
  double left = 0.0;
  double peak = 0.0;
  double right = 0.0;
  double degree(double x) const;
};

struct SugenoParams {
  std::vector<TriangularMf> inputs;  ///< ascending, one per rule
  std::vector<double> outputs;       ///< rule consequents y_n, same length as inputs
  bool shoulders = true;
};

struct SugenoResult {
  double value = 0.0;
  std::vector<double> degrees;  ///< mu_n(x), one per rule
};

class SugenoSystem {
 public:
  /// Throws duav::InvalidArgument on inconsistent parameters (the config loader checks first and
  /// reports the file and key).
  explicit SugenoSystem(SugenoParams params);
  SugenoResult evaluate(double x) const;
  /// mu_n(x) without allocating; `out` must hold size() values. Returns the weighted average,
  /// or NaN when no rule fires (eq. 27-28 are 0/0; only without shoulders or for NaN input).
  double evaluate_into(double x, double* degrees_out) const;
  std::size_t size() const { return params_.inputs.size(); }
  const SugenoParams& params() const { return params_; }

 private:
  double degree(std::size_t n, double x) const;
  SugenoParams params_;
};

}  // namespace duav
