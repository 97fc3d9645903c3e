// Table 3's F-SMFC parameters.
#include "duav/controller.hpp"

namespace duav {

FsmfcParams paper_fsmfc_params() {
  FsmfcParams p;
  p.xi2_mm_s = 360.0;
  p.k2_min = 12.5;
  p.k2_max = 13.2;
  p.delta2_min = 0.003;
  p.delta2_max = 0.004;
  // Table 3 lists the breakpoints in the order e_L1, e_L2, e_M1, e_L3, e_M2, e_H1, e_M3, e_H2,
  // e_H3 (sorted by value); read per set they are the triangles L, M, H of Fig. 6 and Fig. 7.
  // Shoulders make |e| = 0 (the foot of L) and |e| > 50 (beyond H) fire a rule; without them
  // eq. (27)-(28) would be 0/0 exactly at zero error.
  p.k_schedule.inputs = {{0.0, 3.0, 8.0}, {5.0, 10.0, 20.0}, {14.0, 20.0, 50.0}};
  p.k_schedule.outputs = {12.65, 12.92, 13.15};
  p.k_schedule.shoulders = true;
  p.delta_schedule.inputs = {{0.0, 3.0, 10.0}, {4.0, 10.0, 16.0}, {14.0, 20.0, 50.0}};
  // The paper gives only the bounds 0.003..0.004 of eq. (26), not delta_M: evenly spaced across
  // them (docs/controllers.md).
  p.delta_schedule.outputs = {0.003, 0.0035, 0.004};
  p.delta_schedule.shoulders = true;
  return p;
}

}  // namespace duav
