"""The sampled PID loop of a DC motor built from python-control, as a control engineer would
build it from the documented discretisation (README "The PID", DESIGN §4.2), to hold qfi to it.

    pid_loop.py PLANT.json KP KD KI TF ANTI_WINDUP TT DERIVATIVE DELAY_SAMPLES TS DURATION
        Reads the motor's parameters from qfi's plant file (J, b, K, R, L, V_max, w_ref,
        t_step), builds its continuous state space (x = [w, i], u = V, y = w) with
        `control.ss`, discretises it exactly for a zero-order hold with `control.c2d(…, 'zoh')`,
        and closes the loop sample by sample with the PID: e = r - y, the derivative through
        1/(Tf s + 1) by backward Euler on the error or on -y, the rectangle-rule integral of e
        including this sample, the command clipped to +-V_max with the named anti-windup
        (none, conditional, back-calculation with TT), the measurement and the set-point DELAY
        samples late (the first ones before that). Prints CSV: t,w,i,u (one row per sample).
"""
import json
import sys

import control
import numpy as np


def main():
    (plant_file, kp, kd, ki, tf, anti_windup, tt, derivative, delay, ts, duration) = sys.argv[1:]
    kp, kd, ki, tf, tt, ts, duration = map(float, (kp, kd, ki, tf, tt, ts, duration))
    delay = int(delay)
    with open(plant_file, encoding="utf-8") as f:
        p = {k: v["value"] for k, v in json.load(f)["parameters"].items()}
    J, b, K, R, L = p["J"], p["b"], p["K"], p["R"], p["L"]
    v_max, w_ref, t_step = p["V_max"], p["w_ref"], p["t_step"]
    # J w' = K i - b w;  L i' = V - R i - K w;  y = w.
    A = [[-b / J, K / J], [-K / L, -R / L]]
    B = [[0.0], [1.0 / L]]
    C = [[1.0, 0.0]]
    sysd = control.c2d(control.ss(A, B, C, [[0.0]]), ts, method="zoh")
    Ad, Bd, Cd = np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C)

    samples = int(round(duration / ts))
    x = np.zeros(2)
    line = []  # (measured y, set-point), oldest first
    de = ie = 0.0
    prev_e = prev_y = None
    print("t,w,i,u")
    for k in range(samples):
        t = k * ts
        y_now = float((Cd @ x)[0])
        r_now = w_ref * (1.0 if t > t_step else 0.0)
        if k == 0:
            line = [(y_now, r_now)] * (delay + 1)
        line = line[1:] + [(y_now, r_now)]
        y, r = line[0]
        e = r - y
        if derivative == "error":
            de = (tf * de + (e - (e if prev_e is None else prev_e))) / (tf + ts)
        else:
            de = (tf * de - (y - (y if prev_y is None else prev_y))) / (tf + ts)
        ie_before = ie
        ie = ie + ts * e
        v = kp * e + kd * de + ki * ie
        if anti_windup == "conditional" and abs(v) > v_max and v * (ki * e) > 0.0:
            ie = ie_before
            v = kp * e + kd * de + ki * ie
        u = min(max(v, -v_max), v_max)
        if anti_windup == "back-calculation" and ki != 0.0:
            ie = ie + (ts / tt) * (u - v) / ki
        prev_e, prev_y = e, y
        print(f"{t!r},{float(x[0])!r},{float(x[1])!r},{float(u)!r}")
        x = Ad @ x + (Bd * u).ravel()


if __name__ == "__main__":
    main()
