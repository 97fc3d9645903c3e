// The default integrator of the hybrid plant (adaptive_plant.cpp): SUNDIALS CVODE, Adams-Moulton
// with fixed-point iteration. The plant is not stiff (its eigenvalues are 0, the lags' -1/T and
// the drag's -dD/dv, all far below 1/sample), so no Jacobian is needed; CvodeTuning::bdf is there
// for the benchmark's comparison. A restart is CVodeReInit, which drops the multistep history
// (CVODE then starts again at order 1: what binds its cost, docs/model.md "CVODE").

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <string>

#include "adaptive_plant.hpp"
#include "duav/error.hpp"
#include "sundials_glue.hpp"

namespace duav::detail {
namespace {

class CvodeStepper final : public Stepper {
 public:
  CvodeStepper(PieceProblem* problem, int n, const IntegratorParams& integrator,
               const CvodeTuning& tuning)
      : problem_(problem) {
    check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create");
    y_ = N_VNew_Serial(n, ctx_);
    if (y_ == nullptr) throw SolverError("CVODE: cannot allocate the state vector", CV_MEM_FAIL);
    N_VConst(0.0, y_);
    // Before CVodeInit: CVODE clones its work vectors from y_, with y_'s operations.
    if (tuning.fused_ops) check(N_VEnableFusedOps_Serial(y_, SUNTRUE), "N_VEnableFusedOps_Serial");
    mem_ = CVodeCreate(tuning.bdf ? CV_BDF : CV_ADAMS, ctx_);
    if (mem_ == nullptr) throw SolverError("CVODE: CVodeCreate failed", CV_MEM_FAIL);
    check(CVodeSetErrHandlerFn(mem_, &SundialsErrors::handler, &errors_), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, &piece_rhs, 0.0, y_), "CVodeInit");
    check(CVodeSetUserData(mem_, problem_), "CVodeSetUserData");
    check(CVodeSStolerances(mem_, integrator.rtol, integrator.atol), "CVodeSStolerances");
    if (tuning.bdf) {
      A_ = SUNDenseMatrix(n, n, ctx_);
      ls_ = SUNLinSol_Dense(y_, A_, ctx_);
      if (A_ == nullptr || ls_ == nullptr) throw SolverError("CVODE: no dense solver", -1);
      check(CVodeSetLinearSolver(mem_, ls_, A_), "CVodeSetLinearSolver");
    } else {
      nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
      if (nls_ == nullptr) throw SolverError("CVODE: cannot create the fixed-point solver", -1);
      check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
    }
    check(CVodeSetMaxOrd(mem_, tuning.max_order), "CVodeSetMaxOrd");
    check(CVodeSetMaxNumSteps(mem_, kMaxStepsPerCall), "CVodeSetMaxNumSteps");
    if (integrator.max_step_s > 0.0) {
      check(CVodeSetMaxStep(mem_, integrator.max_step_s), "CVodeSetMaxStep");
    }
    check(CVodeRootInit(mem_, kNumEventFunctions, &piece_events), "CVodeRootInit");
  }
  CvodeStepper(const CvodeStepper&) = delete;
  CvodeStepper& operator=(const CvodeStepper&) = delete;

  double* state() override { return N_VGetArrayPointer(y_); }

  void restart(double t, double h0, const int* dirs) override {
    done_ = current();  // CVodeReInit zeroes CVODE's counters
    check(CVodeReInit(mem_, t, y_), "CVodeReInit");
    int d[kNumEventFunctions];
    for (int i = 0; i < kNumEventFunctions; ++i) d[i] = dirs[i];
    check(CVodeSetRootDirection(mem_, d), "CVodeSetRootDirection");
    if (h0 > 0.0) check(CVodeSetInitStep(mem_, h0), "CVodeSetInitStep");
    ++done_.reinits;
  }

  void set_stop_time(double t1) override { check(CVodeSetStopTime(mem_, t1), "CVodeSetStopTime"); }

  Outcome evolve(double t1, double* t_reached) override {
    sunrealtype tret = *t_reached;
    const int flag = CVode(mem_, t1, y_, &tret, CV_NORMAL);
    *t_reached = tret;
    if (flag == CV_ROOT_RETURN) return Outcome::kRoot;
    check(flag, "CVode");
    return Outcome::kReached;
  }

  void root_info(int* found) override { check(CVodeGetRootInfo(mem_, found), "CVodeGetRootInfo"); }

  IntegratorStats counters() const override { return current(); }
  const char* name() const override { return "CVODE"; }

 private:
  IntegratorStats current() const {
    IntegratorStats s = done_;
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(mem_, &nst);
    CVodeGetNumRhsEvals(mem_, &nfe);
    s.steps += nst;
    s.rhs_evals += nfe;
    return s;
  }

  void check(int flag, const char* what) const { errors_.check(flag, what); }

  // Owns the SUNDIALS objects; a member, so that a throwing constructor still frees them.
  struct Handles {
    SUNContext ctx = nullptr;
    N_Vector y = nullptr;
    void* mem = nullptr;
    SUNNonlinearSolver nls = nullptr;
    SUNMatrix A = nullptr;
    SUNLinearSolver ls = nullptr;
    Handles() = default;
    Handles(const Handles&) = delete;
    Handles& operator=(const Handles&) = delete;
    ~Handles() {
      if (mem != nullptr) CVodeFree(&mem);
      if (nls != nullptr) SUNNonlinSolFree(nls);
      if (ls != nullptr) SUNLinSolFree(ls);
      if (A != nullptr) SUNMatDestroy(A);
      if (y != nullptr) N_VDestroy(y);
      if (ctx != nullptr) SUNContext_Free(&ctx);
    }
  };

  PieceProblem* problem_;
  Handles h_;
  SUNContext& ctx_ = h_.ctx;
  N_Vector& y_ = h_.y;
  void*& mem_ = h_.mem;
  SUNNonlinearSolver& nls_ = h_.nls;
  SUNMatrix& A_ = h_.A;
  SUNLinearSolver& ls_ = h_.ls;
  SundialsErrors errors_{"CVODE"};
  IntegratorStats done_;  // counters of the restarts before the current one
};

}  // namespace

std::unique_ptr<Stepper> make_cvode_stepper(PieceProblem* problem, int n,
                                            const IntegratorParams& integrator,
                                            const CvodeTuning& tuning) {
  return std::make_unique<CvodeStepper>(problem, n, integrator, tuning);
}

}  // namespace duav::detail
