// An alternative integrator of the hybrid plant (adaptive_plant.cpp), `integrator.method:
// arkode`: SUNDIALS ARKODE's explicit Runge-Kutta (ERKStep) with the embedded Dormand-Prince 5(4)
// pair (ARKODE_DORMAND_PRINCE_7_4_5), adaptive step, root finding for the events. A one-step
// method has no history to lose at the zero-order-hold jump: a restart (ERKStepReset) only drops
// the first-same-as-last stage, and it starts again with the step size the integrator had
// (ERKStepSetInitStep), not with an order-1 start as CVODE must. The table was chosen with
// bench_plant --sweep: it takes one step per sample at 1 and at 10 ms in the paper's loop, with
// fewer stages than Verner 6(5) or Fehlberg 8(7), where Zonneveld 4(3) needs three steps per
// 10-ms sample at 1e-12 (docs/model.md "Integrators").

#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <string>

#include "adaptive_plant.hpp"
#include "duav/error.hpp"
#include "sundials_glue.hpp"

namespace duav::detail {
namespace {

class ArkodeStepper final : public Stepper {
 public:
  ArkodeStepper(PieceProblem* problem, int n, const IntegratorParams& integrator,
                const ArkodeTuning& tuning)
      : keep_step_(tuning.keep_step), max_step_(integrator.max_step_s) {
    check(SUNContext_Create(nullptr, &h_.ctx), "SUNContext_Create");
    h_.y = N_VNew_Serial(n, h_.ctx);
    if (h_.y == nullptr) throw SolverError("ARKODE: cannot allocate the state vector", -20);
    N_VConst(0.0, h_.y);
    h_.mem = ERKStepCreate(&piece_rhs, 0.0, h_.y, h_.ctx);
    if (h_.mem == nullptr) throw SolverError("ARKODE: ERKStepCreate failed", -20);
    check(ERKStepSetErrHandlerFn(h_.mem, &SundialsErrors::handler, &errors_),
          "ERKStepSetErrHandlerFn");
    check(ERKStepSetUserData(h_.mem, problem), "ERKStepSetUserData");
    check(ERKStepSStolerances(h_.mem, integrator.rtol, integrator.atol), "ERKStepSStolerances");
    check(ERKStepSetTableNum(h_.mem,
                             static_cast<ARKODE_ERKTableID>(
                                 tuning.table >= 0 ? tuning.table : ARKODE_DORMAND_PRINCE_7_4_5)),
          "ERKStepSetTableNum");
    check(ERKStepSetMaxNumSteps(h_.mem, kMaxStepsPerCall), "ERKStepSetMaxNumSteps");
    if (max_step_ > 0.0) check(ERKStepSetMaxStep(h_.mem, max_step_), "ERKStepSetMaxStep");
    check(ERKStepRootInit(h_.mem, kNumEventFunctions, &piece_events), "ERKStepRootInit");
    check(ERKStepSetNoInactiveRootWarn(h_.mem), "ERKStepSetNoInactiveRootWarn");
  }

  double* state() override { return N_VGetArrayPointer(h_.y); }

  void restart(double t, double h0, const int* dirs) override {
    // The step the integrator would take next: valid after the jump too (the error controller
    // rejects and cuts it if not); 0 before the first step, i.e. ARKODE's own estimate.
    double h = h0;
    if (h <= 0.0 && keep_step_ && steps() > 0) ERKStepGetCurrentStep(h_.mem, &h);
    check(ERKStepReset(h_.mem, t, h_.y), "ERKStepReset");
    int d[kNumEventFunctions];
    for (int i = 0; i < kNumEventFunctions; ++i) d[i] = dirs[i];
    check(ERKStepSetRootDirection(h_.mem, d), "ERKStepSetRootDirection");
    check(ERKStepSetInitStep(h_.mem, h > 0.0 ? h : 0.0), "ERKStepSetInitStep");
    ++reinits_;
  }

  void set_stop_time(double t1) override {
    check(ERKStepSetStopTime(h_.mem, t1), "ERKStepSetStopTime");
  }

  Outcome evolve(double t1, double* t_reached) override {
    sunrealtype tret = *t_reached;
    const int flag = ERKStepEvolve(h_.mem, t1, h_.y, &tret, ARK_NORMAL);
    *t_reached = tret;
    if (flag == ARK_ROOT_RETURN) return Outcome::kRoot;
    check(flag, "ERKStepEvolve");
    return Outcome::kReached;
  }

  void root_info(int* found) override {
    check(ERKStepGetRootInfo(h_.mem, found), "ERKStepGetRootInfo");
  }

  IntegratorStats counters() const override {
    IntegratorStats s;
    long nfe = 0;
    ERKStepGetNumRhsEvals(h_.mem, &nfe);
    s.steps = steps();
    s.rhs_evals = nfe;
    s.reinits = reinits_;
    return s;
  }
  const char* name() const override { return "ARKODE"; }

 private:
  long steps() const {
    long nst = 0;
    ERKStepGetNumSteps(h_.mem, &nst);
    return nst;
  }
  void check(int flag, const char* what) const { errors_.check(flag, what); }

  // Owns the SUNDIALS objects; a member, so that a throwing constructor still frees them.
  struct Handles {
    SUNContext ctx = nullptr;
    N_Vector y = nullptr;
    void* mem = nullptr;
    Handles() = default;
    Handles(const Handles&) = delete;
    Handles& operator=(const Handles&) = delete;
    ~Handles() {
      if (mem != nullptr) ERKStepFree(&mem);
      if (y != nullptr) N_VDestroy(y);
      if (ctx != nullptr) SUNContext_Free(&ctx);
    }
  };

  Handles h_;
  bool keep_step_;
  double max_step_;
  std::int64_t reinits_ = 0;
  SundialsErrors errors_{"ARKODE"};
};

}  // namespace

std::unique_ptr<Stepper> make_arkode_stepper(PieceProblem* problem, int n,
                                             const IntegratorParams& integrator,
                                             const ArkodeTuning& tuning) {
  return std::make_unique<ArkodeStepper>(problem, n, integrator, tuning);
}

}  // namespace duav::detail
