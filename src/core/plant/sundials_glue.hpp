#pragma once
// What the two SUNDIALS steppers share (cvode_plant.cpp, arkode_plant.cpp): the C callbacks that
// give SUNDIALS the piece's right-hand side and event functions (their user data is the
// PieceProblem), and the record of SUNDIALS' last error message that a failed call's SolverError
// carries.

#include <sundials/sundials_nvector.h>

#include <string>

#include "adaptive_plant.hpp"
#include "duav/error.hpp"

namespace duav::detail {

/// The internal steps one solver call may take: a long advance_to (a coarse sample time, a fast
/// disturbance) may need many.
constexpr long kMaxStepsPerCall = 1000000;

/// x' = f(t, x) of the piece, as SUNDIALS calls it (CVRhsFn, ARKRhsFn).
inline int piece_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  static_cast<const PieceProblem*>(user)->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  return 0;
}

/// The piece's event (witness) functions, as SUNDIALS' root finding calls them (CVRootFn,
/// ARKRootFn).
inline int piece_events(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  static_cast<const PieceProblem*>(user)->events(t, N_VGetArrayPointer(y), g);
  return 0;
}

/// SUNDIALS' last error message, kept by its error handler for the SolverError of the call that
/// failed.
class SundialsErrors {
 public:
  explicit SundialsErrors(const char* solver) : solver_(solver) {}

  /// The error handler (CVErrHandlerFn, ARKErrHandlerFn), with this object as its user data.
  /// Warnings (code > 0) are not failures.
  static void handler(int code, const char* module, const char* function, char* msg, void* user) {
    auto* self = static_cast<SundialsErrors*>(user);
    if (code < 0) {
      self->last_ = std::string(module ? module : self->solver_) +
                    "::" + (function ? function : "?") + ": " + (msg ? msg : "");
    }
  }

  /// Throws SolverError when `flag` < 0: "<solver>: <what> failed (<SUNDIALS' message>)".
  void check(int flag, const char* what) const {
    if (flag < 0) {
      std::string message = std::string(solver_) + ": " + what + " failed";
      if (!last_.empty()) message += " (" + last_ + ")";
      throw SolverError(message, flag);
    }
  }

 private:
  const char* solver_;
  std::string last_;
};

}  // namespace duav::detail
