#!/usr/bin/env python3
"""The paper's PID (section 3.2, Table 1 and Table 3) as an external duav controller.

    duav_run --config configs/sim_offboard_pid.yaml      (duav starts this script per run)

It is the built-in PID with its defaults (parallel form, unfiltered derivative from the loop's
velocity estimate, backward-Euler integrator frozen while the last command was clipped in the
direction it would push), written with the same operations in the same order, so that a lockstep
run reproduces configs/sim_pid.yaml's RMSE (tests/integration/offboard). See docs/offboard.md.
"""
from duav.offboard import Reply, serve

L_S, T_S = 1.5, 13.8                       # Table 3: delay L and time constant T
KP, KI, KD = 0.3053 * T_S / L_S, 0.0787 * L_S, 3.2384 * L_S   # Table 1


class Pid:
    def reset(self):
        self.integral = 0.0

    def update(self, inp):
        e = inp.z_mm - inp.z_d_mm                                 # e = z - z_d (eq. 4)
        edot = inp.zdot_mm_s - inp.zdot_d_mm_s
        dt = inp.dt_s if inp.dt_s > 0.0 else 0.0
        # Conditional anti-windup: the chain clipped the last command toward `excess`.
        excess = inp.last_tau_u_requested_us - inp.last_tau_u_applied_us
        direction = (excess > 0.0) - (excess < 0.0)
        if not direction * (-KI * (e * dt)) > 0.0:
            self.integral += e * dt
        tau_u = -(KP * e + KI * self.integral + KD * edot)
        return Reply(tau_u, kp=KP, ki=KI, kd=KD, integral=self.integral)


if __name__ == "__main__":
    serve(Pid())
