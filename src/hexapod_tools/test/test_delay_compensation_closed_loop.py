"""Delay compensation in the closed loop on the simulated plant: told the realtime
graph's sample-to-command delay, NCFS is back to its zero-delay accuracy."""
import numpy as np

from hexapod_tools.simulate import load_scenario, run_scenario


def _leg_err(rec, t0=0.5):
    m = rec.t_s >= t0
    return float(np.max(np.abs(rec.stroke_true_m[m] - rec.stroke_desired_m[m])))


def test_compensation_recovers_the_lockstep_accuracy_in_closed_loop():
    """paper_sim (nominal theta), 4 s, NCFS, the realtime graph's delay of 0.65 ms:
    uncompensated the cancelled stiffness is evaluated 0.65 ms early and the error grows;
    told the delay, the law is back to (here: better than) its zero-delay accuracy.
    Measured when written: 0 ms 0.199 mm; 0.65 ms 0.546 mm, compensated 0.082 mm."""
    sc = load_scenario("paper_sim_nominal")
    zero, _ = run_scenario(sc, "ncfs", duration_s=4.0)
    late, _ = run_scenario(sc, "ncfs", duration_s=4.0, command_delay_s=0.65e-3)
    comp, _ = run_scenario(sc, "ncfs", duration_s=4.0, command_delay_s=0.65e-3, compensate_delay=True)
    e0, e1, e2 = _leg_err(zero), _leg_err(late), _leg_err(comp)
    print(f"max leg error after 0.5 s: no delay {1e3 * e0:.4f} mm, 0.65 ms {1e3 * e1:.4f} mm, "
          f"compensated {1e3 * e2:.4f} mm")
    assert e1 > 1.5 * e0, (e0, e1)
    assert e2 < 0.5 * e1 and e2 < 1.2 * e0, (e0, e1, e2)
    # the PID has nothing to compensate: the flag changes nothing
    p1, _ = run_scenario(sc, "pid", duration_s=0.5, command_delay_s=0.65e-3)
    p2, _ = run_scenario(sc, "pid", duration_s=0.5, command_delay_s=0.65e-3, compensate_delay=True)
    np.testing.assert_array_equal(p1.valve_input, p2.valve_input)
