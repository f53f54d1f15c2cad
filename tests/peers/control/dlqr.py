"""python-control's discrete LQR on the plants qfi designs one for (qfi lqr show).

    dlqr.py motor PLANT.json TS R Q1 Q2
        Builds the DC motor's state space from qfi's plant file's parameters (J w' = K i - b w,
        L i' = V - R i - K w), discretises it for a zero-order hold (`control.c2d`) and solves
        the discrete LQR (`control.dlqr`).
    dlqr.py given
        Reads `qfi lqr show --json` on stdin and does the same from its continuous A and B
        (a nonlinear plant's linearisation is qfi's; the sampling and the Riccati equation are
        python-control's).
    Prints JSON: {"k": [...], "ad": [[...]], "bd": [...], "poles": [[re, im], ...]}.
"""
import json
import sys

import control
import numpy as np


def design(A, B, ts, q, r):
    sysd = control.c2d(control.ss(A, B, np.eye(len(A)), np.zeros((len(A), 1))), ts, method="zoh")
    K, _, poles = control.dlqr(sysd.A, sysd.B, np.diag(q), np.array([[r]]))
    return {
        "k": [float(v) for v in np.asarray(K).ravel()],
        "ad": [[float(v) for v in row] for row in np.asarray(sysd.A)],
        "bd": [float(v) for v in np.asarray(sysd.B).ravel()],
        "poles": sorted([[float(p.real), float(p.imag)] for p in poles]),
    }


def main():
    if sys.argv[1] == "motor":
        plant_file, ts, r = sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
        q = [float(v) for v in sys.argv[5:]]
        with open(plant_file, encoding="utf-8") as f:
            p = {k: v["value"] for k, v in json.load(f)["parameters"].items()}
        J, b, K, R, L = p["J"], p["b"], p["K"], p["R"], p["L"]
        A = [[-b / J, K / J], [-K / L, -R / L]]
        B = [[0.0], [1.0 / L]]
        print(json.dumps(design(A, B, ts, q, r)))
    else:
        shown = json.load(sys.stdin)
        A = np.array(shown["a"])
        B = np.array(shown["b"]).reshape(-1, 1)
        print(json.dumps(design(A, B, shown["ts"], shown["q"], shown["r"])))


if __name__ == "__main__":
    main()
